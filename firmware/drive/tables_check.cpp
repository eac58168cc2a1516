// The shipped gain tables and their check (tables_check.h). Including the generated headers
// here also makes the firmware build fail when one does not compile against gain_table.h.
#include "drive/tables_check.h"

#include "drive/image.h"
#include "tables/paper_20k_gains.h"
#include "tables/robust_adapt_gains.h"
#include "tables/robust_gains.h"

namespace hinf::drive {

const ctl::GainTable* shipped_table(ShippedTable t) {
  switch (t) {
    case ShippedTable::paper_20k:
      if constexpr (image::kPaper) return &tables::paper_20k::kTable;
      break;
    case ShippedTable::robust:
      if constexpr (image::kRobust) return &tables::robust::kTable;
      break;
    case ShippedTable::robust_adapt:
      if constexpr (image::kRobustAdapt) return &tables::robust_adapt::kTable;
      break;
  }
  return nullptr;
}

std::uint32_t shipped_table_flags(ShippedTable t) {
  return t == ShippedTable::paper_20k ? ctl::kGainTableFlagDiscreteLoopStable : 0U;
}

ctl::GainTableStatus verify_shipped_tables(HeaderBitflip flip) {
  bool first = true;
  for (std::uint8_t k = 0U; k < kShippedTableCount; ++k) {
    const auto t = static_cast<ShippedTable>(k);
    const ctl::GainTable* const p = shipped_table(t);
    if (p == nullptr) continue;
    ctl::GainTable copy = *p;  // descriptor copy in RAM; the payload stays in flash
    if (flip.on && first) {
      std::uint32_t* const words[4] = {&copy.header.format_version, &copy.header.sample_period_ns, &copy.header.flags,
                                       &copy.header.crc32};
      *words[flip.word & 3U] ^= 1U << (flip.bit & 31U);
    }
    first = false;
    const ctl::GainTableStatus st = ctl::verify_gain_table(copy, shipped_table_flags(t));
    if (st != ctl::GainTableStatus::kOk) return st;
  }
  return ctl::GainTableStatus::kOk;
}

}  // namespace hinf::drive
