// The headers the firmware build generated (build tree, generated/tables/) compile against
// firmware/control/gain_table.h and pass the firmware's own check (drive/tables_check.h, the
// one the boot check runs).
#include <gtest/gtest.h>

#include "drive/tables_check.h"
#include "tables/paper_gains.h"
#include "tables/robust_gains.h"

using namespace hinf::ctl;
using namespace hinf::drive;

TEST(GeneratedTables, ShippedTablesPassTheBootCheck) {
  // the host image carries every design, so every table (a board image only its designs')
  for (std::uint8_t k = 0U; k < kShippedTableCount; ++k) EXPECT_NE(shipped_table(static_cast<ShippedTable>(k)), nullptr) << int{k};
  EXPECT_EQ(verify_shipped_tables(), GainTableStatus::kOk);
  EXPECT_EQ(shipped_table_flags(ShippedTable::paper_20k), kGainTableFlagDiscreteLoopStable);
}

TEST(GeneratedTables, PaperVerifiesButIsNotMarkedStable) {
  EXPECT_EQ(verify_gain_table(hinf::tables::paper::kTable, 0U), GainTableStatus::kOk);
  // The printed gains at 20 kHz: the tool could not verify the delayed discrete loop (so the
  // firmware does not ship this table).
  EXPECT_EQ(verify_gain_table(hinf::tables::paper::kTable, kGainTableFlagDiscreteLoopStable), GainTableStatus::kMissingFlags);
  EXPECT_EQ(hinf::tables::paper::kTable.header.sample_period_ns, 50000U);
  EXPECT_EQ(hinf::tables::paper::kTable.header.schedule, ScheduleVariable::kIStar_A);
}

TEST(GeneratedTables, RobustVerifiesAndIsMarkedStable) {
  EXPECT_EQ(verify_gain_table(*shipped_table(ShippedTable::robust), kGainTableFlagDiscreteLoopStable), GainTableStatus::kOk);
  EXPECT_EQ(hinf::tables::robust::kTable.header.schedule, ScheduleVariable::kOmegaStar_radps);
}

#include "design.h"
#include "run.h"

TEST(GeneratedTables, BuiltTablesMatchTheDesignFilesNow) {
  // The build regenerates the headers from the design files; a stale or hand-edited header
  // would differ from what the tool produces from the same file now (the CRC covers it all).
  for (const auto& [file, table] : {std::pair{"paper.toml", &hinf::tables::paper::kTable},
                                    {"robust.toml", shipped_table(ShippedTable::robust)}}) {
    hinf::gains::RunOptions o;
    o.dre = false;  // the table does not depend on the DRE
    const auto out = hinf::gains::run_design(
        hinf::gains::load_design(std::string(HINF_SOURCE_DIR) + "/config/designs/" + file), o);
    const GainTable& t = *table;
    EXPECT_EQ(t.header.crc32, out.quant.crc32) << file;
    EXPECT_EQ(t.header.grid_points, out.table.grid.size()) << file;
    EXPECT_EQ(t.header.entry_count, out.table.names.size()) << file;
  }
}
