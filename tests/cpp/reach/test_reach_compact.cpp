//! ReachabilityGrid::compute_compact (the byte ticks straight from the sweep) against compact() of
//! compute()'s float times, the reference: bit for bit, on every path a root cell takes into the
//! lattice (the tick chain written per column, cells finer or coarser than the lattice, the float
//! stages' cell list) and on the built-in robot.
#include "reach/reach_fixtures.hpp"

#include <gtest/gtest.h>

#include <closerange/reach/reachability_grid.hpp>
#include <closerange/robot/robot_model.hpp>

#include <filesystem>

namespace closerange::reach {
namespace {

//! The number of cells whose tick differs (the first few reported); also checks the other fields.
std::size_t expect_compact_equals_reference(const ReachabilityGrid& grid, const Lattice& lattice,
                                            const robot::RobotState& state, const Points3& points,
                                            const std::vector<int>& links) {
  const CompactReachableSet direct = grid.compute_compact(lattice, state, points, links);
  const ReachableSet set = grid.compute(lattice, state, points, links);
  const CompactReachableSet reference = compact(set, grid.config().horizon);
  EXPECT_EQ(direct.tick, reference.tick);
  EXPECT_EQ(direct.dims, reference.dims);
  EXPECT_EQ(direct.sweep_cell, reference.sweep_cell);
  EXPECT_EQ(direct.ticks.size(), reference.ticks.size());
  EXPECT_GT(set.count(), 0u);
  std::size_t differ = 0;
  for (std::size_t i = 0; i < std::min(direct.ticks.size(), reference.ticks.size()); ++i) {
    if (direct.ticks[i] != reference.ticks[i] && ++differ <= 5) {
      ADD_FAILURE() << "cell " << lattice.cell(i).transpose() << ": tick " << int(direct.ticks[i]) << ", reference "
                    << int(reference.ticks[i]) << " (min_time " << set.min_time[i] << ")";
    }
  }
  return differ;
}

TEST(ReachCompact, EqualsCompactOfTheFloatTimesOnEveryPathIntoTheLattice) {
  const testing::Chain lwr = testing::mobile_lwr(0.05);
  const Eigen::VectorXd q = testing::mobile_lwr_q();
  std::vector<int> links;
  const Points3 points = lwr.points(q, &links);
  const robot::RobotState state = lwr.state(q);
  struct Case {
    double resolution, sweep_cell, horizon, time_step;
    AlignedChain chain;
  };
  // The tick chain on the lattice's own cells (written per column), on cells finer and coarser than
  // the lattice, exact times (no chain: the root's cells as a list), the float stages, a horizon that
  // is no multiple of the step (the pipeline's 0.55 s).
  for (const Case& c :
       {Case{0.10, 0.0, 0.5, 0.1, AlignedChain::ticks}, Case{0.05, 0.0, 0.55, 0.1, AlignedChain::ticks},
        Case{0.10, 0.05, 0.5, 0.05, AlignedChain::ticks}, Case{0.05, 0.1, 0.5, 0.1, AlignedChain::ticks},
        Case{0.10, 0.0, 0.5, 0.0, AlignedChain::ticks}, Case{0.10, 0.0, 0.55, 0.1, AlignedChain::floats},
        Case{0.05, 0.1, 0.5, 0.0, AlignedChain::floats}}) {
    const Lattice lattice(c.resolution, Box{Vec3(-2.5, -2.5, -0.5), Vec3(2.5, 2.5, 2.2)});
    ReachabilityGrid::Config config;
    config.sweep_cell = c.sweep_cell;
    config.horizon = c.horizon;
    config.time_step = c.time_step;
    config.aligned_chain = c.chain;
    EXPECT_EQ(expect_compact_equals_reference(ReachabilityGrid(config), lattice, state, points, links), 0u)
        << "r " << c.resolution << " h " << c.sweep_cell << " T " << c.horizon << " step " << c.time_step;
  }
  // A box that clips C(t): cells of the chain outside the lattice are dropped on both paths.
  const Lattice clipped(0.05, Box{Vec3(-0.3, -0.4, 0.2), Vec3(0.9, 0.6, 1.1)});
  EXPECT_EQ(expect_compact_equals_reference(ReachabilityGrid(), clipped, state, points, links), 0u);
}

TEST(ReachCompact, EqualsCompactOfTheFloatTimesOnTheBuiltInRobot) {
  robot::RobotModelConfig model_config;
  model_config.urdf = std::filesystem::path(CLOSERANGE_DATA_DIR) / "robots" / "omni_lwr.urdf";
  model_config.platform = robot::PlatformConfig{1.0, 1.0, 1.5};
  const robot::RobotModel model(model_config);
  Eigen::VectorXd q(7);
  q << 0.3, 0.5, 0.0, -1.0, 0.0, 0.8, 0.0;
  const robot::RobotState state = model.state(q);
  const Lattice lattice(0.05, Box{Vec3(-2.5, -2.5, 0.0), Vec3(2.5, 2.5, 2.2)});
  std::vector<int> links;
  const Points3 points = model.sample_points_base(state, 0.025, &links);
  ReachabilityGrid::Config config;  // the pipeline's: horizon T + reach_slack, times floored to T/5
  config.horizon = 0.55;
  config.time_step = 0.1;
  config.point_radius = 1.25 * 0.025;
  EXPECT_EQ(expect_compact_equals_reference(ReachabilityGrid(config), lattice, state, points, links), 0u);
}

}  // namespace
}  // namespace closerange::reach
