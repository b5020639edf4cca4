//! The projection's min tables (PreparedTable::table) against their definition, and the sets read from a table
//! sized to the lattice's resolution (PreparedTable::min_level) against those read from tables holding other levels.
#include <gtest/gtest.h>
#include <closerange/classify/projection.hpp>

#include "classify/ray_span.hpp"
#include "classify/scene.hpp"

#include <algorithm>
#include <bit>
#include <random>

namespace closerange::classify {
namespace {

using testing::Primitive;
using testing::random_box_scene;

//! The table of PreparedTable's definition for a grid of w × h rays whose level 0 is `level0` and whose levels above
//! 0 start at `min_level` (clamped as RayTable clamps it, returned in `min_level`): every window min by brute force
//! (per row over the window's columns, then over its rows).
std::vector<int16_t> table_by_definition(const int16_t* level0, int w, int h, int& min_level) {
  int levels = 1;
  while (levels < 7 && (1 << levels) <= w) ++levels;
  if (min_level >= 2) levels = std::min(levels, std::max(min_level + 2, 5));  // sized tables stop there
  min_level = std::clamp(min_level, 1, std::max(1, levels - 1));
  const int pad = (1 << min_level) - 1, kv = static_cast<int>(std::bit_width(static_cast<unsigned>(h))) - 1;
  const std::size_t n0 = 4 * std::size_t(w) * h, level = 4 * std::size_t(w + pad) * (h + pad);
  std::vector<int16_t> table(level0, level0 + n0);
  if (levels <= 1) return table;
  table.resize(n0 + level * std::size_t(levels - min_level), 0);
  std::vector<int16_t> rows(4 * std::size_t(w + pad) * h);  // per row v and window start u: the min over columns
  for (int k = min_level; k < levels; ++k) {
    const int ww = 1 << k, wh = 1 << std::min(k, kv);
    for (int v = 0; v < h; ++v)
      for (int u = -pad; u < w; ++u)
        for (int c = 0; c < 4; ++c) {
          int16_t m = 32767;
          for (int x = std::max(u, 0); x < std::min(u + ww, w); ++x)
            m = std::min(m, level0[4 * (std::size_t(v) * w + x) + c]);
          rows[4 * (std::size_t(v) * (w + pad) + u + pad) + c] = m;
        }
    int16_t* out = table.data() + n0 + std::size_t(k - min_level) * level;
    for (int v = -pad; v < h; ++v)
      for (int u = -pad; u < w; ++u)
        for (int c = 0; c < 4; ++c) {
          int16_t m = 32767;
          for (int y = std::max(v, 0); y < std::min(v + wh, h); ++y)
            m = std::min(m, rows[4 * (std::size_t(y) * (w + pad) + u + pad) + c]);
          out[4 * (std::size_t(v + pad) * (w + pad) + u + pad) + c] = m;
        }
  }
  return table;
}

//! `prepared` with its table replaced by the definition's table of the levels from `min_level` on.
PreparedRays with_levels_from(const PreparedRays& prepared, int min_level) {
  const std::vector<int16_t> table =
      table_by_definition(prepared.rays->table.get(), prepared.width, prepared.height, min_level);
  auto t = std::make_shared<PreparedTable>();
  t->table_size = table.size();
  t->table.reset(new int16_t[table.size()]);
  std::copy(table.begin(), table.end(), t->table.get());
  t->min_level = min_level;
  t->obstacle_rays = prepared.rays->obstacle_rays;
  t->obstacle_values = prepared.rays->obstacle_values;
  t->obstacle_row_begin = prepared.rays->obstacle_row_begin;
  t->row_table = prepared.rays->row_table;
  t->row_levels = prepared.rays->row_levels;
  PreparedRays copy = prepared;
  copy.rays = std::move(t);
  return copy;
}

//! A camera pose near the box's centre, looking anywhere.
Isometry3 random_pose(std::mt19937& rng) {
  std::uniform_real_distribution<double> pos(-0.8, 0.8), angle(-M_PI, M_PI);
  Isometry3 T = Isometry3::Identity();
  T.linear() = (Eigen::AngleAxisd(angle(rng), Vec3::UnitZ()) * Eigen::AngleAxisd(angle(rng), Vec3::UnitY()) *
                Eigen::AngleAxisd(angle(rng), Vec3::UnitX()))
                   .toRotationMatrix();
  T.translation() = Vec3(pos(rng), pos(rng), pos(rng));
  return T;
}

//! Random rays: every 5th a no return, every 7th a too-close, beyond-range or infinite value.
filter::LabelledRays rendered(std::mt19937& rng, const sensor::Sensor& s, const Isometry3& T) {
  auto rays = testing::render(s, T, random_box_scene(rng));
  const double rmin = sensor::range_min(s.model), rmax = sensor::range_max(s.model);
  for (std::size_t i = 0; i < rays.label.size(); i += 5) rays.label[i] = filter::RayLabel::none;
  for (std::size_t i = 3; i < rays.label.size(); i += 7) {
    if (rays.label[i] == filter::RayLabel::none) continue;
    const int pick = static_cast<int>(rng() % 3);
    rays.range.value[i] = pick == 0   ? static_cast<float>(0.5 * rmin)
                          : pick == 1 ? static_cast<float>(rmax + 0.5)
                                      : std::numeric_limits<float>::infinity();
  }
  return rays;
}

void expect_equal(const SensorSets& a, const SensorSets& b) {
  EXPECT_EQ(a.P, b.P);
  EXPECT_EQ(a.O, b.O);
  EXPECT_EQ(a.R, b.R);
  EXPECT_EQ(a.U, b.U);
  EXPECT_EQ(a.F, b.F);
  EXPECT_EQ(a.V, b.V);
}

//! Level 0 from each ray's span, and the whole table (its levels from PreparedTable::min_level, padded and clipped
//! at the grid's edges) equal to the definition's, for cameras whose tables start at levels 1 to 3 and scanners.
TEST(RayTable, MatchesDefinition) {
  std::mt19937 rng(20140605);
  int highest_min_level = 0;
  for (int trial = 0; trial < 8; ++trial) {
    SCOPED_TRACE("trial " + std::to_string(trial));
    sensor::Sensor s = trial == 6       ? testing::make_laser()
                       : trial == 7     ? testing::make_lidar()
                       : trial % 2 == 0 ? testing::make_camera(70 + trial, 45 + trial)
                                        : testing::make_camera(320 + trial, 240 + trial);
    s.invalid = trial % 3 == 0   ? sensor::InvalidPolicy::free
                : trial % 3 == 1 ? sensor::InvalidPolicy::obstacle
                                 : sensor::InvalidPolicy::unknown;
    if (trial == 4) s.noise = sensor::NoiseModel{0.0, 0.0, 0.0, 3.0};
    const double r = trial < 4 ? 0.1 : 0.05;
    const Lattice lattice(r, Box{Vec3(-2.0, -2.0, -1.5), Vec3(2.0, 2.0, 1.5)});
    const Isometry3 T = random_pose(rng);
    const auto rays = rendered(rng, s, T);
    const PreparedRays prepared = prepare_rays(lattice, s, T, rays);
    const int w = prepared.width, h = prepared.height;
    const double rmin = sensor::range_min(s.model), rmax = sensor::range_max(s.model);
    const int16_t* table = prepared.rays->table.get();
    for (std::size_t i = 0; i < std::size_t(w) * h; ++i) {
      const detail::RaySpan span = detail::ray_span(rays.label[i], rays.range.value[i], rmin, rmax, s.invalid, s.noise);
      const double mm = span.free_end * 1000.0;
      const int f = !(span.free_end > 0.0) ? 0 : mm >= 65534.0 ? 65534 : static_cast<int>(mm);
      for (int c = 0; c < 3; ++c) {
        ASSERT_EQ(table[4 * i + c], c == static_cast<int>(span.hidden) ? f - 32768 : 32767) << "ray " << i;
      }
      ASSERT_EQ(table[4 * i + 3], 32767 - f) << "ray " << i;
    }
    // The obstacle points, made on the way.
    const detail::ObstaclePoints points = detail::obstacle_points(s, rays);
    EXPECT_EQ(prepared.rays->obstacle_rays, points.ray);
    EXPECT_EQ(prepared.rays->obstacle_values, points.value);
    EXPECT_EQ(prepared.rays->obstacle_row_begin, points.row_begin);
    int min_level = prepared.rays->min_level;
    const std::vector<int16_t> expected = table_by_definition(table, w, h, min_level);
    EXPECT_EQ(min_level, prepared.rays->min_level);  // already within the levels there are
    ASSERT_EQ(prepared.rays->table_size, expected.size());
    for (std::size_t i = 0; i < expected.size(); ++i) ASSERT_EQ(table[i], expected[i]) << "entry " << i;
    if (std::holds_alternative<sensor::DepthCamera>(s.model)) {
      highest_min_level = std::max(highest_min_level, min_level);
    } else {
      EXPECT_EQ(min_level, 1);  // scanners read every level
    }
  }
  EXPECT_GE(highest_min_level, 3);  // padding of 7 windows before the grid tested
}

//! The sets read from the table sized to the resolution equal those read from every level (min level 1) and from
//! tables starting higher than the footprints need (their narrow footprints inside the grid read ray by ray), bit
//! for bit, whole box and restricted; also for the frame placed farther from the box than it was prepared for.
TEST(RayTable, SizedTableGivesTheSameSets) {
  std::mt19937 rng(20141225);
  std::size_t checked = 0;
  for (int trial = 0; trial < 6; ++trial) {
    SCOPED_TRACE("trial " + std::to_string(trial));
    sensor::Sensor s = testing::make_camera(trial < 3 ? 200 : 320, trial < 3 ? 150 : 240,
                                            trial % 3 == 0   ? sensor::InvalidPolicy::unknown
                                            : trial % 3 == 1 ? sensor::InvalidPolicy::free
                                                             : sensor::InvalidPolicy::obstacle);
    if (trial % 2 == 1) s.noise = sensor::NoiseModel{0.0, 0.0, 0.0029, 3.0};
    const double r = trial < 3 ? 0.1 : 0.05;
    const Lattice lattice(r, Box{Vec3(-2.0, -2.0, -1.5), Vec3(2.0, 2.0, 1.5)});
    const Isometry3 T = random_pose(rng);
    const auto rays = rendered(rng, s, T);
    VoxelMask half(lattice.size(), 0);
    for (auto& b : half) b = static_cast<uint8_t>(rng() % 2);
    const FreeSpace mode = trial % 2 == 0 ? FreeSpace::strict : FreeSpace::paper;
    const PreparedRays prepared = prepare_rays(lattice, s, T, rays, Config{mode});
    const int m = prepared.rays->min_level;
    EXPECT_GE(m, 2);
    // Moved 2 m away from the box's centre: narrower footprints than the table was sized for.
    Isometry3 far = T;
    far.translation() += 2.0 * (T.translation().norm() > 1e-3 ? T.translation().normalized() : Vec3::UnitX());
    for (const Isometry3& pose : {T, far}) {
      const PreparedRays placed = place_prepared(prepared, pose);
      const PreparedRays fresh = prepare_rays(lattice, s, pose, rays, Config{mode});
      for (const bool restricted : {false, true}) {
        Config config{mode};
        if (restricted) config.restrict_to = half;
        const SensorSets sets = compute_sensor_sets(placed, config);
        expect_equal(sets, compute_sensor_sets(fresh, config));
        for (const int from : {1, m + 1, m + 3}) {
          SCOPED_TRACE("levels from " + std::to_string(from));
          expect_equal(sets, compute_sensor_sets(with_levels_from(placed, from), config));
        }
        checked += closerange::count(sets.O) + closerange::count(sets.F);
      }
    }
  }
  EXPECT_GT(checked, 10000u);
}

//! A recycled table's storage is reused when nothing else holds it and it is large enough, never otherwise, and the
//! preparation is bit for bit a fresh one's (table, obstacle points, sets); reserve_table's storage serves the first.
TEST(RayTable, RecycledTableEqualsFresh) {
  std::mt19937 rng(20141226);
  const Lattice coarse(0.1, Box{Vec3(-2.0, -2.0, -1.5), Vec3(2.0, 2.0, 1.5)});
  const Lattice fine(0.05, coarse.bounds());
  for (const sensor::Sensor& s : {testing::make_camera(320, 240), testing::make_laser(), testing::make_lidar()}) {
    SCOPED_TRACE(s.name);
    const Isometry3 T = random_pose(rng);
    std::shared_ptr<const PreparedTable> spare = reserve_table(coarse, s, T);
    for (int frame = 0; frame < 4; ++frame) {
      SCOPED_TRACE("frame " + std::to_string(frame));
      const Lattice& lattice = frame == 2 ? fine : coarse;  // frame 2 may need a larger table (min level lower)
      const auto rays = rendered(rng, s, T);
      const PreparedRays fresh = prepare_rays(lattice, s, T, rays);
      const int16_t* storage = spare->table.get();
      const bool reusable = spare->table_capacity >= fresh.rays->table_size;
      const std::shared_ptr<const PreparedTable> held = frame == 3 ? spare : nullptr;  // shared: not reused
      PreparedRays recycled = prepare_rays(lattice, s, T, rays, Config{}, std::move(spare));
      EXPECT_EQ(recycled.rays->table.get() == storage, reusable && frame != 3);
      ASSERT_EQ(recycled.rays->table_size, fresh.rays->table_size);
      EXPECT_TRUE(std::equal(fresh.rays->table.get(), fresh.rays->table.get() + fresh.rays->table_size,
                             recycled.rays->table.get()));
      EXPECT_EQ(recycled.rays->row_table, fresh.rays->row_table);
      EXPECT_EQ(recycled.obstacle_cells, fresh.obstacle_cells);
      expect_equal(compute_sensor_sets(recycled), compute_sensor_sets(fresh));
      if (held) {
        EXPECT_EQ(held->table.get(), storage);  // untouched
      }
      spare = recycled.rays;
      // The next frame's preparation is given the only reference (as the pipeline retires a frame).
      recycled.rays.reset();
    }
  }
}

}  // namespace
}  // namespace closerange::classify
