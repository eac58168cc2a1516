// The shipped gain tables and their check (tables_check.h). Including the image's generated
// headers here also makes the firmware build fail when one does not compile against gain_table.h.
#include "drive/tables_check.h"

#include "image/image_tables.h"

namespace hinf::drive {

// (nullptr for a design the image leaves out: its table is not generated for it, drive/image.h)
const ctl::GainTable* shipped_table(ShippedTable t) {
  switch (t) {
    case ShippedTable::paper_20k: return image::kPaper20kTable;
    case ShippedTable::robust: return image::kRobustTable;
    case ShippedTable::robust_adapt: return image::kRobustAdaptTable;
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
