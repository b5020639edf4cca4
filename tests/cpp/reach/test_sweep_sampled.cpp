//! The sampled sweep of cubes (docs/reachability.md (b)–(d), (c')) on its own: random sets of cells
//! with random time levels swept about oblique axes and along them, against dense samples of every
//! point of every input cube at dense angles (cell by cell: reached, at no greater time), and the
//! front cubes (SampledCubes::front, the default) against every boundary cube through the whole
//! interval (the reference): a subset of its cells, each at no earlier time.
#include "reach/sweep.hpp"

#include <gtest/gtest.h>

#include <closerange/reach/reachability_grid.hpp>

#include <cmath>
#include <iostream>
#include <map>
#include <random>
#include <set>
#include <tuple>
#include <vector>

namespace closerange::reach {
namespace {

using detail::Entry;
using detail::kInf;
using detail::Scratch;
using detail::Sweep;
using detail::WorkGrid;

constexpr double kTimeSlack = 1e-6;  // s, float rounding of stored times

struct Key {
  int x, y, z;
  bool operator<(const Key& o) const { return std::tie(x, y, z) < std::tie(o.x, o.y, o.z); }
  bool operator==(const Key& o) const { return x == o.x && y == o.y && z == o.z; }
};
Key key(const Vec3i& c) { return Key{c.x(), c.y(), c.z()}; }

//! A blob of cells about the origin (an ellipsoid with bumps), times growing outwards in levels of 0.1 s.
std::vector<Entry> random_blob(std::mt19937& rng, double h) {
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  const Vec3 semi(0.05 + 0.15 * unit(rng), 0.05 + 0.15 * unit(rng), 0.05 + 0.15 * unit(rng));
  const Vec3 centre(0.2 * unit(rng) - 0.1, 0.2 * unit(rng) - 0.1, 0.2 * unit(rng) - 0.1);
  std::vector<Entry> cells;
  const int n = static_cast<int>(std::ceil(0.4 / h)) + 1;
  for (int z = -n; z <= n; ++z) {
    for (int y = -n; y <= n; ++y) {
      for (int x = -n; x <= n; ++x) {
        const Vec3 p = (Vec3(x, y, z).array() + 0.5).matrix() * h;
        const double d = ((p - centre).array() / semi.array()).matrix().norm();
        if (d > 1.0 && !(d < 1.3 && unit(rng) < 0.3)) continue;  // ragged edge
        const float time = static_cast<float>(0.1 * std::floor(std::min(d, 1.29) * 3.0 + (unit(rng) < 0.1 ? 1 : 0)));
        cells.push_back(Entry{Vec3i(x, y, z), time});
      }
    }
  }
  return cells;
}

//! The sampled sweep of `cells` by joint j (SampledCubes front or not): cell -> least time.
std::map<Key, float> sweep(const std::vector<Entry>& cells, const Sweep& j, double h, bool front, Scratch& scratch) {
  const double step = h, time_step = 0.1;
  // A grid holding a full turn of the blob (|p| < 0.65 m) about an axis through a point within 0.55 m.
  const int n = static_cast<int>(std::ceil(1.9 / h)) + 4;
  WorkGrid grid(h, Vec3i::Constant(-n), Vec3i::Constant(2 * n + 1), scratch);
  for (const Entry& e : cells) grid.add_input(e);
  detail::sweep_cells_sampled(grid, j, step, time_step, front);
  grid.clear_input();
  EXPECT_FALSE(grid.clipped());
  std::vector<Entry> out;
  grid.take_output(out);
  std::map<Key, float> times;
  for (const Entry& e : out) times[key(e.cell)] = e.time;
  return times;
}

Sweep random_joint(std::mt19937& rng, int trial) {
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  std::normal_distribution<double> normal(0.0, 1.0);
  Sweep j;
  j.prismatic = trial % 4 == 3;
  j.axis = Vec3(normal(rng), normal(rng), normal(rng)).normalized();
  if (trial % 5 == 4) j.axis = Vec3::UnitX();  // lattice-aligned: the coordinate is kept
  if (trial % 5 == 4) j.aligned = 0;
  j.origin = Vec3(0.6 * unit(rng) - 0.3, 0.6 * unit(rng) - 0.3, 0.6 * unit(rng) - 0.3);
  const double v = 0.5 + 2.0 * unit(rng);
  j.inv_velocity = 1.0 / v;
  const double reach = v * 0.5 * (j.prismatic ? 0.5 : 1.0);
  // Intervals off-centre and at a limit (lower or upper 0) too.
  j.lower = trial % 7 == 1 ? 0.0 : -reach * (0.2 + 0.8 * unit(rng));
  j.upper = trial % 7 == 2 ? 0.0 : reach * (0.2 + 0.8 * unit(rng));
  return j;
}

TEST(ReachSweepSampled, FrontCubesCoverDenseAnglesAndAreASubsetOfTheReference) {
  std::mt19937 rng(3);
  Scratch scratch;
  std::size_t front_total = 0, reference_total = 0;
  for (int trial = 0; trial < 14; ++trial) {
    const double h = trial % 2 == 0 ? 0.05 : 0.08;
    const std::vector<Entry> cells = random_blob(rng, h);
    const Sweep j = random_joint(rng, trial);
    const std::map<Key, float> front = sweep(cells, j, h, true, scratch);
    const std::map<Key, float> reference = sweep(cells, j, h, false, scratch);
    front_total += front.size();
    reference_total += reference.size();
    for (const auto& [k, t] : front) {
      const auto it = reference.find(k);
      ASSERT_NE(it, reference.end()) << "trial " << trial << ": a cell outside the reference";
      ASSERT_GE(t, it->second) << "trial " << trial << ": earlier than the reference";
    }
    // Every point of every cube (a 4 × 4 × 4 lattice on it, faces and corners included) at 300 angles.
    int failures = 0;
    const int n_angles = 300;
    for (const Entry& e : cells) {
      for (int a = 0; a <= n_angles && failures < 5; ++a) {
        const double delta = j.lower + (j.upper - j.lower) * a / n_angles;
        const double truth = std::max(static_cast<double>(e.time), std::abs(delta) * j.inv_velocity);
        const Isometry3 T = j.prismatic ? Isometry3(Eigen::Translation3d(delta * j.axis))
                                        : Isometry3(Eigen::Translation3d(j.origin) * Eigen::AngleAxisd(delta, j.axis) *
                                                    Eigen::Translation3d(-j.origin));
        for (int i = 0; i < 64 && failures < 5; ++i) {
          const Vec3 local(i % 4, (i / 4) % 4, i / 16);
          // (inside the cube by 1e-3 h: a point on a face shared with the next cell is a tie of
          // measure zero that a lattice-aligned axis keeps for ever, and both closed cells hold it)
          const Vec3 p = T * ((e.cell.cast<double>() + local * (0.998 / 3.0) + Vec3::Constant(0.001)) * h);
          const Vec3i c((p / h).array().floor().cast<int>());
          const auto it = front.find(key(c));
          if (it == front.end() || it->second > truth + kTimeSlack) {
            ++failures;
            ADD_FAILURE() << "trial " << trial << ": point " << p.transpose() << " at δ = " << delta << " (" << truth
                          << " s) " << (it == front.end() ? "not reached" : "reached later");
          }
        }
      }
    }
  }
  std::cout << "[reach] sampled cubes: front " << front_total << " cells, every boundary cube " << reference_total
            << "\n";
  EXPECT_LE(front_total, reference_total);
}

}  // namespace
}  // namespace closerange::reach

