//! The least times of the sampled sweep (docs/reachability.md (d)): a cube's samples are never timed
//! below the cube's own time. Inherited times are stored rounded down to float (time_down), so a
//! level such as 0.3 s arrives as 0.29999998f; flooring that to time steps gave 0.2 s, a whole step
//! early (safe, but looser), before the samples took the larger of the floored time and the cube's own.
#include "reach/sweep.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

namespace closerange::reach {
namespace {

using detail::Entry;
using detail::Scratch;
using detail::Sweep;
using detail::WorkGrid;

//! The output of the sampled stage on `cells` (times floored to `time_step`), blocks on as run_stage does.
std::vector<Entry> swept(const std::vector<Entry>& cells, const Sweep& j, double h, double time_step,
                         Scratch& scratch) {
  const int n = static_cast<int>(std::ceil(1.6 / h)) + 4;
  WorkGrid grid(h, Vec3i::Constant(-n), Vec3i::Constant(2 * n + 1), scratch);
  for (const Entry& e : cells) grid.add_input(e);
  grid.use_blocks();
  detail::sweep_cells_sampled(grid, j, h, time_step, true);
  grid.clear_input();
  EXPECT_FALSE(grid.clipped());
  std::vector<Entry> out;
  grid.take_output(out);
  return out;
}

// A cube alone at time_down(k · 0.1 s) (as an earlier stage stores level k), swept about random
// oblique axes and along them: no cell it marks is earlier than its own time, and its own cell keeps
// exactly that time (before the fix both came out 0.1 s early).
TEST(ReachSweepSampledTimes, SamplesAreNeverEarlierThanTheirCube) {
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  std::normal_distribution<double> normal(0.0, 1.0);
  Scratch scratch;
  const double h = 0.05, time_step = 0.1;
  int cells_checked = 0;
  for (int trial = 0; trial < 24; ++trial) {
    Sweep j;
    j.prismatic = trial % 6 == 5;
    j.axis = Vec3(normal(rng), normal(rng), normal(rng)).normalized();
    j.origin = Vec3(0.4 * unit(rng) - 0.2, 0.4 * unit(rng) - 0.2, 0.4 * unit(rng) - 0.2);
    j.inv_velocity = 1.0 / (0.5 + 2.0 * unit(rng));
    j.lower = -(0.2 + 0.5 * unit(rng));
    j.upper = 0.2 + 0.5 * unit(rng);
    const int level = 1 + trial % 4;  // 0.1 … 0.4 s
    const float time = detail::time_down(level * time_step);
    ASSERT_LT(static_cast<double>(time), level * time_step);  // (stored below its level: the case tested)
    const Vec3i cell(static_cast<int>(std::floor(4.0 * unit(rng))) - 2, 1, -1);
    const std::vector<Entry> out = swept({Entry{cell, time}}, j, h, time_step, scratch);
    ASSERT_FALSE(out.empty());
    for (const Entry& e : out) {
      ASSERT_GE(e.time, time) << "trial " << trial << ": a cell earlier than the only cube's own time";
      if (e.cell == cell) {
        EXPECT_EQ(e.time, time) << "trial " << trial << ": the cube's own cell";
      }
      ++cells_checked;
    }
  }
  EXPECT_GT(cells_checked, 0);
}

}  // namespace
}  // namespace closerange::reach
