//! Reachability grid C(t) on the built-in robot (omni_lwr.urdf, default platform 1.0 / 1.0 m/s,
//! 1.5 rad/s; a mid-motion arm state) configured as the pipeline does: median
//! compute time (one thread; wall and thread CPU, the machine is shared) at 0.10, 0.05 and 0.02 m:
//! the platform exact, the arm joints by the sampled sweep and, side by side, on polar tables; at
//! the default sweep cell (the lattice resolution); over-approximation
//! against the cells touched by dense surface samples under sampled admissible motions.
#include "../tests/cpp/reach/robot_motions.hpp"

#include <closerange/reach/reachability_grid.hpp>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <random>
#include <time.h>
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
  q << 0.3, 0.5, 0.0, -1.0, 0.0, 0.8, 0.0;  // mid-motion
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
    struct Variant {
      reach::RevoluteSweep arm;
      double sweep_cell;  // 0: the lattice resolution (the default)
    };
    std::vector<Variant> variants = {{reach::RevoluteSweep::sampled, 0.0}, {reach::RevoluteSweep::polar, 0.0}};
    for (const Variant& v : variants) {
      reach::ReachabilityGrid::Config config;
      config.point_radius = 1.25 * spacing;  // what the sample points cover (test_reach_robot_model)
      config.sweep_cell = v.sweep_cell;
      config.revolute_sweep = v.arm;
      const reach::ReachabilityGrid grid(config);
      std::vector<double> wall, cpu;
      reach::ReachableSet set;
      const int reps = r < 0.03 ? 3 : 11;
      for (int rep = 0; rep < reps; ++rep) {
        timespec c0, c1;
        clock_gettime(CLOCK_THREAD_CPUTIME_ID, &c0);
        const auto t0 = std::chrono::steady_clock::now();
        set = grid.compute(lattice, state, points, links);
        wall.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
        clock_gettime(CLOCK_THREAD_CPUTIME_ID, &c1);
        cpu.push_back(static_cast<double>(c1.tv_sec - c0.tv_sec) * 1e3 + static_cast<double>(c1.tv_nsec - c0.tv_nsec) * 1e-6);
      }
      std::nth_element(wall.begin(), wall.begin() + reps / 2, wall.end());
      std::nth_element(cpu.begin(), cpu.begin() + reps / 2, cpu.end());
      std::printf("reach: r = %.2f m, %lld points, sweep cell %.3f m, arm joints %s: median %.1f ms wall, %.1f ms "
                  "thread CPU (%d runs), |C| = %zu cells, sampled motions %zu, ratio %.2f\n",
                  r, static_cast<long long>(points.rows()), set.sweep_cell,
                  v.arm == reach::RevoluteSweep::sampled ? "sampled" : "polar  ", wall[reps / 2], cpu[reps / 2], reps,
                  set.count(), n_sampled, static_cast<double>(set.count()) / static_cast<double>(n_sampled));
    }
  }
}
