// The run's progress bar on stderr (only when stderr is a terminal).
#pragma once

#include <cstdint>
#include <cstdio>
#include <string>

namespace hinf::sim {

class ProgressBar {
 public:
  ProgressBar(std::string name, bool enabled);  // enabled and stderr a terminal
  // After period k of n (1-based), emulated time t_s: redrawn when the percentage changes.
  void update(std::uint64_t k, std::uint64_t n, double t_s) {
    if (!on_) return;
    const int pct = static_cast<int>(100 * k / n);
    if (pct != last_pct_) draw(pct, t_s);
  }
  void finish() {
    if (on_) std::fprintf(stderr, "\n");
  }

 private:
  void draw(int pct, double t_s);
  std::string name_;
  bool on_;
  int last_pct_ = -1;
};

}  // namespace hinf::sim
