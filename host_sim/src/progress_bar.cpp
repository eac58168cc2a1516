// Progress bar (see progress_bar.h).
#include "progress_bar.h"

#include <unistd.h>

namespace hinf::sim {

ProgressBar::ProgressBar(std::string name, bool enabled) : name_(std::move(name)), on_(enabled && isatty(2)) {}

void ProgressBar::draw(int pct, double t) {
  last_pct_ = pct;
  std::fprintf(stderr, "\r%-24s [%-50s] %3d%%  t = %6.2f s", name_.c_str(), std::string(pct / 2, '#').c_str(), pct, t);
  std::fflush(stderr);
}

}  // namespace hinf::sim
