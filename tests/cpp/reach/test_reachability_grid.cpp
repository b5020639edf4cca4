#include "reach/reach_fixtures.hpp"
#include "reach/stage_plan.hpp"
#include "reach/sweep.hpp"

#include <gtest/gtest.h>

#include <closerange/reach/reachability_grid.hpp>
#include <iostream>

#include <cmath>
#include <limits>
#include <random>
#include <set>

namespace closerange::reach {
namespace {

using testing::Chain;
using testing::ChainJoint;
using testing::kInfinity;

constexpr double kPi = 3.14159265358979323846;
constexpr double kTimeSlack = 1e-6;  // s, float rounding of stored times

const Lattice& box_lattice(double r) {
  static std::map<double, Lattice> cache;
  auto it = cache.find(r);
  if (it == cache.end()) it = cache.emplace(r, Lattice(r, Box{Vec3(-2.5, -2.5, -0.5), Vec3(2.5, 2.5, 2.2)})).first;
  return it->second;
}

//! Checks that the cell of p is in C with a time not above `time`; returns false (once reported) if not.
::testing::AssertionResult covers(const Lattice& lattice, const ReachableSet& set, const Vec3& p, double time) {
  const Vec3i cell = lattice.cell_of(p);
  if (!lattice.contains(cell)) return ::testing::AssertionSuccess();
  const std::size_t i = lattice.index(cell);
  if (!set.reachable[i]) return ::testing::AssertionFailure() << "point " << p.transpose() << " not in C(t)";
  if (set.min_time[i] > time + kTimeSlack) {
    return ::testing::AssertionFailure() << "point " << p.transpose() << " reached at " << time << " s but min_time is "
                                         << set.min_time[i];
  }
  return ::testing::AssertionSuccess();
}

//! One point on a single joint.
robot::RobotState single_joint(const ChainJoint& j, double q = 0.0) {
  Chain c;
  c.joints = {j};
  c.link_points = {{}, {}};
  Eigen::VectorXd qv(1);
  qv[0] = q;
  return c.state(qv);
}

Vec3 rotate(const Vec3& p, const Vec3& axis, const Vec3& origin, double angle) {
  return origin + Eigen::AngleAxisd(angle, axis.normalized()) * (p - origin);
}

// The analytic tightness bounds below are those of the sampled ball sweep (b): an own point of a
// lattice-aligned stage is swept as a ball here (AlignedBalls::sampled); RevoluteArcIsCoveredAndTight
// also checks AlignedBalls::cells (the default), which is within two sweep cells of the arc.
ReachabilityGrid exact_points_grid(double sweep_cell = 0.05, AlignedBalls balls = AlignedBalls::sampled) {
  ReachabilityGrid::Config config;
  config.point_radius = 0.0;   // analytic tests: the geometry is the point itself
  config.leaf_collapse = 0.0;  // these test the joint sweeps (test_leaf_collapse.cpp the collapse)
  config.sweep_cell = sweep_cell;
  config.aligned_balls = balls;
  return ReachabilityGrid(config);
}

TEST(ReachabilityGrid, RevoluteArcIsCoveredAndTight) {
  const double r = 0.1;
  const Lattice& lattice = box_lattice(r);
  for (const Vec3& axis : {Vec3(0, 0, 1), Vec3(0.3, -0.5, 0.8).normalized()}) {
    ChainJoint j{false, axis, Vec3(0.1, -0.2, 0.3), -kInfinity, kInfinity, 1.2, "j"};
    const Vec3 p(1.1, 0.4, 0.73);
    Points3 points(1, 3);
    points.row(0) = p.transpose();
    const ReachableSet set = exact_points_grid().compute(lattice, single_joint(j), points, {1});
    const double reach = 1.2 * 0.5;
    std::set<std::size_t> arc;
    for (int k = -20000; k <= 20000; ++k) {
      const double delta = reach * k / 20000.0;
      const Vec3 q = rotate(p, axis, j.origin, delta);
      ASSERT_TRUE(covers(lattice, set, q, std::abs(delta) / 1.2));
      arc.insert(lattice.index(lattice.cell_of(q)));
    }
    // Nothing spurious: every member is within the sweep's dilation of the arc (a point is swept
    // as balls of radius √(sag² + (d/2)²) at chords d ≤ step_fraction·h apart, sag ≤ d²/(8ρ)).
    const double dilation = 0.5 * ReachabilityGrid::Config{}.step_fraction * 0.05;
    for (std::size_t i = 0; i < lattice.size(); ++i) {
      if (!set.reachable[i]) continue;
      const Box b = lattice.cell_box(lattice.cell(i));
      double best = 1e9;
      for (int k = -2000; k <= 2000; ++k) {
        const Vec3 q = rotate(p, axis, j.origin, reach * k / 2000.0);
        best = std::min(best, (q.cwiseMax(b.min).cwiseMin(b.max) - q).norm());
      }
      EXPECT_LE(best, dilation + 0.0006) << "spurious cell " << lattice.cell(i).transpose();
    }
    EXPECT_GE(set.count(), arc.size());
    EXPECT_LE(set.count(), 2 * arc.size());
    // The point entered as the sweep cells it meets (the default): covered, within two sweep cells.
    const ReachableSet cells =
        exact_points_grid(0.05, AlignedBalls::cells).compute(lattice, single_joint(j), points, {1});
    for (int k = -20000; k <= 20000; ++k) {
      const double delta = reach * k / 20000.0;
      ASSERT_TRUE(covers(lattice, cells, rotate(p, axis, j.origin, delta), std::abs(delta) / 1.2));
    }
    for (std::size_t i = 0; i < lattice.size(); ++i) {
      if (!cells.reachable[i]) continue;
      const Box b = lattice.cell_box(lattice.cell(i));
      double best = 1e9;
      for (int k = -2000; k <= 2000; ++k) {
        const Vec3 q = rotate(p, axis, j.origin, reach * k / 2000.0);
        best = std::min(best, (q.cwiseMax(b.min).cwiseMin(b.max) - q).norm());
      }
      EXPECT_LE(best, 2 * 0.05 * std::sqrt(3.0) + 0.0006) << "spurious cell " << lattice.cell(i).transpose();
    }
    std::cout << "[reach] arc about " << axis.transpose() << ": |arc| = " << arc.size() << ", own balls sampled "
              << set.count() << ", as cells " << cells.count() << "\n";
  }
}

TEST(ReachabilityGrid, PolarRevoluteArcIsCoveredWithinTwoCells) {
  const double r = 0.1;
  const Lattice& lattice = box_lattice(r);
  for (const Vec3& axis : {Vec3(0.3, -0.5, 0.8).normalized(), Vec3(1, 0, 0)}) {
    for (double q0 : {0.0, 1.7}) {
      ChainJoint j{false, axis, Vec3(0.1, -0.2, 0.3), -2.0, 2.0, 1.2, "j"};  // limits clip at q0 = 1.7
      const Vec3 p(1.1, 0.4, 0.73);
      Points3 points(1, 3);
      points.row(0) = p.transpose();
      ReachabilityGrid::Config config;
      config.point_radius = 0.0;
      config.sweep_cell = 0.05;
      config.revolute_sweep = RevoluteSweep::polar;
      const ReachableSet set = ReachabilityGrid(config).compute(lattice, single_joint(j, q0), points, {1});
      const double lo = std::max(-0.6, -2.0 - q0), hi = std::min(0.6, 2.0 - q0);
      for (int k = 0; k <= 20000; ++k) {
        const double delta = lo + (hi - lo) * k / 20000.0;
        ASSERT_TRUE(covers(lattice, set, rotate(p, axis, j.origin, delta), std::abs(delta) / 1.2));
      }
      // Dilation: a polar cell (≤ √3·h across) and the ball it marks (≤ 0.9·h): under 2.7·h of the arc.
      for (std::size_t i = 0; i < lattice.size(); ++i) {
        if (!set.reachable[i]) continue;
        const Box b = lattice.cell_box(lattice.cell(i));
        double best = 1e9;
        for (int k = 0; k <= 2000; ++k) {
          const Vec3 q = rotate(p, axis, j.origin, lo + (hi - lo) * k / 2000.0);
          best = std::min(best, (q.cwiseMax(b.min).cwiseMin(b.max) - q).norm());
        }
        EXPECT_LE(best, 2.7 * 0.05) << "spurious cell " << lattice.cell(i).transpose();
      }
    }
  }
}

TEST(ReachabilityGrid, PrismaticSegmentClippedByLimits) {
  const Lattice& lattice = box_lattice(0.05);
  const Vec3 axis = Vec3(1, 1, 0.5).normalized();
  // Position 0.2 within limits [0.1, 0.5]: reachable deltas [-0.1, 0.3] (v·T = 0.5).
  ChainJoint j{true, axis, Vec3::Zero(), 0.1, 0.5, 1.0, "slide"};
  const Vec3 p(0.2, -0.3, 0.4);
  Points3 points(1, 3);
  points.row(0) = p.transpose();
  const ReachableSet set = exact_points_grid().compute(lattice, single_joint(j, 0.2), points, {1});
  for (int k = 0; k <= 4000; ++k) {
    const double delta = -0.1 + 0.4 * k / 4000.0;
    ASSERT_TRUE(covers(lattice, set, p + delta * axis, std::abs(delta)));
  }
  for (double delta : {-0.2, 0.4, 0.45}) {
    EXPECT_FALSE(set.reachable[lattice.index(lattice.cell_of(p + delta * axis))]) << "delta " << delta;
  }
}

TEST(ReachabilityGrid, RevoluteLimitsClipTheArc) {
  const Lattice& lattice = box_lattice(0.05);
  // At 0.3 with limits [0.1, 0.4] and v·T = 1: deltas [-0.2, 0.1].
  ChainJoint j{false, Vec3::UnitZ(), Vec3::Zero(), 0.1, 0.4, 2.0, "j"};
  const Vec3 p(1.0, 0.0, 0.52);
  Points3 points(1, 3);
  points.row(0) = p.transpose();
  const ReachableSet set = exact_points_grid().compute(lattice, single_joint(j, 0.3), points, {1});
  for (int k = 0; k <= 3000; ++k) {
    const double delta = -0.2 + 0.3 * k / 3000.0;
    ASSERT_TRUE(covers(lattice, set, rotate(p, Vec3::UnitZ(), Vec3::Zero(), delta), std::abs(delta) / 2.0));
  }
  for (double delta : {-0.35, 0.25, 0.8}) {
    EXPECT_FALSE(set.reachable[lattice.index(lattice.cell_of(rotate(p, Vec3::UnitZ(), Vec3::Zero(), delta)))])
        << "delta " << delta;
  }
  // A rotation about a lattice-aligned axis keeps the point's z layer.
  for (std::size_t i = 0; i < lattice.size(); ++i) {
    if (set.reachable[i]) {
      EXPECT_EQ(lattice.cell(i).z(), lattice.cell_of(p).z());
    }
  }
}

TEST(ReachabilityGrid, ContinuousJointFastEnoughCoversFullCircle) {
  const Lattice& lattice = box_lattice(0.1);
  const Vec3 axis = Vec3(1, 0, 1).normalized();
  ChainJoint j{false, axis, Vec3(0, 0, 1), -kInfinity, kInfinity, 10.0, "wheel"};  // v·T = 5 rad > π
  const Vec3 p(0.8, 0.5, 0.2);
  Points3 points(1, 3);
  points.row(0) = p.transpose();
  const ReachableSet set = exact_points_grid().compute(lattice, single_joint(j), points, {1});
  for (int k = -10000; k <= 10000; ++k) {
    const double theta = kPi * k / 10000.0;
    ASSERT_TRUE(covers(lattice, set, rotate(p, axis, j.origin, theta), std::abs(theta) / 10.0));
  }
}

TEST(ReachabilityGrid, TwoJointChainTimesAreTheMaximum) {
  const Lattice& lattice = box_lattice(0.05);
  Chain c;
  c.joints = {ChainJoint{false, Vec3::UnitZ(), Vec3(0, 0, 0.5), -kInfinity, kInfinity, 1.0, "shoulder"},
              ChainJoint{false, Vec3(0, 1, 0.2).normalized(), Vec3(0.5, 0, 0.5), -0.6, 0.6, 2.0, "elbow"}};
  c.link_points = {{}, {Vec3(0.25, 0, 0.5)}, {Vec3(0.9, 0.1, 0.6)}};
  Eigen::VectorXd q = Eigen::VectorXd::Zero(2);
  q[1] = 0.3;  // the elbow's limit leaves [-0.9, 0.3]; its v·T = 1 -> [-0.9, 0.3]
  std::vector<int> links;
  const Points3 points = c.points(q, &links);
  const ReachableSet set = exact_points_grid().compute(lattice, c.state(q), points, links);
  for (int a = -100; a <= 100; ++a) {
    for (int b = -100; b <= 100; ++b) {
      Eigen::VectorXd d(2);
      d << 0.5 * a / 100.0, -0.9 + 1.2 * (b + 100) / 200.0;
      const double time = std::max(std::abs(d[0]) / 1.0, std::abs(d[1]) / 2.0);
      std::vector<int> l2;
      const Points3 moved = c.points(q + d, &l2);
      for (Eigen::Index i = 0; i < moved.rows(); ++i) {
        ASSERT_TRUE(covers(lattice, set, moved.row(i).transpose(), time)) << "delta " << d.transpose();
      }
    }
  }
}

TEST(ReachabilityGrid, PlatformTranslationAndYaw) {
  const Lattice& lattice = box_lattice(0.1);
  Chain c = testing::mobile_lwr(0.05);
  // Only the platform's motion: one point on the platform body.
  for (auto& l : c.link_points) l.clear();
  c.link_points[3] = {Vec3(1.0, 0.2, 0.33)};
  const Eigen::VectorXd q = testing::mobile_lwr_q();
  std::vector<int> links;
  const Points3 points = c.points(q, &links);
  const ReachableSet set = exact_points_grid().compute(lattice, c.state(q), points, links);
  std::mt19937 rng(7);
  for (int k = 0; k < 20000; ++k) {
    double time = 0.0;
    Eigen::VectorXd d = c.sample_delta(q, 0.5, rng, &time);
    d.tail(7).setZero();
    time = std::max({std::abs(d[0]), std::abs(d[1]), std::abs(d[2]) / 1.5});
    std::vector<int> l2;
    const Points3 moved = c.points(q + d, &l2);
    ASSERT_TRUE(covers(lattice, set, moved.row(0).transpose(), time)) << "delta " << d.head(3).transpose();
  }
  // Every platform motion keeps the point's height: one z layer.
  const Vec3i centre = lattice.cell_of(Vec3(1.0, 0.2, 0.33));
  for (std::size_t i = 0; i < lattice.size(); ++i) {
    if (!set.reachable[i]) continue;
    const Vec3i cell = lattice.cell(i);
    EXPECT_EQ(cell.z(), centre.z());
  }
}

TEST(ReachabilityGrid, FixedLinksAreReachableAtTimeZero) {
  const Lattice& lattice = box_lattice(0.1);
  Chain c;
  c.joints = {ChainJoint{false, Vec3::UnitZ(), Vec3::Zero(), -kInfinity, kInfinity, 1.0, "j"}};
  c.link_points = {{Vec3(0.55, 0.55, 0.55)}, {}};
  std::vector<int> links;
  const Eigen::VectorXd q = Eigen::VectorXd::Zero(1);
  const Points3 points = c.points(q, &links);
  const ReachableSet set = exact_points_grid().compute(lattice, c.state(q), points, links);
  EXPECT_EQ(set.count(), 1u);
  EXPECT_EQ(set.min_time[lattice.index(lattice.cell_of(Vec3(0.55, 0.55, 0.55)))], 0.0f);
}

TEST(ReachabilityGrid, EmptyRobotGivesEmptySet) {
  const Lattice& lattice = box_lattice(0.1);
  const ReachableSet set = ReachabilityGrid().compute(lattice, robot::RobotState{}, Points3(0, 3), {});
  EXPECT_EQ(set.count(), 0u);
  EXPECT_EQ(set.min_time.size(), lattice.size());
}

//! Sampled admissible motions of the mobile LWR: every cell their geometry touches is in C(t) at no
//! greater time. Geometry: segments sampled 5x and box faces 2x denser than the input points.
void expect_safe_for_sampled_motions(double resolution, double sweep_cell, const Eigen::VectorXd& q, int motions,
                                     unsigned seed, RevoluteSweep arm = RevoluteSweep::sampled) {
  const Lattice& lattice = box_lattice(resolution);
  const double spacing = 0.05;
  const Chain input = testing::mobile_lwr(spacing);
  const Chain geometry = testing::mobile_lwr(spacing / 5.0, true, spacing / 2.0);
  ReachabilityGrid::Config config;
  config.point_radius = spacing;  // covering radius of the grid sampling is spacing / √2
  config.sweep_cell = sweep_cell;
  config.revolute_sweep = arm;
  std::vector<int> links;
  const Points3 points = input.points(q, &links);
  const ReachableSet set = ReachabilityGrid(config).compute(lattice, input.state(q), points, links);
  std::mt19937 rng(seed);
  std::vector<uint8_t> sampled(lattice.size(), 0);
  for (int k = 0; k < motions; ++k) {
    double time = 0.0;
    const Eigen::VectorXd d = geometry.sample_delta(q, 0.5, rng, &time);
    const auto T = geometry.link_transforms(q + d);
    for (std::size_t l = 0; l < geometry.links(); ++l) {
      for (const Vec3& p0 : geometry.link_points[l]) {
        const Vec3 p = T[l] * p0;
        ASSERT_TRUE(covers(lattice, set, p, time)) << "motion " << k << " link " << l << " delta " << d.transpose();
        const Vec3i cell = lattice.cell_of(p);
        if (lattice.contains(cell)) sampled[lattice.index(cell)] = 1;
      }
    }
  }
  const std::size_t n_sampled = count(sampled);
  std::cout << "[reach] r=" << resolution << " h=" << set.sweep_cell
            << (arm == RevoluteSweep::polar ? " polar" : " sampled") << ": |C| = " << set.count()
            << ", sampled-motion set = " << n_sampled << ", ratio "
            << static_cast<double>(set.count()) / static_cast<double>(n_sampled) << "\n";
  // Measured 3.4–8.6 (sampled arm), 5.2–11.1 (polar arm, the looser); a regression guard, not a target.
  EXPECT_LT(set.count(), (arm == RevoluteSweep::polar ? 14 : 10) * n_sampled);
}

TEST(ReachabilityGrid, SafeForSampledMotionsMobileArm) {
  expect_safe_for_sampled_motions(0.10, 0.05, testing::mobile_lwr_q(), 10000, 1);
}

TEST(ReachabilityGrid, SafeForSampledMotionsOtherStatesAndCells) {
  Eigen::VectorXd q = testing::mobile_lwr_q();
  q.tail(7) << -1.0, 1.9, 2.5, 1.8, -2.0, -1.5, 3.0;  // near limits: A2, A4, A6 clip
  expect_safe_for_sampled_motions(0.05, 0.05, q, 2000, 2);
  q.tail(7).setZero();                                      // straight up: joint axes lattice-aligned
  expect_safe_for_sampled_motions(0.02, 0.05, q, 1000, 3);  // sweep cell 0.04 coarser than the lattice
  expect_safe_for_sampled_motions(0.10, 0.10, testing::mobile_lwr_q(), 2000, 4);
}

TEST(ReachabilityGrid, SafeForSampledMotionsPolarArm) {
  expect_safe_for_sampled_motions(0.10, 0.0, testing::mobile_lwr_q(), 5000, 5, RevoluteSweep::polar);
  Eigen::VectorXd q = testing::mobile_lwr_q();
  q.tail(7) << -1.0, 1.9, 2.5, 1.8, -2.0, -1.5, 3.0;
  expect_safe_for_sampled_motions(0.05, 0.05, q, 1500, 6, RevoluteSweep::polar);
  q.tail(7).setZero();
  expect_safe_for_sampled_motions(0.10, 0.05, q, 1500, 7, RevoluteSweep::polar);
}

//! The chain of exact stages at the root on one tick grid (AlignedChain::ticks, docs/reachability.md
//! (h)) against the stages on float grids (the reference): the same cells, and each least time the
//! reference's floored to its tick. Returns the number of cells.
std::size_t expect_ticks_equal_floats(const Chain& c, const Eigen::VectorXd& q, double resolution, double sweep_cell,
                                      double horizon, double time_step) {
  const Lattice& lattice = box_lattice(resolution);
  ReachabilityGrid::Config config;
  config.point_radius = 0.05;
  config.sweep_cell = sweep_cell;
  config.horizon = horizon;
  config.time_step = time_step;
  std::vector<int> links;
  const Points3 points = c.points(q, &links);
  const robot::RobotState state = c.state(q);
  const ReachableSet ticks = ReachabilityGrid(config).compute(lattice, state, points, links);
  config.aligned_chain = AlignedChain::floats;
  const ReachableSet floats = ReachabilityGrid(config).compute(lattice, state, points, links);
  const detail::TickLevels levels = detail::tick_levels(time_step, horizon);
  std::size_t differ = 0;
  for (std::size_t i = 0; i < lattice.size(); ++i) {
    const bool same = ticks.reachable[i] == floats.reachable[i] &&
                      (!floats.reachable[i] || ticks.min_time[i] == levels.value[levels.of(floats.min_time[i])]);
    if (!same && ++differ <= 5) {
      ADD_FAILURE() << "cell " << lattice.cell(i).transpose() << ": ticks " << int(ticks.reachable[i]) << " "
                    << ticks.min_time[i] << ", floats " << int(floats.reachable[i]) << " " << floats.min_time[i];
    }
  }
  EXPECT_EQ(differ, 0u);
  EXPECT_GT(floats.count(), 0u);
  return floats.count();
}

TEST(ReachabilityGrid, TickChainEqualsTheFloatStagesFloored) {
  const Chain lwr = testing::mobile_lwr(0.05);
  Eigen::VectorXd q = testing::mobile_lwr_q();
  // The pipeline's times (T/5) and the default's (T/10), a horizon that is no multiple of the step,
  // finer and coarser sweep cells than the lattice.
  expect_ticks_equal_floats(lwr, q, 0.10, 0.0, 0.5, 0.1);
  expect_ticks_equal_floats(lwr, q, 0.10, 0.05, 0.5, 0.05);
  expect_ticks_equal_floats(lwr, q, 0.05, 0.0, 0.55, 0.1);
  expect_ticks_equal_floats(lwr, q, 0.05, 0.1, 0.5, 0.02);
  q.segment(3, 7).setZero();  // straight up: the first arm joint vertical too
  expect_ticks_equal_floats(lwr, q, 0.10, 0.0, 0.5, 0.1);
  // A platform with negative axes off the origin, a lift along −z with limits and one arm joint: every
  // kind of chain stage, a yaw about an axis off the grid's cells.
  Chain c;
  c.joints = {ChainJoint{true, -Vec3::UnitY(), Vec3::Zero(), -kInfinity, kInfinity, 0.8, "y"},
              ChainJoint{true, Vec3::UnitX(), Vec3::Zero(), -0.1, kInfinity, 1.2, "x"},
              ChainJoint{false, -Vec3::UnitZ(), Vec3(0.13, -0.27, 0.0), -0.4, kInfinity, 1.5, "yaw"},
              ChainJoint{true, -Vec3::UnitZ(), Vec3::Zero(), -0.05, 0.2, 0.3, "lift"},
              ChainJoint{false, Vec3::UnitY(), Vec3(0.4, 0.0, 1.0), -2.0, 2.0, 2.0, "arm"}};
  c.link_points = {{}, {}, {}, {}, {}, {}};
  testing::add_box_surface(c.link_points[3], Vec3(-0.4, -0.3, 0.0), Vec3(0.4, 0.3, 0.4), 0.05);
  testing::add_segment(c.link_points[4], Vec3(0.4, 0.0, 0.4), Vec3(0.4, 0.0, 1.0), 0.05);
  testing::add_segment(c.link_points[5], Vec3(0.4, 0.0, 1.0), Vec3(0.9, 0.0, 1.2), 0.05);
  const Eigen::VectorXd qc = Eigen::VectorXd::Zero(5);
  expect_ticks_equal_floats(c, qc, 0.10, 0.0, 0.5, 0.1);
  expect_ticks_equal_floats(c, qc, 0.05, 0.0, 0.5, 0.05);
}

// A lift with two vertical joints above it (TIAGo's arm_1 and head_1 on its torso): each is a chain
// of its own, its cells handed to the lift's chain, an arm joint with a horizontal axis above one.
TEST(ReachabilityGrid, TickChainsOfBranchesEqualTheFloatStagesFloored) {
  // Motions leaves to root: wrist (about y), arm_1 (about z), head (about z), lift (z), yaw, y, x.
  robot::RobotState state;
  auto motion = [&](const char* name, bool prismatic, const Vec3& axis, const Vec3& origin, double lower, double upper,
                    double velocity, int parent) {
    robot::JointMotion m;
    m.name = name;
    m.prismatic = prismatic;
    m.axis_base = axis;
    m.origin_base = origin;
    m.lower_delta = lower;
    m.upper_delta = upper;
    m.max_velocity = velocity;
    m.parent_joint = parent;
    state.motions.push_back(m);
  };
  motion("wrist", false, Vec3::UnitY(), Vec3(0.5, 0.1, 1.0), -1.0, 1.0, 2.0, 1);
  motion("arm_1", false, Vec3::UnitZ(), Vec3(0.2, 0.1, 0.0), -2.0, 2.0, 1.5, 3);
  motion("head", false, -Vec3::UnitZ(), Vec3(-0.05, 0.0, 0.0), -1.0, 0.5, 3.0, 3);
  motion("lift", true, Vec3::UnitZ(), Vec3::Zero(), -0.1, 0.1, 0.1, 4);
  motion("yaw", false, Vec3::UnitZ(), Vec3::Zero(), -kPi, kPi, 1.5, 5);
  motion("y", true, Vec3::UnitY(), Vec3::Zero(), -kInfinity, kInfinity, 1.0, 6);
  motion("x", true, Vec3::UnitX(), Vec3::Zero(), -kInfinity, kInfinity, 1.0, -1);
  // Links: 0 base (yaw), 1 torso (lift), 2 head, 3 upper arm (arm_1), 4 hand (wrist).
  state.link_motion = {4, 3, 2, 1, 0};
  std::vector<Vec3> pts;
  std::vector<int> links;
  auto segment = [&](const Vec3& a, const Vec3& b, int link) {
    for (int i = 0; i <= 10; ++i) pts.push_back(a + (b - a) * (i / 10.0)), links.push_back(link);
  };
  segment(Vec3(-0.3, -0.3, 0.2), Vec3(0.3, 0.3, 0.2), 0);
  segment(Vec3(0.0, 0.0, 0.3), Vec3(0.0, 0.0, 1.0), 1);
  segment(Vec3(-0.05, 0.1, 1.2), Vec3(0.1, 0.0, 1.3), 2);
  segment(Vec3(0.2, 0.1, 0.9), Vec3(0.5, 0.1, 1.0), 3);
  segment(Vec3(0.5, 0.1, 1.0), Vec3(0.8, 0.1, 0.9), 4);
  Points3 points(static_cast<Eigen::Index>(pts.size()), 3);
  for (std::size_t i = 0; i < pts.size(); ++i) points.row(static_cast<Eigen::Index>(i)) = pts[i].transpose();
  for (double r : {0.10, 0.05}) {
    const Lattice& lattice = box_lattice(r);
    ReachabilityGrid::Config config;
    config.point_radius = 0.05;
    config.time_step = 0.1;
    config.leaf_collapse = 0.0;
    const ReachableSet ticks = ReachabilityGrid(config).compute(lattice, state, points, links);
    config.aligned_chain = AlignedChain::floats;
    const ReachableSet floats = ReachabilityGrid(config).compute(lattice, state, points, links);
    const detail::TickLevels levels = detail::tick_levels(config.time_step, config.horizon);
    std::size_t differ = 0;
    for (std::size_t i = 0; i < lattice.size(); ++i) {
      differ += ticks.reachable[i] != floats.reachable[i] ||
                (floats.reachable[i] && ticks.min_time[i] != levels.value[levels.of(floats.min_time[i])]);
    }
    EXPECT_EQ(differ, 0u) << "r = " << r;
    EXPECT_GT(floats.count(), 100u);
  }
}

TEST(ReachabilityGrid, RejectsBadInput) {
  const Lattice& lattice = box_lattice(0.1);
  const Chain c = testing::mobile_lwr(0.1);
  const Eigen::VectorXd q = testing::mobile_lwr_q();
  std::vector<int> links;
  const Points3 points = c.points(q, &links);
  const ReachabilityGrid grid;
  auto message = [&](const robot::RobotState& s, const Points3& p, const std::vector<int>& l) {
    try {
      grid.compute(lattice, s, p, l);
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  std::vector<int> short_links(links.begin(), links.end() - 1);
  EXPECT_NE(message(c.state(q), points, short_links).find("link_of_point"), std::string::npos);
  std::vector<int> bad_links = links;
  bad_links[0] = 99;
  EXPECT_NE(message(c.state(q), points, bad_links).find("link_of_point"), std::string::npos);
  robot::RobotState s = c.state(q);
  s.motions[2].axis_base = Vec3::Zero();
  EXPECT_NE(message(s, points, links).find("axis_base"), std::string::npos);
  s = c.state(q);
  s.motions[0].parent_joint = 0;
  EXPECT_NE(message(s, points, links).find("parent_joint"), std::string::npos);
  s = c.state(q);
  s.motions.back().max_velocity = kInfinity;  // platform x: no velocity, no limit
  EXPECT_NE(message(s, points, links).find("platform_x"), std::string::npos);
  s = c.state(q);
  s.motions[1].max_velocity = 0.0;
  EXPECT_NE(message(s, points, links).find("max_velocity"), std::string::npos);
  Points3 nan_points = points;
  nan_points(3, 1) = std::nan("");
  EXPECT_NE(message(c.state(q), nan_points, links).find("points_base"), std::string::npos);

  ReachabilityGrid::Config config;
  config.horizon = -1.0;
  EXPECT_THROW(ReachabilityGrid{config}, std::invalid_argument);
  config = {};
  config.sweep_cell = -0.1;  // 0 is the lattice resolution
  EXPECT_THROW(ReachabilityGrid{config}, std::invalid_argument);
}

TEST(ReachabilityGrid, InfiniteRevoluteVelocitySweepsWholeTurn) {
  const Lattice& lattice = box_lattice(0.1);
  ChainJoint j{false, Vec3::UnitZ(), Vec3::Zero(), -kInfinity, kInfinity, kInfinity, "free"};
  Points3 points(1, 3);
  points.row(0) = Vec3(1.0, 0.0, 0.35).transpose();
  const ReachableSet set = exact_points_grid().compute(lattice, single_joint(j), points, {1});
  for (int k = 0; k < 1000; ++k) {
    ASSERT_TRUE(
        covers(lattice, set, rotate(Vec3(1.0, 0.0, 0.35), Vec3::UnitZ(), Vec3::Zero(), 2 * kPi * k / 1000), 0.0));
  }
}

TEST(Advanced, ShiftsLeastTimesDownAndDropsWhatFallsBeyondTheHorizon) {
  constexpr float kInf = std::numeric_limits<float>::infinity();
  ReachableSet swept;
  swept.dims = Vec3i(6, 1, 1);
  swept.sweep_cell = 0.1;
  swept.min_time = {0.0f, 0.03f, 0.1f, 0.3f, 0.54f, kInf};
  swept.reachable = {1, 1, 1, 1, 1, 0};
  const CompactReachableSet wider = compact(swept, 0.55);
  EXPECT_EQ(wider.members(), swept.reachable);
  EXPECT_NEAR(wider.tick, 0.55 / 254, 1e-15);
  for (std::size_t i = 0; i < 5; ++i) {  // rounded down, by less than a tick
    EXPECT_LE(wider.ticks[i] * wider.tick, swept.min_time[i] + 1e-12);
    EXPECT_GT((wider.ticks[i] + 1) * wider.tick, swept.min_time[i]);
  }
  const ReachableSet out = advanced(wider, 0.05, 0.5);
  EXPECT_EQ(out.dims, swept.dims);
  EXPECT_EQ(out.sweep_cell, 0.1);
  const std::vector<uint8_t> reachable = {1, 1, 1, 1, 1, 0};  // 0.54 − 0.05 ≤ 0.5
  EXPECT_EQ(out.reachable, reachable);
  EXPECT_EQ(out.min_time[0], 0.0f);
  EXPECT_EQ(out.min_time[1], 0.0f);
  for (int i : {2, 3, 4}) {  // the old time less tau, rounded down by less than a tick
    EXPECT_LE(static_cast<double>(out.min_time[i]), static_cast<double>(swept.min_time[i]) - 0.05);
    EXPECT_GT(static_cast<double>(out.min_time[i]), static_cast<double>(swept.min_time[i]) - 0.05 - wider.tick);
  }
  EXPECT_EQ(out.min_time[5], kInf);
  const ReachableSet later = advanced(wider, 0.03, 0.5);  // 0.54 − 0.03 > 0.5: out
  EXPECT_FALSE(later.reachable[4]);
  EXPECT_EQ(later.min_time[4], kInf);
  EXPECT_THROW(advanced(wider, -0.01, 0.5), std::invalid_argument);
  EXPECT_THROW(advanced(wider, std::nan(""), 0.5), std::invalid_argument);
  EXPECT_THROW(advanced(wider, 0.01, 0.0), std::invalid_argument);
  EXPECT_THROW(compact(swept, 0.0), std::invalid_argument);
}

TEST(Advanced, LongRunsOfUnreachableCellsEqualCellByCell) {
  // Long unreachable stretches between reachable runs: both advanced forms equal the per-cell rule.
  std::mt19937 rng(2);
  std::uniform_real_distribution<double> time(0.0, 0.55);
  ReachableSet swept;
  const int n = 1000;
  swept.dims = Vec3i(n, 1, 1);
  for (int i = 0; i < n; ++i) {
    const bool in = (i > 200 && i < 230) || (i > 500 && i % 7 == 0) || i == 999;
    swept.min_time.push_back(in ? static_cast<float>(time(rng)) : std::numeric_limits<float>::infinity());
    swept.reachable.push_back(in);
  }
  const CompactReachableSet wider = compact(swept, 0.55);
  const ReachableSet out = advanced(wider, 0.02, 0.5);
  EXPECT_EQ(advanced_members(wider, 0.02, 0.5), out.reachable);
  EXPECT_EQ(advanced_members(wider, 0.0, 0.2), advanced(wider, 0.0, 0.2).reachable);
  // The threshold the pipeline packs C(t) by: the members are exactly the ticks below it.
  for (const auto& [tau, horizon] :
       {std::pair{0.02, 0.5}, std::pair{0.0, 0.2}, std::pair{0.05, 0.5}, std::pair{0.0, 0.55}, std::pair{0.0, 1e-9}}) {
    const uint8_t threshold = advanced_threshold(wider, tau, horizon);
    const VoxelMask members = advanced_members(wider, tau, horizon);
    for (int i = 0; i < n; ++i) ASSERT_EQ(members[i] != 0, wider.ticks[i] < threshold) << i;
  }
  EXPECT_EQ(advanced_threshold(wider, 0.05, 0.55), CompactReachableSet::kUnreachable);
  EXPECT_THROW(advanced_threshold(wider, -1.0, 0.5), std::invalid_argument);
  for (int i = 0; i < n; ++i) {
    const double t = std::max(0.0, wider.ticks[i] * wider.tick - 0.02);
    const bool in = swept.reachable[i] && t <= 0.5;
    ASSERT_EQ(out.reachable[i], in) << i;
    if (in) {
      ASSERT_NEAR(out.min_time[i], t, 1e-6) << i;
    } else {
      ASSERT_EQ(out.min_time[i], std::numeric_limits<float>::infinity()) << i;
    }
  }
}

}  // namespace
}  // namespace closerange::reach

namespace closerange::reach {
namespace {

// The 1D min–max pass of the exact sweeps (docs/reachability.md (e)) against its definition,
// out[i] = min over k in [−k_neg, k_pos] of max(in[i − k], τ(|k|)), on random lines with runs of
// unreachable cells, cyclic and not.
TEST(ReachLineSweep, EqualsTheBruteForceMinimum) {
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  for (int trial = 0; trial < 3000; ++trial) {
    const int n = 1 + static_cast<int>(unit(rng) * 40);
    const bool cyclic = trial % 2 == 1;
    const int k_max = cyclic ? n : 2 * n;
    const int k_pos = static_cast<int>(unit(rng) * (k_max + 1)), k_neg = static_cast<int>(unit(rng) * (k_max + 1));
    const std::vector<float> tau = detail::shift_times(std::max(k_pos, k_neg), 0.05, 1.0 / (0.2 + unit(rng)));
    std::vector<float> in(static_cast<std::size_t>(n)), out(static_cast<std::size_t>(n)), seed(out);
    const double p_inf = unit(rng);
    for (int i = 0; i < n; ++i) {
      in[i] = unit(rng) < p_inf ? detail::kInf : static_cast<float>(std::floor(unit(rng) * 6.0) * 0.1);
      seed[i] = out[i] = unit(rng) < 0.1 ? static_cast<float>(unit(rng) * 0.3) : detail::kInf;
    }
    detail::line_sweep(in.data(), n, k_pos, k_neg, tau, cyclic, out.data());
    for (int i = 0; i < n; ++i) {
      float want = seed[i];
      for (int k = -k_neg; k <= k_pos; ++k) {
        int src = i - k;
        if (cyclic) {
          src = ((src % n) + n) % n;
        } else if (src < 0 || src >= n) {
          continue;
        }
        want = std::min(want, std::max(in[src], tau[std::abs(k)]));
      }
      ASSERT_EQ(out[i], want) << "trial " << trial << " n " << n << " cell " << i << (cyclic ? " cyclic" : "");
    }
  }
}

// input_bounds scales only the least and greatest cell: the same bounds, bit for bit, as every cell's
// two corners scaled (the definition), cells on both sides of 0 at edges that do not divide 1.
TEST(ReachInputBounds, EqualsEveryCellsCornersScaled) {
  std::mt19937 rng(7);
  std::uniform_int_distribution<int> coord(-400, 400);
  const detail::SweptShapes no_shapes;
  for (double h : {0.02, 0.05, 0.1, 0.0333, 0.07}) {
    std::vector<detail::Entry> cells;
    for (int k = 0; k < 200; ++k) cells.push_back(detail::Entry{Vec3i(coord(rng), coord(rng), coord(rng)), 0.0f});
    detail::Bounds expected;
    for (const detail::Entry& e : cells) {
      expected.add(e.cell.cast<double>() * h);
      expected.add((e.cell + Vec3i::Ones()).cast<double>() * h);
    }
    const detail::Bounds got = detail::input_bounds(cells, no_shapes, {}, h);
    for (int a = 0; a < 3; ++a) {
      EXPECT_EQ(got.lo[a], expected.lo[a]) << "h " << h << " axis " << a;
      EXPECT_EQ(got.hi[a], expected.hi[a]) << "h " << h << " axis " << a;
    }
  }
  EXPECT_TRUE(detail::input_bounds({}, no_shapes, {}, 0.05).empty());
}

}  // namespace
}  // namespace closerange::reach
