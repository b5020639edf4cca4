//! Projection vs traversal on seeded random scenes, and a brute-force oracle for strict free space.
#include <gtest/gtest.h>
#include <closerange/classify/projection.hpp>
#include <closerange/classify/ray_traversal.hpp>

#include "classify/ray_span.hpp"
#include "classify/scene.hpp"

#include <bit>
#include <numbers>
#include <string>
#include <variant>

namespace closerange::classify {
namespace {

using testing::Primitive;

std::vector<Primitive> random_scene(std::mt19937& rng) {
  std::uniform_real_distribution<double> pos(-1.5, 1.5), size(0.1, 0.6), unit(0.0, 1.0);
  std::vector<Primitive> scene;
  const int n = 3 + static_cast<int>(rng() % 5);
  for (int i = 0; i < n; ++i) {
    Primitive p;
    const double l = unit(rng);
    p.label = l < 0.6 ? filter::RayLabel::obstacle : l < 0.85 ? filter::RayLabel::robot : filter::RayLabel::floor;
    if (unit(rng) < 0.5) {
      p.shape = Primitive::Shape::sphere, p.centre = Vec3(pos(rng), pos(rng), pos(rng)), p.radius = size(rng);
    } else {
      const Vec3 lo(pos(rng), pos(rng), pos(rng));
      p.box = Box{lo, lo + Vec3(size(rng), size(rng), size(rng))};
    }
    scene.push_back(p);
  }
  return scene;
}

Isometry3 random_pose(std::mt19937& rng, bool outside) {
  std::uniform_real_distribution<double> pos(-1.0, 1.0), angle(-M_PI, M_PI);
  Isometry3 T = Isometry3::Identity();
  T.linear() = (Eigen::AngleAxisd(angle(rng), Vec3::UnitZ()) * Eigen::AngleAxisd(angle(rng), Vec3::UnitY()) *
                Eigen::AngleAxisd(angle(rng), Vec3::UnitX()))
                   .toRotationMatrix();
  T.translation() = Vec3(pos(rng), pos(rng), pos(rng)) * (outside ? 3.0 : 1.0);
  return T;
}

//! Knocks out some rays (no return) to exercise the invalid policies.
void drop_rays(std::mt19937& rng, filter::LabelledRays& rays) {
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  for (std::size_t i = 0; i < rays.label.size(); ++i)
    if (unit(rng) < 0.05) rays.label[i] = filter::RayLabel::none, rays.range.value[i] = NAN;
}

//! The rays of a random scene seen from `T`, some knocked out (drop_rays).
filter::LabelledRays rendered(std::mt19937& rng, const sensor::Sensor& s, const Isometry3& T) {
  auto rays = testing::render(s, T, random_scene(rng));
  drop_rays(rng, rays);
  return rays;
}

//! A restriction mask holding each cell with probability `p`.
VoxelMask random_mask(std::mt19937& rng, std::size_t cells, double p) {
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  VoxelMask mask(cells, 0);
  for (std::size_t i = 0; i < cells; ++i) mask[i] = unit(rng) < p;
  return mask;
}

void expect_contained(const SensorSets& proj, const SensorSets& trav) {
  EXPECT_EQ(proj.P, trav.P);
  EXPECT_EQ(testing::count_not_in(trav.O, proj.O), 0u);
  EXPECT_EQ(testing::count_not_in(trav.R, proj.R), 0u);
  EXPECT_EQ(testing::count_not_in(trav.U, proj.U), 0u);
  EXPECT_EQ(testing::count_not_in(trav.V, proj.V), 0u);
  EXPECT_EQ(testing::count_not_in(proj.F, trav.F), 0u);
  EXPECT_EQ(testing::count_not_in(proj.P, proj.O), 0u);
  for (std::size_t i = 0; i < proj.F.size(); ++i) {
    ASSERT_FALSE(proj.F[i] && (proj.O[i] || proj.R[i] || proj.U[i] || !proj.V[i]));
  }
}

TEST(SensorSetsRandom, ProjectionContainsTraversal) {
  std::mt19937 rng(20140601);
  const Lattice lattice(0.1, Box{Vec3(-2.0, -2.0, -1.5), Vec3(2.0, 2.0, 1.5)});
  const sensor::InvalidPolicy policies[] = {sensor::InvalidPolicy::unknown, sensor::InvalidPolicy::free,
                                            sensor::InvalidPolicy::obstacle};
  std::size_t total_o = 0, total_f = 0, total_trav_f = 0;
  for (int trial = 0; trial < 12; ++trial) {
    SCOPED_TRACE("trial " + std::to_string(trial));
    sensor::Sensor s = trial % 3 == 0   ? testing::make_camera(80, 60)
                       : trial % 3 == 1 ? testing::make_laser()
                                        : testing::make_lidar();
    s.invalid = policies[trial % 3 == 0 ? (trial / 3) % 3 : (trial / 2) % 3];
    if (trial % 4 == 0) s.noise = sensor::NoiseModel{0.0, 0.0, 0.0, 3.0};
    const Isometry3 T = random_pose(rng, trial == 9);
    auto rays = rendered(rng, s, T);
    for (FreeSpace mode : {FreeSpace::strict, FreeSpace::paper}) {
      const SensorSets proj = classify_projection(lattice, s, T, rays, Config{mode});
      const SensorSets trav = classify_traversal(lattice, s, T, rays, Config{mode});
      expect_contained(proj, trav);
      total_o += closerange::count(proj.O), total_f += closerange::count(proj.F);
      total_trav_f += closerange::count(trav.F);
    }
  }
  EXPECT_GT(total_o, 1000u);
  EXPECT_GT(total_f, total_trav_f / 10);  // the projection frees a fair share of what traversal frees
}

void expect_equal(const SensorSets& a, const SensorSets& b) {
  EXPECT_EQ(a.P, b.P);
  EXPECT_EQ(a.O, b.O);
  EXPECT_EQ(a.R, b.R);
  EXPECT_EQ(a.U, b.U);
  EXPECT_EQ(a.F, b.F);
  EXPECT_EQ(a.V, b.V);
}

SensorSets intersected(SensorSets sets, const VoxelMask& mask) {
  for (VoxelMask* m : {&sets.P, &sets.O, &sets.R, &sets.U, &sets.F, &sets.V})
    for (std::size_t i = 0; i < m->size(); ++i) (*m)[i] = (*m)[i] && mask[i];
  return sets;
}

//! One preparation classified against several restrictions in turn equals the one-shot path bit for bit, and
//! a restricted result equals the unrestricted one intersected with the restriction (restrict_to only prunes).
TEST(SensorSetsRandom, PreparedEqualsOneShot) {
  std::mt19937 rng(20140601);  // the scenes of ProjectionContainsTraversal
  const Lattice lattice(0.1, Box{Vec3(-2.0, -2.0, -1.5), Vec3(2.0, 2.0, 1.5)});
  const sensor::InvalidPolicy policies[] = {sensor::InvalidPolicy::unknown, sensor::InvalidPolicy::free,
                                            sensor::InvalidPolicy::obstacle};
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  std::size_t total_restricted = 0;
  for (int trial = 0; trial < 12; ++trial) {
    SCOPED_TRACE("trial " + std::to_string(trial));
    sensor::Sensor s = trial % 3 == 0   ? testing::make_camera(80, 60)
                       : trial % 3 == 1 ? testing::make_laser()
                                        : testing::make_lidar();
    s.invalid = policies[trial % 3 == 0 ? (trial / 3) % 3 : (trial / 2) % 3];
    if (trial % 4 == 0) s.noise = sensor::NoiseModel{0.0, 0.0, 0.0, 3.0};
    const Isometry3 T = random_pose(rng, trial == 9);
    auto rays = rendered(rng, s, T);
    // Restrictions: a ball (like C(t)), scattered cells, and none.
    const Vec3 centre(unit(rng) - 0.5, unit(rng) - 0.5, unit(rng) - 0.5);
    VoxelMask ball(lattice.size(), 0), scattered(lattice.size(), 0);
    for (std::size_t i = 0; i < lattice.size(); ++i) scattered[i] = unit(rng) < 0.3;
    const Vec3i first = lattice.min_cell();
    for (int z = 0; z < lattice.dims().z(); ++z)
      for (int y = 0; y < lattice.dims().y(); ++y)
        for (int x = 0; x < lattice.dims().x(); ++x) {
          const Vec3i cell = first + Vec3i(x, y, z);
          ball[lattice.index(cell)] = (lattice.centre(cell) - centre).norm() < 1.2;
        }
    for (FreeSpace mode : {FreeSpace::strict, FreeSpace::paper}) {
      const PreparedRays prepared = prepare_rays(lattice, s, T, rays, Config{mode});
      const SensorSets whole = compute_sensor_sets(lattice, s, T, rays, Config{mode});
      expect_equal(compute_sensor_sets(prepared, Config{mode}), whole);
      for (const VoxelMask* mask : {&ball, &scattered, &ball}) {
        Config config{mode};
        config.restrict_to = *mask;
        const SensorSets split = compute_sensor_sets(prepared, config);
        expect_equal(split, compute_sensor_sets(lattice, s, T, rays, config));
        expect_equal(split, intersected(whole, *mask));
        total_restricted += closerange::count(split.O) + closerange::count(split.F);
      }
    }
  }
  EXPECT_GT(total_restricted, 1000u);
}

//! Outputs::fusion_only computes P, O and F exactly as Outputs::all does and leaves R, U, V empty, by both methods
//! and with a restriction.
TEST(SensorSetsRandom, FusionOnlyOutputsEqualAll) {
  std::mt19937 rng(20140602);
  const Lattice lattice(0.1, Box{Vec3(-2.0, -2.0, -1.5), Vec3(2.0, 2.0, 1.5)});
  std::size_t total = 0;
  for (int trial = 0; trial < 6; ++trial) {
    SCOPED_TRACE("trial " + std::to_string(trial));
    const sensor::Sensor s = trial % 3 == 0   ? testing::make_camera(80, 60)
                             : trial % 3 == 1 ? testing::make_laser()
                                              : testing::make_lidar();
    const Isometry3 T = random_pose(rng, false);
    auto rays = rendered(rng, s, T);
    const VoxelMask half = random_mask(rng, lattice.size(), 0.5);
    for (Method method : {Method::projection, Method::traversal})
      for (FreeSpace mode : {FreeSpace::strict, FreeSpace::paper})
        for (bool restricted : {false, true}) {
          Config config{mode, method};
          if (restricted) config.restrict_to = half;
          const SensorSets all = compute_sensor_sets(lattice, s, T, rays, config);
          config.outputs = Outputs::fusion_only;
          const SensorSets few = compute_sensor_sets(lattice, s, T, rays, config);
          EXPECT_EQ(few.P, all.P);
          EXPECT_EQ(few.O, all.O);
          EXPECT_EQ(few.F, all.F);
          EXPECT_TRUE(few.R.empty() && few.U.empty() && few.V.empty());
          total += closerange::count(few.O) + closerange::count(few.F);
        }
  }
  EXPECT_GT(total, 1000u);
}

//! compute_sensor_sets_into with one SensorSets recycled through frames, restrictions and outputs in turn (each
//! leaving its storage to the next) equals fresh sets bit for bit; fusion_only releases R, U, V.
TEST(SensorSetsRandom, RecycledSetsEqualFresh) {
  std::mt19937 rng(20140607);
  const Lattice lattice(0.1, Box{Vec3(-2.0, -2.0, -1.5), Vec3(2.0, 2.0, 1.5)});
  SensorSets recycled;
  std::size_t total = 0;
  for (int trial = 0; trial < 6; ++trial) {
    SCOPED_TRACE("trial " + std::to_string(trial));
    const sensor::Sensor s = trial % 3 == 0   ? testing::make_camera(80, 60)
                             : trial % 3 == 1 ? testing::make_laser()
                                              : testing::make_lidar();
    const Isometry3 T = random_pose(rng, false);
    auto rays = rendered(rng, s, T);
    const VoxelMask half = random_mask(rng, lattice.size(), 0.5);
    for (FreeSpace mode : {FreeSpace::strict, FreeSpace::paper}) {
      const PreparedRays prepared = prepare_rays(lattice, s, T, rays, Config{mode});
      for (Outputs outputs : {Outputs::all, Outputs::fusion_only, Outputs::all})
        for (bool restricted : {true, false}) {
          Config config{mode};
          config.outputs = outputs;
          if (restricted) config.restrict_to = half;
          compute_sensor_sets_into(prepared, config, recycled);
          expect_equal(recycled, compute_sensor_sets(prepared, config));
          if (outputs == Outputs::fusion_only) {
            EXPECT_TRUE(recycled.R.empty() && recycled.U.empty() && recycled.V.empty());
          }
          total += closerange::count(recycled.O) + closerange::count(recycled.F);
        }
    }
  }
  EXPECT_GT(total, 1000u);
  // A recycled set from another lattice's size is resized.
  const Lattice coarse(0.2, Box{Vec3(-2.0, -2.0, -1.5), Vec3(2.0, 2.0, 1.5)});
  const sensor::Sensor lidar = testing::make_lidar();
  const PreparedRays prepared =
      prepare_rays(coarse, lidar, Isometry3::Identity(), testing::render(lidar, Isometry3::Identity(), {}));
  compute_sensor_sets_into(prepared, {}, recycled);
  EXPECT_EQ(recycled.O.size(), coarse.size());
  expect_equal(recycled, compute_sensor_sets(prepared));
}

//! Scanners at a finer lattice (their crossing cells are walked ray by ray): still contain the traversal's sets.
TEST(SensorSetsRandom, ScannersAtFiveCentimetresContainTraversal) {
  std::mt19937 rng(20140603);
  const Lattice lattice(0.05, Box{Vec3(-1.5, -1.5, -1.0), Vec3(1.5, 1.5, 1.0)});
  std::size_t total_f = 0;
  for (int trial = 0; trial < 6; ++trial) {
    SCOPED_TRACE("trial " + std::to_string(trial));
    sensor::Sensor s = trial % 2 == 0 ? testing::make_lidar() : testing::make_laser();
    s.invalid = trial % 3 == 0 ? sensor::InvalidPolicy::free : sensor::InvalidPolicy::unknown;
    const Isometry3 T = random_pose(rng, false);
    auto rays = rendered(rng, s, T);
    for (FreeSpace mode : {FreeSpace::strict, FreeSpace::paper}) {
      const SensorSets proj = classify_projection(lattice, s, T, rays, Config{mode});
      expect_contained(proj, classify_traversal(lattice, s, T, rays, Config{mode}));
      total_f += closerange::count(proj.F);
    }
  }
  EXPECT_GT(total_f, 100u);
}

//! A prepared frame placed at another pose (the platform moved) classifies bit for bit as a fresh preparation at
//! that pose, whole and restricted, in both free-space modes.
TEST(SensorSetsRandom, PlacedEqualsFreshPreparation) {
  std::mt19937 rng(20140604);
  const Lattice lattice(0.1, Box{Vec3(-2.0, -2.0, -1.5), Vec3(2.0, 2.0, 1.5)});
  std::uniform_real_distribution<double> unit(0.0, 1.0), small(-0.05, 0.05);
  std::size_t total = 0;
  for (int trial = 0; trial < 9; ++trial) {
    SCOPED_TRACE("trial " + std::to_string(trial));
    sensor::Sensor s = trial % 3 == 0   ? testing::make_camera(80, 60)
                       : trial % 3 == 1 ? testing::make_laser()
                                        : testing::make_lidar();
    if (trial % 2 == 1) s.invalid = sensor::InvalidPolicy::obstacle;
    const Isometry3 T = random_pose(rng, false);
    auto rays = rendered(rng, s, T);
    // A small motion (odometry between fused frames) and a large one.
    Isometry3 motion = Isometry3::Identity();
    motion.linear() = Eigen::AngleAxisd(small(rng), Vec3::UnitZ()).toRotationMatrix();
    motion.translation() = Vec3(small(rng), small(rng), 0.0);
    const Isometry3 moved = trial % 2 == 0 ? motion * T : random_pose(rng, false);
    const VoxelMask half = random_mask(rng, lattice.size(), 0.5);
    for (FreeSpace mode : {FreeSpace::strict, FreeSpace::paper}) {
      const PreparedRays prepared = prepare_rays(lattice, s, T, rays, Config{mode});
      const PreparedRays placed = place_prepared(prepared, moved);
      const PreparedRays fresh = prepare_rays(lattice, s, moved, rays, Config{mode});
      EXPECT_EQ(placed.rays, prepared.rays);  // the table is shared, not rebuilt
      EXPECT_EQ(placed.obstacle_cells, fresh.obstacle_cells);
      Config config{mode};
      expect_equal(compute_sensor_sets(placed, config), compute_sensor_sets(fresh, config));
      expect_equal(compute_sensor_sets(placed, config), compute_sensor_sets(lattice, s, moved, rays, config));
      config.restrict_to = half;
      const SensorSets split = compute_sensor_sets(placed, config);
      expect_equal(split, compute_sensor_sets(lattice, s, moved, rays, config));
      total += closerange::count(split.O) + closerange::count(split.F) + placed.obstacle_cells.size();
      // Placed back where it was prepared: the original.
      EXPECT_EQ(place_prepared(placed, T).obstacle_cells, prepared.obstacle_cells);
    }
  }
  EXPECT_GT(total, 1000u);
  const PreparedRays prepared = prepare_rays(lattice, testing::make_laser(), Isometry3::Identity(),
                                             testing::render(testing::make_laser(), Isometry3::Identity(), {}));
  Isometry3 bad = Isometry3::Identity();
  bad.translation().x() = NAN;
  EXPECT_THROW(place_prepared(prepared, bad), std::invalid_argument);
}

//! A pose that turns about z only, as a mast-mounted lidar's: the projection takes its column-by-column path.
Isometry3 upright_pose(std::mt19937& rng) {
  std::uniform_real_distribution<double> pos(-1.0, 1.0), angle(-M_PI, M_PI);
  Isometry3 T = Isometry3::Identity();
  T.linear() = Eigen::AngleAxisd(angle(rng), Vec3::UnitZ()).toRotationMatrix();
  T.translation() = Vec3(pos(rng), pos(rng), pos(rng));
  if (rng() % 4 == 0) T.translation().z() = 0.3;  // the sensor's plane on a lattice plane (z = 0 in the sensor frame)
  return T;
}

//! An upright lidar, column by column: its sets contain the per-ray traversal's (O, R, U, V ⊇; F ⊆; P equal) and
//! the node hierarchy's, the path every other pose takes (O, R, U, V ⊇; F ⊆; P equal), nearly equal to the latter;
//! restricted, the unrestricted sets intersected with the restriction.
TEST(SensorSetsRandom, UprightLidarColumnsContainReferences) {
  std::mt19937 rng(20140608);
  std::size_t o_columns = 0, o_nodes = 0, f_columns = 0, f_nodes = 0, f_trav = 0;
  for (int trial = 0; trial < 12; ++trial) {
    SCOPED_TRACE("trial " + std::to_string(trial));
    const Lattice lattice = testing::lidar_trial_lattice(trial);
    const sensor::Sensor s = testing::lidar_trial_sensor(trial);
    const Isometry3 T = upright_pose(rng);
    auto rays = rendered(rng, s, T);
    const VoxelMask half = random_mask(rng, lattice.size(), 0.5);
    for (FreeSpace mode : {FreeSpace::strict, FreeSpace::paper}) {
      const PreparedRays prepared = prepare_rays(lattice, s, T, rays, Config{mode});
      const SensorSets columns = compute_sensor_sets(prepared, Config{mode});
      const SensorSets nodes = detail::compute_sensor_sets_by_nodes(prepared, Config{mode});
      const SensorSets trav = classify_traversal(lattice, s, T, rays, Config{mode});
      expect_contained(columns, trav);
      expect_contained(columns, nodes);
      expect_equal(columns, classify_projection(lattice, s, T, rays, Config{mode}));
      Config restricted{mode};
      restricted.restrict_to = half;
      expect_equal(compute_sensor_sets(prepared, restricted), intersected(columns, half));
      o_columns += closerange::count(columns.O) + closerange::count(columns.U);
      o_nodes += closerange::count(nodes.O) + closerange::count(nodes.U);
      f_columns += closerange::count(columns.F), f_nodes += closerange::count(nodes.F);
      f_trav += closerange::count(trav.F);
    }
  }
  EXPECT_GT(o_nodes, 10000u);
  EXPECT_GT(f_nodes, 10000u);
  // Nearly the node hierarchy's sets: a few voxels more hidden, a few fewer free.
  EXPECT_LE(static_cast<double>(o_columns), 1.01 * static_cast<double>(o_nodes));
  EXPECT_GE(static_cast<double>(f_columns), 0.99 * static_cast<double>(f_nodes));
  std::printf("upright lidar: O+U %zu columns, %zu nodes; F %zu columns, %zu nodes, %zu traversal\n", o_columns,
              o_nodes, f_columns, f_nodes, f_trav);
}

//! compute_sensor_bits_into, one SensorBits recycled through sensors (an upright lidar by columns, a tilted one by
//! nodes), restrictions and outputs: every set's bits are the byte masks' members, bit for bit; fusion_only leaves
//! R, U, V of size 0.
TEST(SensorSetsRandom, BitsEqualByteMasks) {
  std::mt19937 rng(20140609);
  const Lattice lattice(0.1, Box{Vec3(-2.0, -2.0, -1.5), Vec3(2.0, 2.0, 1.5)});
  SensorBits bits;
  std::size_t total = 0;
  for (int trial = 0; trial < 8; ++trial) {
    SCOPED_TRACE("trial " + std::to_string(trial));
    const sensor::Sensor s = trial % 4 == 0   ? testing::make_camera(80, 60)
                             : trial % 4 == 1 ? testing::make_laser()
                                              : testing::make_lidar();
    const Isometry3 T = trial % 4 == 3 ? upright_pose(rng) : random_pose(rng, false);
    auto rays = rendered(rng, s, T);
    const VoxelMask half = random_mask(rng, lattice.size(), 0.5);
    for (FreeSpace mode : {FreeSpace::strict, FreeSpace::paper}) {
      const PreparedRays prepared = prepare_rays(lattice, s, T, rays, Config{mode});
      for (Outputs outputs : {Outputs::all, Outputs::fusion_only})
        for (bool restricted : {true, false}) {
          Config config{mode};
          config.outputs = outputs;
          if (restricted) config.restrict_to = half;
          compute_sensor_bits_into(prepared, config, bits);
          const SensorSets sets = compute_sensor_sets(prepared, config);
          for (const auto& [b, m] : {std::pair{&bits.P, &sets.P},
                                     {&bits.O, &sets.O},
                                     {&bits.R, &sets.R},
                                     {&bits.U, &sets.U},
                                     {&bits.F, &sets.F},
                                     {&bits.V, &sets.V}}) {
            if (m->empty()) {
              EXPECT_EQ(b->size(), 0u);
            } else {
              EXPECT_EQ(*b, fuse::pack(*m));
            }
          }
          EXPECT_EQ(outputs == Outputs::fusion_only, sets.R.empty() && sets.U.empty() && sets.V.empty());
          total += bits.O.count() + bits.F.count();
        }
    }
  }
  EXPECT_GT(total, 1000u);
}

//! An upright laser (scan plane horizontal, as on a mobile base) shares azimuths between corners that differ in z
//! and skips corners off its plane: the same sets, bit for bit, as the reference that computes every corner, and
//! they contain the traversal's.
TEST(SensorSetsRandom, UprightLaserEqualsReference) {
  std::mt19937 rng(20140610);
  std::size_t hidden = 0, seen = 0;
  for (int trial = 0; trial < 8; ++trial) {
    SCOPED_TRACE("trial " + std::to_string(trial));
    const double r = trial < 5 ? 0.1 : 0.05;
    const Lattice lattice(r, Box{Vec3(-2.0, -2.0, -1.5), Vec3(2.0, 2.0, 1.5)});
    sensor::Sensor s = testing::make_laser();
    s.invalid = trial % 2 ? sensor::InvalidPolicy::free : sensor::InvalidPolicy::unknown;
    const Isometry3 T = upright_pose(rng);
    auto rays = rendered(rng, s, T);
    const VoxelMask half = random_mask(rng, lattice.size(), 0.5);
    for (FreeSpace mode : {FreeSpace::strict, FreeSpace::paper})
      for (bool restricted : {false, true}) {
        Config config{mode};
        if (restricted) config.restrict_to = half;
        const PreparedRays prepared = prepare_rays(lattice, s, T, rays, config);
        const SensorSets fast = compute_sensor_sets(prepared, config);
        expect_equal(fast, detail::compute_sensor_sets_by_nodes(prepared, config));
        if (!restricted) expect_contained(fast, classify_traversal(lattice, s, T, rays, config));
        hidden += closerange::count(fast.O) + closerange::count(fast.U), seen += closerange::count(fast.V);
      }
  }
  EXPECT_GT(hidden, 1000u);
  EXPECT_GT(seen, 10000u);
}

//! The restriction as bits (Config::restrict_bits) gives the sets of the same restriction as a mask, for every sensor
//! kind and both methods; a wrong size or both given are rejected.
TEST(SensorSetsRandom, RestrictBitsEqualRestrictMask) {
  std::mt19937 rng(20140611);
  const Lattice lattice(0.1, Box{Vec3(-2.0, -2.0, -1.5), Vec3(2.0, 2.0, 1.5)});
  std::size_t total = 0;
  for (int trial = 0; trial < 8; ++trial) {
    SCOPED_TRACE("trial " + std::to_string(trial));
    const sensor::Sensor s = trial % 4 == 0   ? testing::make_camera(80, 60)
                             : trial % 4 == 1 ? testing::make_laser()
                                              : testing::make_lidar();
    const Isometry3 T = trial % 4 == 3 ? upright_pose(rng) : random_pose(rng, false);
    auto rays = rendered(rng, s, T);
    const double p = trial < 4 ? 0.5 : 0.05;  // dense and sparse restrictions
    const VoxelMask half = random_mask(rng, lattice.size(), p);
    const fuse::CellBits bits = fuse::pack(half);
    for (Method method : {Method::projection, Method::traversal})
      for (FreeSpace mode : {FreeSpace::strict, FreeSpace::paper}) {
        Config by_mask{mode, method}, by_bits{mode, method};
        by_mask.restrict_to = half;
        by_bits.restrict_bits = &bits;
        const SensorSets a = compute_sensor_sets(lattice, s, T, rays, by_mask);
        expect_equal(compute_sensor_sets(lattice, s, T, rays, by_bits), a);
        if (method == Method::projection) {
          const PreparedRays prepared = prepare_rays(lattice, s, T, rays, by_bits);
          expect_equal(compute_sensor_sets(prepared, by_bits), a);
          SensorBits out;
          by_bits.outputs = Outputs::fusion_only;
          compute_sensor_bits_into(prepared, by_bits, out);
          EXPECT_EQ(out.O, fuse::pack(a.O));
          EXPECT_EQ(out.F, fuse::pack(a.F));
          EXPECT_EQ(out.P, fuse::pack(a.P));
        }
        total += closerange::count(a.O) + closerange::count(a.F);
      }
  }
  EXPECT_GT(total, 1000u);
  const sensor::Sensor s = testing::make_lidar();
  const auto rays = testing::render(s, Isometry3::Identity(), {});
  const fuse::CellBits wrong(lattice.size() + 1), right(lattice.size());
  const VoxelMask mask(lattice.size(), 1);
  Config config;
  config.restrict_bits = &wrong;
  EXPECT_THROW(compute_sensor_sets(lattice, s, Isometry3::Identity(), rays, config), std::invalid_argument);
  config.restrict_bits = &right;
  config.restrict_to = mask;
  EXPECT_THROW(compute_sensor_sets(lattice, s, Isometry3::Identity(), rays, config), std::invalid_argument);
}

TEST(SensorSetsRandom, PreparedRejectsBadConfig) {
  const Lattice lattice(0.1, Box{Vec3(-1.0, -1.0, -1.0), Vec3(1.0, 1.0, 1.0)});
  const sensor::Sensor s = testing::make_camera(16, 12);
  const auto rays = testing::render(s, Isometry3::Identity(), {});
  const PreparedRays prepared = prepare_rays(lattice, s, Isometry3::Identity(), rays);
  Config traversal;
  traversal.method = Method::traversal;
  EXPECT_THROW(compute_sensor_sets(prepared, traversal), std::invalid_argument);
  const VoxelMask short_mask(3, 1);
  Config bad;
  bad.restrict_to = short_mask;
  EXPECT_THROW(compute_sensor_sets(prepared, bad), std::invalid_argument);
  filter::LabelledRays wrong = rays;
  wrong.label.pop_back();
  EXPECT_THROW(prepare_rays(lattice, s, Isometry3::Identity(), wrong), std::invalid_argument);
}

TEST(SensorSetsRandom, RejectsBeamsThatWrapOntoEachOther) {
  // Azimuths are bracketed over one turn: a lidar of 361 columns of 1° (spanning 360°) is rejected by every
  // method, naming the angle; 360 columns (359°) are classified.
  const Lattice lattice(0.1, Box{Vec3(-1.0, -1.0, -1.0), Vec3(1.0, 1.0, 1.0)});
  for (const int count : {360, 361}) {
    sensor::Sensor s = testing::make_lidar();
    auto& lidar = std::get<sensor::Lidar>(s.model);
    lidar.azimuth_increment = std::numbers::pi / 180.0, lidar.azimuth_count = count;
    const auto rays = testing::render(s, Isometry3::Identity(), {});
    for (const Method method : {Method::projection, Method::traversal}) {
      Config config;
      config.method = method;
      if (count == 360) {
        EXPECT_NO_THROW(compute_sensor_sets(lattice, s, Isometry3::Identity(), rays, config));
        continue;
      }
      try {
        compute_sensor_sets(lattice, s, Isometry3::Identity(), rays, config);
        FAIL() << "beams over a full turn must throw";
      } catch (const std::invalid_argument& e) {
        EXPECT_NE(std::string(e.what()).find("angle"), std::string::npos) << e.what();
      }
    }
  }
}

//! Strict free space, checked by brute force: rays sampled densely through each free voxel, each with its
//! bracketing grid rays, which must all pass beyond the sample; and no scene object may lie in a free voxel.
TEST(SensorSetsRandom, StrictFreeOracle) {
  std::mt19937 rng(7);
  const Lattice lattice(0.1, Box{Vec3(-2.0, -2.0, -1.5), Vec3(2.0, 2.0, 1.5)});
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  std::size_t checked = 0;
  for (int trial = 0; trial < 6; ++trial) {
    const sensor::Sensor s = trial % 2 ? testing::make_camera(80, 60) : testing::make_lidar();
    const Isometry3 T = trial < 4 ? random_pose(rng, false) : upright_pose(rng);  // upright: by columns
    const auto scene = random_scene(rng);
    const auto rays = testing::render(s, T, scene);
    const SensorSets proj = classify_projection(lattice, s, T, rays, Config{FreeSpace::strict});
    const Isometry3 T_sensor_base = T.inverse();
    const int w = rays.range.width, h = rays.range.height;
    for (std::size_t i = 0; i < proj.F.size(); ++i) {
      if (!proj.F[i] || unit(rng) > 0.2) continue;
      const Box c = lattice.cell_box(lattice.cell(i));
      for (int k = 0; k < 50; ++k) {
        const Vec3 q_base = c.min + (c.max - c.min).cwiseProduct(Vec3(unit(rng), unit(rng), unit(rng)));
        for (const Primitive& p : scene) {  // no object point in a free voxel
          ASSERT_GT(testing::hit(p, q_base, Vec3::UnitX() * 1e-9), 0.5) << "free voxel holds an object";
        }
        const auto pr = std::visit([&](const auto& m) { return m.project(T_sensor_base * q_base); }, s.model);
        ASSERT_TRUE(pr);
        for (int du = 0; du <= 1; ++du)
          for (int dv = 0; dv <= 1; ++dv) {
            const int u = (static_cast<int>(std::floor(pr->u)) + du + w) % w;
            const int v = std::clamp(static_cast<int>(std::floor(pr->v)) + dv, 0, h - 1);
            const std::size_t r = std::size_t(v) * w + u;
            const double rmax = sensor::range_max(s.model);
            if (rays.label[r] == filter::RayLabel::none) {  // a no return frees only under `free`, to range max
              ASSERT_EQ(s.invalid, sensor::InvalidPolicy::free);
              ASSERT_GT(rmax - s.noise.margin(rmax), pr->value);
            } else {
              ASSERT_GT(rays.range.value[r] - s.noise.margin(rays.range.value[r]), pr->value);
            }
          }
        ++checked;
      }
    }
  }
  EXPECT_GT(checked, 1000u);
}

//! The node hierarchy's whole-node verdicts (settle_node; a camera's 2x2x2 leaves tried whole first) equal every
//! voxel classified on its own (detail::compute_sensor_sets_by_voxels), bit for bit: cameras (also with a narrow
//! range and a wide noise margin, so that nodes lie beyond the range or are hidden by obstacle no-returns), the
//! laser and the lidar; both free-space modes, with and without a restriction, all six sets and P, O, F alone.
//! (The reference also makes each camera voxel's footprint from its own 8 corners, the fast path from rows of
//! vertex squares: classify_camera_cells.)
TEST(SensorSetsRandom, SettledNodesEqualVoxelByVoxel) {
  std::mt19937 rng(20261218);
  const Lattice lattice(0.1, Box{Vec3(-2.0, -2.0, -1.5), Vec3(2.0, 2.0, 1.5)});
  std::size_t total = 0;
  for (int trial = 0; trial < 8; ++trial) {
    SCOPED_TRACE("trial " + std::to_string(trial));
    sensor::Sensor s = trial % 4 == 2   ? testing::make_laser()
                       : trial % 4 == 3 ? testing::make_lidar()
                                        : testing::make_camera(80, 60);
    if (trial % 4 == 1) {
      auto& camera = std::get<sensor::DepthCamera>(s.model);
      camera.range_min = 0.9, camera.range_max = 2.2;
      s.noise = sensor::NoiseModel{0.05, 0.0, 0.0, 3.0};  // a 0.15 m margin
      s.invalid = trial == 1 ? sensor::InvalidPolicy::obstacle : sensor::InvalidPolicy::free;
    }
    const Isometry3 T = random_pose(rng, false);
    auto rays = rendered(rng, s, T);
    const VoxelMask half = random_mask(rng, lattice.size(), 0.5);
    for (FreeSpace mode : {FreeSpace::strict, FreeSpace::paper}) {
      const PreparedRays prepared = prepare_rays(lattice, s, T, rays, Config{mode});
      for (bool restricted : {false, true})
        for (Outputs outputs : {Outputs::all, Outputs::fusion_only}) {
          Config config{mode};
          if (restricted) config.restrict_to = half;
          config.outputs = outputs;
          const SensorSets voxels = detail::compute_sensor_sets_by_voxels(prepared, config);
          expect_equal(detail::compute_sensor_sets_by_nodes(prepared, config), voxels);
          if (trial % 4 != 3) expect_equal(compute_sensor_sets(prepared, config), voxels);
          total += closerange::count(voxels.O) + closerange::count(voxels.F);
        }
    }
  }
  EXPECT_GT(total, 1000u);
}
}  // namespace
}  // namespace closerange::classify
