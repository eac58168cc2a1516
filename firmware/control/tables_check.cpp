// The shipped gain tables and their check (tables_check.h). Including the generated headers
// here also makes the firmware build fail when one does not compile against gain_table.h.
#include "control/tables_check.h"

#include "tables/paper_20k_gains.h"
#include "tables/robust_gains.h"

namespace hinf::ctl {

const GainTable& shipped_table(ShippedTable t) {
  return t == ShippedTable::robust ? tables::robust::kTable : tables::paper_20k::kTable;
}

std::uint32_t shipped_table_flags(ShippedTable t) {
  return t == ShippedTable::paper_20k ? kGainTableFlagDiscreteLoopStable : 0U;
}

GainTableStatus verify_shipped_tables(HeaderBitflip flip) {
  for (std::uint8_t k = 0U; k < kShippedTableCount; ++k) {
    const auto t = static_cast<ShippedTable>(k);
    GainTable copy = shipped_table(t);  // descriptor copy in RAM; the payload stays in flash
    if (flip.on && t == ShippedTable::paper_20k) {
      std::uint32_t* const words[4] = {&copy.header.format_version, &copy.header.sample_period_ns, &copy.header.flags,
                                       &copy.header.crc32};
      *words[flip.word & 3U] ^= 1U << (flip.bit & 31U);
    }
    const GainTableStatus st = verify_gain_table(copy, shipped_table_flags(t));
    if (st != GainTableStatus::kOk) return st;
  }
  return GainTableStatus::kOk;
}

}  // namespace hinf::ctl