namespace closerange::reach {
namespace {

// WorkGrid::mark (and mark_in_box) against its definition, cell by cell: every cell whose closed box
// meets both the box [s − e, s + e] (or [s − e, s + e2]) and the ball (s, radius) (each widened by
// kEps), only the fixed index on a fixed axis; random balls and boxes, small (mark's grouped path)
// and large, fixed axes and not.
TEST(ReachSweepSampled, MarkEqualsTheCellByCellDefinition) {
  std::mt19937 rng(9);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  Scratch scratch;
  const double h = 0.05;
  const Vec3i lo(-20, -20, -20), dims(41, 41, 41);
  for (int trial = 0; trial < 2000; ++trial) {
    WorkGrid grid(h, lo, dims, scratch);
    const Vec3 s(unit(rng) - 0.5, unit(rng) - 0.5, unit(rng) - 0.5);
    const double radius = h * (trial % 10 == 0 ? 6.0 * unit(rng) : 0.5 + 1.5 * unit(rng));
    const Vec3 e = h * Vec3(0.3 + 2.0 * unit(rng), 0.3 + 2.0 * unit(rng), 0.3 + 2.0 * unit(rng));
    Vec3i fixed(-1, -1, -1);
    const int fixed_axis = trial % 4 == 1 ? static_cast<int>(unit(rng) * 3) : -1;
    if (fixed_axis >= 0) fixed[fixed_axis] = static_cast<int>(std::floor(s[fixed_axis] / h)) - lo[fixed_axis];
    const float time = static_cast<float>(0.1 * (trial % 5));
    // Odd trials: mark_in_box with a box off the centre, [s − e, s + e2].
    const Vec3 e2 =
        trial % 2 == 1 ? Vec3(h * Vec3(0.3 + 2.0 * unit(rng), 0.3 + 2.0 * unit(rng), 0.3 + 2.0 * unit(rng))) : e;
    if (trial % 2 == 1) {
      grid.mark_in_box(s, s - e, s + e2, radius, fixed, time);
    } else {
      grid.mark(s, e, radius, fixed, time);
    }
    std::vector<Entry> out;
    grid.take_output(out);
    std::set<Key> marked;
    for (const Entry& c : out) {
      ASSERT_EQ(c.time, time);
      marked.insert(key(c.cell));
    }
    std::set<Key> want;
    for (int z = 0; z < dims.z(); ++z) {
      for (int y = 0; y < dims.y(); ++y) {
        for (int x = 0; x < dims.x(); ++x) {
          const Vec3i rel(x, y, z);
          double gap2 = 0.0;
          bool in_box = true;
          for (int a = 0; a < 3; ++a) {
            if (fixed[a] >= 0) {
              in_box = in_box && rel[a] == fixed[a];
              continue;
            }
            const double box_lo = (lo[a] + rel[a]) * h, box_hi = box_lo + h;
            const double ext = std::min(e[a], radius) + detail::kEps, ext2 = std::min(e2[a], radius) + detail::kEps;
            in_box = in_box && box_hi >= s[a] - ext && box_lo <= s[a] + ext2;
            const double g = std::max({0.0, box_lo - s[a], s[a] - box_hi});
            gap2 += g * g;
          }
          if (in_box && gap2 <= (radius + detail::kEps) * (radius + detail::kEps)) want.insert(key(lo + rel));
        }
      }
    }
    ASSERT_EQ(marked, want) << "trial " << trial << " s " << s.transpose() << " radius " << radius;
  }
}

}  // namespace
}  // namespace closerange::reach

