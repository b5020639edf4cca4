//! A lidar in any pose but upright (classify_lidar_voxels): its blocks settled whole and its voxels decided by their
//! block's lanes (skipping their own columns and table reads) against every voxel classified on its own, bit for bit.
#include <gtest/gtest.h>
#include <closerange/classify/projection.hpp>

#include "classify/ray_span.hpp"
#include "classify/scene.hpp"

namespace closerange::classify {
namespace {

TEST(SensorSetsLidar, TiltedBlocksEqualVoxelByVoxel) {
  std::mt19937 rng(20261225);
  std::uniform_real_distribution<double> pos(-1.0, 1.0), angle(-M_PI, M_PI), unit(0.0, 1.0);
  std::size_t hidden = 0, free = 0;
  for (int trial = 0; trial < 12; ++trial) {
    SCOPED_TRACE("trial " + std::to_string(trial));
    const Lattice lattice = testing::lidar_trial_lattice(trial);
    const sensor::Sensor s = testing::lidar_trial_sensor(trial);
    Isometry3 T = Isometry3::Identity();
    T.linear() = (Eigen::AngleAxisd(angle(rng), Vec3::UnitZ()) * Eigen::AngleAxisd(angle(rng), Vec3::UnitY()) *
                  Eigen::AngleAxisd(angle(rng), Vec3::UnitX()))
                     .toRotationMatrix();
    if (trial % 3 == 1) T.linear() = Eigen::AngleAxisd(20.0 * M_PI / 180.0, Vec3::UnitY()).toRotationMatrix();
    T.translation() = Vec3(pos(rng), pos(rng), pos(rng));
    auto rays = testing::render(s, T, testing::random_box_scene(rng));
    for (std::size_t i = 0; i < rays.label.size(); ++i)
      if (unit(rng) < 0.05) rays.label[i] = filter::RayLabel::none, rays.range.value[i] = NAN;
    VoxelMask half(lattice.size(), 0);
    for (auto& m : half) m = unit(rng) < 0.5;
    for (FreeSpace mode : {FreeSpace::strict, FreeSpace::paper})
      for (Outputs outputs : {Outputs::all, Outputs::fusion_only})
        for (bool restricted : {false, true}) {
          Config config{mode};
          config.outputs = outputs;
          if (restricted) config.restrict_to = half;
          const PreparedRays prepared = prepare_rays(lattice, s, T, rays, config);
          const SensorSets fast = compute_sensor_sets(prepared, config);
          const SensorSets each = detail::compute_sensor_sets_unsettled(prepared, config);
          EXPECT_EQ(fast.P, each.P);
          EXPECT_EQ(fast.O, each.O);
          EXPECT_EQ(fast.R, each.R);
          EXPECT_EQ(fast.U, each.U);
          EXPECT_EQ(fast.F, each.F);
          EXPECT_EQ(fast.V, each.V);
          hidden += closerange::count(fast.O) + closerange::count(fast.R) + closerange::count(fast.U);
          free += closerange::count(fast.F);
        }
  }
  EXPECT_GT(hidden, 10000u);
  EXPECT_GT(free, 10000u);
  std::printf("tilted lidar, blocks vs voxel by voxel: %zu hidden, %zu free\n", hidden, free);
}

}  // namespace
}  // namespace closerange::classify
