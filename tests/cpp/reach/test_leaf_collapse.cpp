//! Leaf subtrees swept as grown balls (ReachabilityGrid::Config::leaf_collapse, docs/reachability.md
//! (g)): C(t) stays conservative against sampled admissible motions, corner motions at the velocity
//! limits included, and a long finger is cheaper and no looser than swept joint by joint.
#include "reach/reach_fixtures.hpp"

#include <gtest/gtest.h>
#include <closerange/reach/reachability_grid.hpp>

#include <iostream>
#include <random>

namespace closerange::reach {
namespace {

using testing::Chain;
using testing::ChainJoint;

//! The LWR (no platform) with a finger of `joints` revolute joints (±1 rad, 3 rad/s) of `link` [m]
//! each at its flange, sampled at `spacing`.
Chain lwr_with_finger(double spacing, int joints, double link) {
  Chain c = testing::mobile_lwr(spacing, false);
  const Vec3 tip = c.link_points.back().back();  // the flange's end, on the last axis
  for (int k = 0; k < joints; ++k) {
    const Vec3 start = tip + Vec3(k * link, 0.0, 0.0);
    const Vec3 axis = k % 2 == 0 ? Vec3::UnitY() : Vec3::UnitZ();
    c.joints.push_back(ChainJoint{false, axis, start, -1.0, 1.0, 3.0, "finger" + std::to_string(k)});
    c.link_points.emplace_back();
    testing::add_segment(c.link_points.back(), start, start + Vec3(link, 0.0, 0.0), spacing);
  }
  return c;
}

//! A motion: each δ uniform in its reachable interval, or (every third motion) a corner: every
//! joint at an end of its interval, where the velocity limit (or the position limit) stops it.
Eigen::VectorXd sample_motion(const Chain& c, const Eigen::VectorXd& q, double horizon, int k, std::mt19937& rng,
                              double* time) {
  if (k % 3 != 0) return c.sample_delta(q, horizon, rng, time);
  Eigen::VectorXd d(c.joints.size());
  *time = 0.0;
  for (std::size_t i = 0; i < c.joints.size(); ++i) {
    const ChainJoint& j = c.joints[i];
    const double lo = std::min(0.0, std::max(j.lower - q[i], -j.velocity * horizon));
    const double hi = std::max(0.0, std::min(j.upper - q[i], j.velocity * horizon));
    d[i] = (rng() & 1) ? lo : hi;
    *time = std::max(*time, std::abs(d[i]) / j.velocity);
  }
  return d;
}

//! |C| of the chain at q, after checking it against `motions` sampled motions.
std::size_t expect_safe(const Chain& input, const Chain& geometry, const Eigen::VectorXd& q, double resolution,
                        double leaf_collapse, int motions, unsigned seed) {
  const Lattice lattice(resolution, Box{Vec3(-1.5, -1.5, -0.5), Vec3(2.0, 1.5, 2.2)});
  ReachabilityGrid::Config config;
  config.point_radius = 0.02;  // input spacing 0.02: segments sampled at it are covered within 0.01
  config.leaf_collapse = leaf_collapse;
  std::vector<int> links;
  const Points3 points = input.points(q, &links);
  const ReachableSet set = ReachabilityGrid(config).compute(lattice, input.state(q), points, links);
  std::mt19937 rng(seed);
  std::size_t misses = 0;
  for (int k = 0; k < motions && misses == 0; ++k) {
    double time = 0.0;
    const Eigen::VectorXd d = sample_motion(geometry, q, config.horizon, k, rng, &time);
    const auto T = geometry.link_transforms(q + d);
    for (std::size_t l = 0; l < geometry.links(); ++l) {
      for (const Vec3& p0 : geometry.link_points[l]) {
        const Vec3i cell = lattice.cell_of(T[l] * p0);
        if (!lattice.contains(cell)) continue;
        const std::size_t i = lattice.index(cell);
        if (!set.reachable[i] || set.min_time[i] > time + 1e-6) {
          ADD_FAILURE() << "motion " << k << " link " << l << ": " << (T[l] * p0).transpose() << " at " << time
                        << " s, min_time " << set.min_time[i];
          ++misses;
          break;
        }
      }
    }
  }
  return set.count();
}

TEST(ReachLeafCollapse, FingerSubtreeStaysConservative) {
  const Chain input = lwr_with_finger(0.02, 4, 0.03), geometry = lwr_with_finger(0.004, 4, 0.03);
  Eigen::VectorXd q = Eigen::VectorXd::Zero(11);
  q.head(7) << 0.3, 0.6, -0.2, -1.3, 0.4, 0.9, 0.1;
  q.tail(4) << 0.2, -0.5, 0.0, 0.7;
  for (double r : {0.05, 0.02}) {
    const std::size_t swept = expect_safe(input, geometry, q, r, 0.0, 3000, 1);
    const std::size_t collapsed = expect_safe(input, geometry, q, r, 0.1, 3000, 2);
    // A wider collapse takes the LWR's wrist too: still conservative.
    const std::size_t wide = expect_safe(input, geometry, q, r, 0.35, 3000, 3);
    std::cout << "[reach] finger r=" << r << ": |C| every joint " << swept << ", leaf_collapse 0.1 " << collapsed
              << ", 0.35 " << wide << "\n";
    EXPECT_LE(collapsed, swept * 105 / 100) << "the collapse must not make the set looser";
  }
}

TEST(ReachLeafCollapse, WholeRobotCollapsedIsFixedBalls) {
  // A robot that fits in the limit entirely: one ball (or grown points) at time 0, still holding
  // every sampled motion; nothing is swept.
  const Chain input = lwr_with_finger(0.01, 3, 0.02), geometry = lwr_with_finger(0.002, 3, 0.02);
  Chain small_in, small_geo;
  for (const Chain* c : {&input, &geometry}) {
    Chain& s = c == &input ? small_in : small_geo;
    s.joints.assign(c->joints.end() - 3, c->joints.end());
    s.link_points.assign(c->link_points.end() - 4, c->link_points.end());
  }
  const Eigen::VectorXd q = Eigen::VectorXd::Constant(3, 0.3);
  expect_safe(small_in, small_geo, q, 0.02, 0.1, 3000, 4);
}

TEST(ReachLeafCollapse, PrismaticJointInTheSubtree) {
  // A wrist (revolute), a slide of ±4 cm (prismatic) and a finger (revolute) on the LWR: collapsed
  // at 0.3 m (as one ball or grown points, whichever bound is smaller) and at 0.15 m (a part).
  auto build = [](double spacing) {
    Chain c = testing::mobile_lwr(spacing, false);
    const Vec3 tip = c.link_points.back().back();
    c.joints.push_back(ChainJoint{true, Vec3(1, 1, 0).normalized(), tip, -0.04, 0.04, 0.1, "slide"});
    c.link_points.emplace_back();
    testing::add_segment(c.link_points.back(), tip, tip + Vec3(0.0, 0.0, 0.05), spacing);
    const Vec3 knuckle = tip + Vec3(0.0, 0.0, 0.05);
    c.joints.push_back(ChainJoint{false, Vec3::UnitX(), knuckle, -1.5, 1.5, 4.0, "finger"});
    c.link_points.emplace_back();
    testing::add_segment(c.link_points.back(), knuckle, knuckle + Vec3(0.0, 0.06, 0.0), spacing);
    return c;
  };
  const Chain input = build(0.02), geometry = build(0.004);
  Eigen::VectorXd q = Eigen::VectorXd::Zero(9);
  q.head(7) << 0.3, 0.6, -0.2, -1.3, 0.4, 0.9, 0.1;
  q.tail(2) << 0.01, 0.5;
  for (double limit : {0.0, 0.15, 0.3}) expect_safe(input, geometry, q, 0.05, limit, 3000, 5);
}

}  // namespace
}  // namespace closerange::reach