namespace closerange::reach {
namespace {

//! The sampled stage as run_stage runs it: own balls (time 0) and then the cells of `cells`, with or
//! without WorkGrid::use_blocks: cell -> least time.
std::map<Key, float> stage(const std::vector<Entry>& cells, const Points3& balls, const Sweep& j, double h,
                           double time_step, bool blocks, Scratch& scratch, bool scalar_rows = false) {
  const int n = static_cast<int>(std::ceil(1.9 / h)) + 4;
  WorkGrid grid(h, Vec3i::Constant(-n), Vec3i::Constant(2 * n + 1), scratch);
  for (const Entry& e : cells) grid.add_input(e);
  if (blocks) grid.use_blocks();
  if (scalar_rows) grid.use_scalar_rows();
  std::vector<int> ids(static_cast<std::size_t>(balls.rows()));
  for (std::size_t i = 0; i < ids.size(); ++i) ids[i] = static_cast<int>(i);
  detail::sweep_balls(grid, j, balls, std::vector<double>(ids.size(), 0.6 * h), ids, h, time_step);
  detail::sweep_cells_sampled(grid, j, h, time_step, true);
  grid.clear_input();
  EXPECT_FALSE(grid.clipped());
  std::vector<Entry> out;
  grid.take_output(out);
  std::map<Key, float> times;
  for (const Entry& e : out) {
    EXPECT_TRUE(times.emplace(key(e.cell), e.time).second) << "a cell twice in the output";
  }
  return times;
}

// Skipping the balls whose cells all hold a time no later than theirs already (WorkGrid::use_blocks,
// docs/reachability.md (b′)), and testing a row's cells in groups (mark's default), change nothing:
// the same cells at the same times, bit for bit, as marking every ball cell by cell — on the random
// blobs and joints above with own balls, times floored to 0.1 s and exact (more than 64 distinct
// times: the cubes in list order), one scratch reused throughout (take_output must leave the blocks
// reset for the next grid).
TEST(ReachSweepSampled, SkippingMarkedBallsEqualsMarkingEveryBall) {
  std::mt19937 rng(17);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  Scratch scratch;
  std::size_t cells_total = 0;
  for (int trial = 0; trial < 20; ++trial) {
    const double h = trial % 2 == 0 ? 0.05 : 0.08;
    std::vector<Entry> cells = random_blob(rng, h);
    const double time_step = trial % 3 == 2 ? 0.0 : 0.1;
    if (time_step == 0.0) {
      for (Entry& e : cells) e.time += static_cast<float>(0.01 * unit(rng));  // distinct, unfloored times
    }
    Points3 balls(8, 3);
    for (int i = 0; i < 8; ++i)
      balls.row(i) = Vec3(0.4 * unit(rng) - 0.2, 0.4 * unit(rng) - 0.2, 0.4 * unit(rng) - 0.2);
    const Sweep j = random_joint(rng, trial);
    // (the reference marks each row cell by cell, WorkGrid::use_scalar_rows)
    const std::map<Key, float> reference = stage(cells, balls, j, h, time_step, false, scratch, true);
    for (const bool blocks : {false, true}) {
      const std::map<Key, float> skipping = stage(cells, balls, j, h, time_step, blocks, scratch);
      ASSERT_EQ(skipping.size(), reference.size()) << "trial " << trial;
      for (const auto& [k, t] : reference) {
        const auto it = skipping.find(k);
        ASSERT_NE(it, skipping.end()) << "trial " << trial << ": a cell missing";
        ASSERT_EQ(it->second, t) << "trial " << trial << ": another time";
      }
    }
    cells_total += reference.size();
  }
  std::cout << "[reach] skipping marked balls, rows in groups: " << cells_total << " cells, identical\n";
}

}  // namespace
}  // namespace closerange::reach
