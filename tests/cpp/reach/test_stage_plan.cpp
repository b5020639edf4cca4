//! The working grids' bounds (stage_plan.cpp): arc_bounds, a box turned through a joint's interval,
//! against the box's points turned at densely sampled angles of that interval.
#include "reach/stage_plan.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

namespace closerange::reach::detail {
namespace {

TEST(ReachArcBounds, HoldTheBoxTurnedAtEveryAngleOfTheInterval) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> unit(-1.0, 1.0), fraction(0.0, 1.0);
  double area_ratio = 0.0;
  int trials = 0;
  for (int trial = 0; trial < 400; ++trial) {
    Sweep j;
    // Oblique and lattice-aligned axes (either sign), intervals from a sliver to a full turn.
    if (trial % 4 == 0) {
      j.axis = Vec3::Zero();
      j.axis[trial % 3] = trial % 8 == 0 ? 1.0 : -1.0;
    } else {
      j.axis = Vec3(unit(rng), unit(rng), unit(rng)).normalized();
    }
    j.origin = Vec3(unit(rng), unit(rng), unit(rng));
    j.lower = -3.2 * fraction(rng) * fraction(rng);
    j.upper = 3.2 * fraction(rng) * fraction(rng);
    if (trial % 50 == 0) j.lower = -kPi, j.upper = kPi;
    Bounds box;
    box.add(Vec3(unit(rng), unit(rng), unit(rng)));
    box.add(box.lo + 0.6 * Vec3(fraction(rng), fraction(rng), fraction(rng)));
    const Bounds arcs = arc_bounds(box, j);
    const Bounds full = swept_bounds(box, j);
    Bounds sampled;
    for (int k = 0; k <= 2000; ++k) {
      const double delta = j.lower + (j.upper - j.lower) * k / 2000.0;
      const Eigen::AngleAxisd turn(delta, j.axis);
      for (int p = 0; p < 12; ++p) {  // the corners and random points of the box
        const Vec3 q = p < 8
                           ? Vec3((p & 1) ? box.hi.x() : box.lo.x(), (p & 2) ? box.hi.y() : box.lo.y(),
                                  (p & 4) ? box.hi.z() : box.lo.z())
                           : box.lo + (box.hi - box.lo).cwiseProduct(Vec3(fraction(rng), fraction(rng), fraction(rng)));
        const Vec3 turned = j.origin + turn * (q - j.origin);
        sampled.add(turned);
        for (int a = 0; a < 3; ++a) {
          ASSERT_GE(turned[a], arcs.lo[a]) << "trial " << trial << " delta " << delta << " axis " << a;
          ASSERT_LE(turned[a], arcs.hi[a]) << "trial " << trial << " delta " << delta << " axis " << a;
        }
      }
    }
    // Never wider than a full turn's bounds, and within the angle sampling of the true bounds.
    for (int a = 0; a < 3; ++a) {
      EXPECT_GE(arcs.lo[a], full.lo[a] - 1e-6);
      EXPECT_LE(arcs.hi[a], full.hi[a] + 1e-6);
      EXPECT_NEAR(arcs.lo[a], sampled.lo[a], 1e-4) << "trial " << trial;
      EXPECT_NEAR(arcs.hi[a], sampled.hi[a], 1e-4) << "trial " << trial;
    }
    area_ratio += (arcs.hi - arcs.lo).prod() / (full.hi - full.lo).prod();
    ++trials;
  }
  std::printf("[reach] arc bounds over full-turn bounds: mean volume ratio %.2f\n", area_ratio / trials);
}

}  // namespace
}  // namespace closerange::reach::detail
