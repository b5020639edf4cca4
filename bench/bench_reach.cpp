//! Reachability grid C(t) on the hand-built mobile LWR (platform + 7-DoF arm, ~2000 surface points at
//! 0.05 m): median compute time at 0.10, 0.05 and 0.02 m, and the over-approximation against the
//! cells touched by sampled admissible motions of the same points.
#include "../tests/cpp/reach/reach_fixtures.hpp"

#include <closerange/reach/reachability_grid.hpp>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <random>
#include <vector>

void bench_reach() {
  using namespace closerange;
  const reach::testing::Chain robot = reach::testing::mobile_lwr(0.05);
  const Eigen::VectorXd q = reach::testing::mobile_lwr_q();
  std::vector<int> links;
  const Points3 points = robot.points(q, &links);
  const robot::RobotState state = robot.state(q);
  const reach::ReachabilityGrid grid;
  std::printf("reach: %lld points, %zu motions, horizon %.2f s, sweep cell target %.3f m\n",
              static_cast<long long>(points.rows()), state.motions.size(), grid.config().horizon,
              grid.config().sweep_cell);
  for (double r : {0.10, 0.05, 0.02}) {
    const Lattice lattice(r, Box{Vec3(-2.5, -2.5, 0.0), Vec3(2.5, 2.5, 2.2)});
    std::vector<double> ms;
    reach::ReachableSet set;
    for (int rep = 0; rep < (r < 0.03 ? 5 : 15); ++rep) {
      const auto t0 = std::chrono::steady_clock::now();
      set = grid.compute(lattice, state, points, links);
      ms.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
    }
    std::nth_element(ms.begin(), ms.begin() + ms.size() / 2, ms.end());
    // Cells touched by sampled motions (the input points themselves, no covering radius).
    std::vector<uint8_t> sampled(lattice.size(), 0);
    std::mt19937 rng(1);
    for (int k = 0; k < 20000; ++k) {
      double time = 0.0;
      const Eigen::VectorXd d = robot.sample_delta(q, grid.config().horizon, rng, &time);
      const auto T = robot.link_transforms(q + d);
      for (std::size_t l = 0; l < robot.links(); ++l) {
        for (const Vec3& p0 : robot.link_points[l]) {
          const Vec3i c = lattice.cell_of(T[l] * p0);
          if (lattice.contains(c)) sampled[lattice.index(c)] = 1;
        }
      }
    }
    const std::size_t n_sampled = count(sampled);
    std::printf("reach: r = %.2f m (sweep cell %.3f m): median %.2f ms, |C| = %zu cells, sampled motions %zu, ratio %.2f\n",
                r, set.sweep_cell, ms[ms.size() / 2], set.count(), n_sampled,
                static_cast<double>(set.count()) / static_cast<double>(n_sampled));
  }
}
