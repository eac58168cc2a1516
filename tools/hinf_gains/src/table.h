// Block-floating-point quantisation of a scheduled table and the C++ header / CSV writers.
#pragma once

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "design.h"

namespace hinf::gains {

struct TableSpec {
  std::string design_name, design_file_base, family;
  std::uint8_t schedule = 1;  // hinf::ctl::ScheduleVariable
  std::string grid_name;      // "i_star_A" / "omega_star_radps"
  std::vector<double> grid;
  std::vector<std::string> names;         // entry names (matrix and index)
  std::vector<std::vector<double>> rows;  // [point][entry], SI units
  double sample_period_s = 0;
  std::uint32_t flags = 0;
  // Named constants written into the header as `inline constexpr double kName = value;` (the
  // robust family's design resistance and [adapt] tuning: the law's compile-time builders read them)
  std::vector<std::pair<std::string, double>> constants;
};

struct Quantised {
  std::int8_t grid_shift = 0;
  std::vector<std::int32_t> grid_mantissa;
  std::vector<std::int8_t> shift;       // [entry]
  std::vector<std::int32_t> mantissa;   // [point * entries + entry]
  std::vector<double> worst_abs_err;    // [entry] max over points |q - v|
  std::vector<double> bound;            // [entry] 2^-shift / 2
  std::vector<double> max_abs;          // [entry] max over points |v|
  std::vector<bool> shift_clamped;      // [entry] shift hit the format's limit
  double grid_worst_err = 0;
  std::uint32_t sample_period_ns = 0;
  std::uint32_t crc32 = 0;
  bool int16_storage = false;            // mantissa_bits <= 16: int16 offsets from a per-entry base
  std::vector<std::int16_t> mantissa16;  // [point * entries + entry] offsets (int16 storage)
  std::vector<std::int32_t> base;        // [entry] (int16 storage); mantissa = base + offset
};

Quantised quantise(const TableSpec& t, const TableFormat& f);
std::string write_header(const TableSpec& t, const Quantised& q);
std::string write_csv(const std::string& first_column, const std::vector<double>& grid,
                      const std::vector<std::string>& names,
                      const std::vector<std::vector<double>>& rows);

}  // namespace hinf::gains
