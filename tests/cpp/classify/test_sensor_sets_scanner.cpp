//! The fast paths of compute_sensor_bits_into against their references: recycled bits (only the last call's words
//! cleared) against fresh ones, the restriction read as bits against the same restriction as a mask, and a planar
//! laser's P, O, F (nodes without obstacle rays before them skipped) against every voxel classified on its own, and
//! a tilted lidar voxel by voxel against the node hierarchy and the per-ray traversal.
#include <gtest/gtest.h>
#include <closerange/classify/projection.hpp>
#include <closerange/classify/ray_traversal.hpp>

#include "classify/ray_span.hpp"
#include "classify/scene.hpp"

namespace closerange::classify {
namespace {

using testing::Primitive;
using testing::random_box_scene;

//! Some rays knocked out (no return), to exercise the invalid policies.
filter::LabelledRays rendered(std::mt19937& rng, const sensor::Sensor& s, const Isometry3& T) {
  auto rays = testing::render(s, T, random_box_scene(rng));
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  for (std::size_t i = 0; i < rays.label.size(); ++i)
    if (unit(rng) < 0.05) rays.label[i] = filter::RayLabel::none, rays.range.value[i] = NAN;
  return rays;
}

//! `upright`: rotated about B's z only (a base laser, a mast lidar); otherwise any rotation.
Isometry3 random_pose(std::mt19937& rng, bool upright) {
  std::uniform_real_distribution<double> pos(-1.0, 1.0), angle(-M_PI, M_PI);
  Isometry3 T = Isometry3::Identity();
  T.linear() = Eigen::AngleAxisd(angle(rng), Vec3::UnitZ()).toRotationMatrix();
  if (!upright) {
    T.linear() =
        T.linear() * Eigen::AngleAxisd(angle(rng), Vec3::UnitY()) * Eigen::AngleAxisd(angle(rng), Vec3::UnitX());
  }
  T.translation() = Vec3(pos(rng), pos(rng), pos(rng));
  return T;
}

VoxelMask random_mask(std::mt19937& rng, std::size_t cells, double p) {
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  VoxelMask mask(cells, 0);
  for (std::size_t i = 0; i < cells; ++i) mask[i] = unit(rng) < p;
  return mask;
}

sensor::Sensor sensor_of(int kind) {
  return kind == 0 ? testing::make_camera(64, 48) : kind == 1 ? testing::make_laser() : testing::make_lidar();
}

//! One SensorBits recycled through sensors, lattices, restrictions and outputs, each call clearing only the words its
//! predecessor wrote: bit for bit what fresh bits get (a camera's wide sets followed by a laser's plane, and back).
TEST(SensorSetsScanner, RecycledBitsEqualFresh) {
  std::mt19937 rng(20261225);
  const Lattice coarse(0.1, Box{Vec3(-2.0, -2.0, -1.5), Vec3(2.0, 2.0, 1.5)});
  const Lattice fine(0.05, Box{Vec3(-2.0, -2.0, -1.5), Vec3(2.0, 2.0, 1.5)});
  SensorBits recycled;
  std::size_t members = 0;
  for (int trial = 0; trial < 12; ++trial) {
    SCOPED_TRACE("trial " + std::to_string(trial));
    const Lattice& lattice = trial % 5 == 4 ? fine : coarse;
    const sensor::Sensor s = sensor_of(trial % 3);
    const Isometry3 T = random_pose(rng, trial % 2 == 1);
    const auto rays = rendered(rng, s, T);
    const PreparedRays prepared = prepare_rays(lattice, s, T, rays);
    Config config;
    config.outputs = trial % 4 == 3 ? Outputs::all : Outputs::fusion_only;
    const VoxelMask mask = random_mask(rng, lattice.size(), 0.5);
    if (trial % 3 == 2) config.restrict_to = mask;
    compute_sensor_bits_into(prepared, config, recycled);
    SensorBits fresh;
    compute_sensor_bits_into(prepared, config, fresh);
    EXPECT_EQ(recycled.P, fresh.P);
    EXPECT_EQ(recycled.O, fresh.O);
    EXPECT_EQ(recycled.R, fresh.R);
    EXPECT_EQ(recycled.U, fresh.U);
    EXPECT_EQ(recycled.F, fresh.F);
    EXPECT_EQ(recycled.V, fresh.V);
    members += fresh.O.count() + fresh.F.count();
  }
  EXPECT_GT(members, 1000u);
}

//! The restriction as bits, read 64 cells a word, on rows longer than a word (80 cells) and with sparse members (a
//! block missed would leave its cells out): the sets of the same restriction as a mask, for every kind of sensor.
TEST(SensorSetsScanner, RestrictBitsOnWideRowsEqualMask) {
  std::mt19937 rng(20261226);
  const Lattice lattice(0.05, Box{Vec3(-2.0, -2.0, -1.5), Vec3(2.0, 2.0, 1.5)});
  ASSERT_GT(lattice.dims().x(), 64);
  std::size_t members = 0;
  for (int trial = 0; trial < 8; ++trial) {
    SCOPED_TRACE("trial " + std::to_string(trial));
    const sensor::Sensor s = sensor_of(trial % 3);
    const Isometry3 T = random_pose(rng, trial % 2 == 0);
    const auto rays = rendered(rng, s, T);
    const VoxelMask mask = random_mask(rng, lattice.size(), trial < 4 ? 0.002 : 0.3);
    const fuse::CellBits bits = fuse::pack(mask);
    const PreparedRays prepared = prepare_rays(lattice, s, T, rays);
    Config by_mask, by_bits;
    by_mask.restrict_to = mask;
    by_bits.restrict_bits = &bits;
    SensorBits a, b;
    compute_sensor_bits_into(prepared, by_mask, a);
    compute_sensor_bits_into(prepared, by_bits, b);
    for (const auto& [x, y] :
         {std::pair{&a.P, &b.P}, {&a.O, &b.O}, {&a.R, &b.R}, {&a.U, &b.U}, {&a.F, &b.F}, {&a.V, &b.V}})
      EXPECT_EQ(*x, *y);
    members += a.O.count() + a.F.count() + a.V.count();
  }
  EXPECT_GT(members, 1000u);
}

//! A planar laser's P, O, F (what the pipeline asks for; strict: it never frees), whose nodes without an obstacle ray
//! ending before them are skipped: bit for bit the sets of every voxel classified on its own, upright and tilted,
//! whole and restricted, for both invalid policies.
TEST(SensorSetsScanner, LaserObstaclesOnlyEqualVoxelByVoxel) {
  std::mt19937 rng(20261227);
  std::size_t hidden = 0;
  for (int trial = 0; trial < 10; ++trial) {
    SCOPED_TRACE("trial " + std::to_string(trial));
    const Lattice lattice(trial < 6 ? 0.1 : 0.05, Box{Vec3(-2.0, -2.0, -1.5), Vec3(2.0, 2.0, 1.5)});
    const sensor::Sensor s =
        testing::make_laser(trial % 2 ? sensor::InvalidPolicy::free : sensor::InvalidPolicy::obstacle);
    const Isometry3 T = random_pose(rng, trial % 3 != 2);
    const auto rays = rendered(rng, s, T);
    const VoxelMask mask = random_mask(rng, lattice.size(), 0.5);
    for (bool restricted : {false, true}) {
      Config config;
      config.outputs = Outputs::fusion_only;
      if (restricted) config.restrict_to = mask;
      const PreparedRays prepared = prepare_rays(lattice, s, T, rays);
      SensorBits fast;
      compute_sensor_bits_into(prepared, config, fast);
      Config reference = config;
      reference.outputs = Outputs::all;
      const SensorSets voxels = detail::compute_sensor_sets_by_voxels(prepared, reference);
      EXPECT_EQ(fast.P, fuse::pack(voxels.P));
      EXPECT_EQ(fast.O, fuse::pack(voxels.O));
      EXPECT_EQ(fast.F, fuse::pack(voxels.F));
      EXPECT_TRUE(fast.F.none());
      hidden += fast.O.count();
    }
  }
  EXPECT_GT(hidden, 1000u);
}

//! `sets` contain `reference` (O, R, U, V ⊇; F ⊆; P equal), and F holds no hidden or unseen voxel.
void expect_contained(const SensorSets& sets, const SensorSets& reference) {
  EXPECT_EQ(sets.P, reference.P);
  EXPECT_EQ(testing::count_not_in(reference.O, sets.O), 0u);
  EXPECT_EQ(testing::count_not_in(reference.R, sets.R), 0u);
  EXPECT_EQ(testing::count_not_in(reference.U, sets.U), 0u);
  EXPECT_EQ(testing::count_not_in(reference.V, sets.V), 0u);
  EXPECT_EQ(testing::count_not_in(sets.F, reference.F), 0u);
  for (std::size_t i = 0; i < sets.F.size(); ++i)
    ASSERT_FALSE(sets.F[i] && (sets.O[i] || sets.R[i] || sets.U[i] || !sets.V[i]));
}

//! A lidar that is not upright, voxel by voxel (diamond angles instead of atan2): its sets contain the per-ray
//! traversal's and the node hierarchy's (the reference path), nearly equal to the latter; restricted, the
//! unrestricted sets intersected with the restriction; as bits, the byte masks' members. Poses: any rotation, a
//! 20° pitch (a tilted mast), a lidar lying on its side (its axis along B's x or y: columns cross the seam's
//! plane), and a pose a hair off upright (not upright(), so not by columns); grids: 2° columns, 1° columns, part of
//! a turn (clamped at both ends) with rows to ±21°; both free-space modes, all invalid policies.
TEST(SensorSetsScanner, TiltedLidarVoxelsContainReferences) {
  std::mt19937 rng(20261228);
  std::size_t o_voxels = 0, o_nodes = 0, f_voxels = 0, f_nodes = 0, f_trav = 0;
  for (int trial = 0; trial < 12; ++trial) {
    SCOPED_TRACE("trial " + std::to_string(trial));
    const Lattice lattice = testing::lidar_trial_lattice(trial);
    const sensor::Sensor s = testing::lidar_trial_sensor(trial);
    Isometry3 T = random_pose(rng, false);
    if (trial % 6 == 1) {
      T.linear() = Eigen::AngleAxisd(20.0 * M_PI / 180.0, Vec3::UnitY()).toRotationMatrix();
    } else if (trial % 6 == 3) {
      T.linear() = Eigen::AngleAxisd(M_PI / 2, trial < 6 ? Vec3::UnitY() : Vec3::UnitX()).toRotationMatrix();
    } else if (trial % 6 == 5) {
      T.linear() = Eigen::AngleAxisd(1e-12, Vec3::UnitX()).toRotationMatrix();
    }
    const auto rays = rendered(rng, s, T);
    const VoxelMask half = random_mask(rng, lattice.size(), 0.5);
    for (FreeSpace mode : {FreeSpace::strict, FreeSpace::paper}) {
      const PreparedRays prepared = prepare_rays(lattice, s, T, rays, Config{mode});
      const SensorSets voxels = compute_sensor_sets(prepared, Config{mode});
      const SensorSets nodes = detail::compute_sensor_sets_by_nodes(prepared, Config{mode});
      const SensorSets trav = classify_traversal(lattice, s, T, rays, Config{mode});
      expect_contained(voxels, trav);
      expect_contained(voxels, nodes);
      Config restricted{mode};
      restricted.restrict_to = half;
      const SensorSets part = compute_sensor_sets(prepared, restricted);
      for (const auto& [whole, in_half] : {std::pair{&voxels.P, &part.P},
                                           {&voxels.O, &part.O},
                                           {&voxels.R, &part.R},
                                           {&voxels.U, &part.U},
                                           {&voxels.F, &part.F},
                                           {&voxels.V, &part.V}}) {
        VoxelMask expected = *whole;
        for (std::size_t i = 0; i < expected.size(); ++i) expected[i] = expected[i] && half[i];
        EXPECT_EQ(*in_half, expected);
      }
      Config few{mode};
      few.outputs = Outputs::fusion_only;
      SensorBits bits;
      compute_sensor_bits_into(prepared, few, bits);
      EXPECT_EQ(bits.P, fuse::pack(voxels.P));
      EXPECT_EQ(bits.O, fuse::pack(voxels.O));
      EXPECT_EQ(bits.F, fuse::pack(voxels.F));
      o_voxels += closerange::count(voxels.O) + closerange::count(voxels.U);
      o_nodes += closerange::count(nodes.O) + closerange::count(nodes.U);
      f_voxels += closerange::count(voxels.F), f_nodes += closerange::count(nodes.F);
      f_trav += closerange::count(trav.F);
    }
  }
  EXPECT_GT(o_nodes, 10000u);
  EXPECT_GT(f_nodes, 10000u);
  // Nearly the node hierarchy's sets: a few voxels more hidden, a few fewer free.
  EXPECT_LE(static_cast<double>(o_voxels), 1.01 * static_cast<double>(o_nodes));
  EXPECT_GE(static_cast<double>(f_voxels), 0.99 * static_cast<double>(f_nodes));
  std::printf("tilted lidar: O+U %zu voxels, %zu nodes; F %zu voxels, %zu nodes, %zu traversal\n", o_voxels, o_nodes,
              f_voxels, f_nodes, f_trav);
}

}  // namespace
}  // namespace closerange::classify
