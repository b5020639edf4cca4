//! Reachability grid C(t) on the built-in robot (omni_lwr.urdf, default platform 1.0 / 1.0 m/s,
//! 1.5 rad/s; the default scene's first arm keyframe) configured as the pipeline does: median
//! compute time (one thread) at 0.10, 0.05 and 0.02 m with the lattice-aligned joints swept exactly
//! and, side by side, by the general sampled sweep (the earlier method); over-approximation
//! against the cells touched by dense surface samples under sampled admissible motions.
#include "../tests/cpp/reach/robot_motions.hpp"

#include <closerange/reach/reachability_grid.hpp>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <random>
#include <vector>

void bench_reach() {
  using namespace closerange;
  robot::RobotModelConfig model_config;
  model_config.urdf = std::filesystem::path(__FILE__).parent_path().parent_path() / "python" / "closerange" / "data" / "robots" / "omni_lwr.urdf";
  model_config.platform = robot::PlatformConfig{1.0, 1.0, 1.5};
  // (the path of this source file: CMake compiles it by its absolute path)
  const robot::RobotModel model(model_config);
  const reach::testing::MovingRobot moving(model, model_config.platform, 0.02);
  Eigen::VectorXd q(7);
  q << 0.0, 0.4, 0.0, -1.2, 0.0, 0.8, 0.0;
  const robot::RobotState state = model.state(q);
  for (double r : {0.10, 0.05, 0.02}) {
    const Lattice lattice(r, Box{Vec3(-2.5, -2.5, 0.0), Vec3(2.5, 2.5, 2.2)});
    const double spacing = std::min(0.05, r / 2.0);
    std::vector<int> links;
    const Points3 points = model.sample_points_base(state, spacing, &links);
    // Cells touched by dense samples under sampled motions.
    std::vector<uint8_t> sampled(lattice.size(), 0);
    std::mt19937 rng(1);
    for (int k = 0; k < 5000; ++k) {
      moving.for_each_point(moving.sample(q, 0.5, rng), [&](const Vec3& p) {
        const Vec3i c = lattice.cell_of(p);
        if (lattice.contains(c)) sampled[lattice.index(c)] = 1;
      });
    }
    const std::size_t n_sampled = count(sampled);
    for (reach::AlignedSweep method : {reach::AlignedSweep::exact, reach::AlignedSweep::sampled}) {
      reach::ReachabilityGrid::Config config;
      config.point_radius = 1.25 * spacing;  // what the sample points cover (test_reach_robot_model)
      config.sweep_cell = std::min(0.05, r);
      config.aligned_sweep = method;
      const reach::ReachabilityGrid grid(config);
      std::vector<double> ms;
      reach::ReachableSet set;
      const int reps = method == reach::AlignedSweep::sampled ? (r < 0.03 ? 1 : 3) : 9;
      for (int rep = 0; rep < reps; ++rep) {
        const auto t0 = std::chrono::steady_clock::now();
        set = grid.compute(lattice, state, points, links);
        ms.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
      }
      std::nth_element(ms.begin(), ms.begin() + ms.size() / 2, ms.end());
      std::printf("reach: r = %.2f m, %lld points, sweep cell %.3f m, aligned joints %s: median %.1f ms (%d runs), "
                  "|C| = %zu cells, sampled motions %zu, ratio %.2f\n",
                  r, static_cast<long long>(points.rows()), set.sweep_cell,
                  method == reach::AlignedSweep::exact ? "exact  " : "sampled", ms[ms.size() / 2], reps, set.count(),
                  n_sampled, static_cast<double>(set.count()) / static_cast<double>(n_sampled));
    }
  }
}
