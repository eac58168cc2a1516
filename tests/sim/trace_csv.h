// trace.csv of a run read by column name (its header row), never by position: a column added or
// moved in host_sim/src/trace_writer.h does not silently shift what a test reads.
#pragma once

#include <cmath>
#include <cstdlib>
#include <fstream>
#include <stdexcept>
#include <string>
#include <vector>

namespace hinf::sim::test {

class TraceCsv {
 public:
  // Throws std::runtime_error when the file cannot be read or a row has the wrong field count.
  explicit TraceCsv(const std::string& path) {
    std::ifstream f(path);
    if (!f) throw std::runtime_error(path + ": cannot read");
    std::string line;
    if (!std::getline(f, line)) throw std::runtime_error(path + ": empty (no header row)");
    names_ = split(line);
    for (std::size_t n = 2; std::getline(f, line); ++n) {
      const std::vector<std::string> cells = split(line);
      if (cells.size() != names_.size()) {
        throw std::runtime_error(path + ":" + std::to_string(n) + ": " + std::to_string(cells.size()) + " fields, header has " +
                                 std::to_string(names_.size()));
      }
      std::vector<double> row;
      row.reserve(cells.size());
      for (const std::string& c : cells) row.push_back(c == "nan" ? NAN : std::strtod(c.c_str(), nullptr));
      rows_.push_back(std::move(row));
    }
    path_ = path;
  }
  std::size_t rows() const { return rows_.size(); }
  // Index of a column; throws naming the column and the file when it is absent.
  std::size_t column(const std::string& name) const {
    for (std::size_t k = 0; k < names_.size(); ++k) {
      if (names_[k] == name) return k;
    }
    throw std::runtime_error(path_ + ": no column '" + name + "'");
  }
  double at(std::size_t row, std::size_t col) const { return rows_.at(row).at(col); }

 private:
  static std::vector<std::string> split(const std::string& line) {
    std::vector<std::string> out;
    std::size_t a = 0, b;
    while ((b = line.find(',', a)) != std::string::npos) {
      out.push_back(line.substr(a, b - a));
      a = b + 1;
    }
    out.push_back(line.substr(a));
    return out;
  }
  std::string path_;
  std::vector<std::string> names_;
  std::vector<std::vector<double>> rows_;
};

}  // namespace hinf::sim::test
