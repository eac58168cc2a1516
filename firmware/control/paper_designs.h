// The shipped `paper`-family tables the paper law can run with (their discrete loop was verified
// by the tool: flag kGainTableFlagDiscreteLoopStable), with each design's constants. The tables
// are generated at build time from config/designs/{paper_20k,paper_fast}.toml (firmware/
// CMakeLists.txt, "gain tables"); their design constants are control/paper_constants.h.
// The printed `paper` table (paper.toml, 20 kHz, printed kd/kq) is unstable with the one-period
// delay and does not carry the flag: it is deliberately not offered here.
#pragma once

#include "control/gain_table.h"
#include "control/paper_constants.h"
#include "control/paper_law.h"
#include "tables/paper_20k_gains.h"
#include "tables/paper_fast_gains.h"

namespace hinf::ctl {

namespace paper_detail {
namespace t20 = tables::paper_20k;
namespace tf = tables::paper_fast;
// The layout the law assumes: Ad 3x3, Bdy 3x2, Bdn 3x3, Ku 2x3, each row-major and contiguous.
static_assert(t20::kEntry_Ad33 == t20::kEntry_Ad11 + 8U && t20::kEntry_Ad23 == t20::kEntry_Ad11 + 5U &&
                  t20::kEntry_Bdy32 == t20::kEntry_Bdy11 + 5U && t20::kEntry_Bdy21 == t20::kEntry_Bdy11 + 2U &&
                  t20::kEntry_Bdn33 == t20::kEntry_Bdn11 + 8U && t20::kEntry_Bdn21 == t20::kEntry_Bdn11 + 3U &&
                  t20::kEntry_Ku23 == t20::kEntry_Ku11 + 5U && t20::kEntry_Ku21 == t20::kEntry_Ku11 + 3U,
              "paper_20k entry layout");
static_assert(tf::kEntry_Ad33 == tf::kEntry_Ad11 + 8U && tf::kEntry_Ad23 == tf::kEntry_Ad11 + 5U &&
                  tf::kEntry_Bdy32 == tf::kEntry_Bdy11 + 5U && tf::kEntry_Bdy21 == tf::kEntry_Bdy11 + 2U &&
                  tf::kEntry_Bdn33 == tf::kEntry_Bdn11 + 8U && tf::kEntry_Bdn21 == tf::kEntry_Bdn11 + 3U &&
                  tf::kEntry_Ku23 == tf::kEntry_Ku11 + 5U && tf::kEntry_Ku21 == tf::kEntry_Ku11 + 3U,
              "paper_fast entry layout");
static_assert((t20::kTable.header.flags & kGainTableFlagDiscreteLoopStable) != 0U, "paper_20k: discrete loop verified");
static_assert((tf::kTable.header.flags & kGainTableFlagDiscreteLoopStable) != 0U, "paper_fast: discrete loop verified");
}  // namespace paper_detail

inline constexpr PaperLayout kPaper20kLayout{
    tables::paper_20k::kEntry_Ad11, tables::paper_20k::kEntry_Bdy11, tables::paper_20k::kEntry_Bdn11,
    tables::paper_20k::kEntry_Ku11, tables::paper_20k::kEntryCount,  tables::paper_20k::kEntryShift,
    tables::paper_20k::kSamplePeriod_ns};
inline constexpr PaperLayout kPaperFastLayout{
    tables::paper_fast::kEntry_Ad11, tables::paper_fast::kEntry_Bdy11, tables::paper_fast::kEntry_Bdn11,
    tables::paper_fast::kEntry_Ku11, tables::paper_fast::kEntryCount,  tables::paper_fast::kEntryShift,
    tables::paper_fast::kSamplePeriod_ns};

}  // namespace hinf::ctl
