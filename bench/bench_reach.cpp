//! Reachability grid C(t), a fresh sweep configured as the pipeline does (horizon 0.5 s, times floored
//! to T/5): median and max compute time (one thread; wall and thread CPU, the machine is shared) at
//! 0.10, 0.05 and 0.02 m, and the over-approximation |C| / |cells touched by dense surface samples
//! under sampled admissible motions|, on
//!  - the built-in robot (omni_lwr.urdf, platform 1.0 / 1.0 m/s, 1.5 rad/s; a mid-motion arm state),
//!  - TIAGo from example-robot-data with its hand (25 finger joints) and the same platform, when
//!    EXAMPLE_ROBOT_DATA_DIR names the package's share dir (`make bench-stages` sets it).
//! Side by side: leaf_collapse 0 (every joint swept; the sweep before issue 9), the own points of the
//! exact (platform, vertical-axis) stages swept by sampling (AlignedBalls::sampled, the sweep before
//! the reach helper's change), and the default.
#include "../tests/cpp/reach/robot_motions.hpp"

#include <closerange/reach/reachability_grid.hpp>

#include <time.h>
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <random>
#include <string>
#include <vector>

namespace {

using namespace closerange;

void bench_robot(const char* label, const robot::RobotModelConfig& model_config, const Eigen::VectorXd& q,
                 const Box& box, const std::vector<double>& resolutions) {
  const robot::RobotModel model(model_config);
  const reach::testing::MovingRobot moving(model, model_config.platform, 0.02);
  const robot::RobotState state = model.state(q);
  constexpr double kHorizon = 0.5;
  for (double r : resolutions) {
    const Lattice lattice(r, box);
    const double spacing = std::min(0.05, r / 2.0);  // as the pipeline's reach_spacing
    std::vector<int> links;
    const Points3 points = model.sample_points_base(state, spacing, &links);
    std::vector<uint8_t> sampled(lattice.size(), 0);
    std::mt19937 rng(1);
    for (int k = 0; k < 5000; ++k) {
      moving.for_each_point(moving.sample(q, kHorizon, rng), [&](const Vec3& p) {
        const Vec3i c = lattice.cell_of(p);
        if (lattice.contains(c)) sampled[lattice.index(c)] = 1;
      });
    }
    const std::size_t n_sampled = count(sampled);
    struct Variant {
      double collapse;
      reach::AlignedBalls balls;
      const char* label;
    };
    const double collapse_default = reach::ReachabilityGrid::Config{}.leaf_collapse;
    for (const Variant& v : {Variant{0.0, reach::AlignedBalls::sampled, "every joint swept, own balls sampled"},
                             Variant{collapse_default, reach::AlignedBalls::sampled, "own balls sampled"},
                             Variant{collapse_default, reach::AlignedBalls::cells, "default"}}) {
      const double collapse = v.collapse;
      reach::ReachabilityGrid::Config config;
      config.aligned_balls = v.balls;
      config.horizon = kHorizon;
      config.time_step = kHorizon / 5.0;
      config.point_radius = 1.25 * spacing;  // what the sample points cover (test_reach_robot_model)
      config.leaf_collapse = collapse;
      const reach::ReachabilityGrid grid(config);
      std::vector<double> wall, cpu;
      reach::ReachableSet set;
      const int reps = r < 0.03 ? 3 : 9;
      for (int rep = 0; rep < reps; ++rep) {
        timespec c0, c1;
        clock_gettime(CLOCK_THREAD_CPUTIME_ID, &c0);
        const auto t0 = std::chrono::steady_clock::now();
        set = grid.compute(lattice, state, points, links);
        wall.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
        clock_gettime(CLOCK_THREAD_CPUTIME_ID, &c1);
        cpu.push_back(static_cast<double>(c1.tv_sec - c0.tv_sec) * 1e3 +
                      static_cast<double>(c1.tv_nsec - c0.tv_nsec) * 1e-6);
      }
      std::sort(wall.begin(), wall.end());
      std::sort(cpu.begin(), cpu.end());
      std::printf(
          "reach %s: r = %.2f m, %lld points, leaf_collapse %.2f m, %s: wall median %.1f max %.1f ms, thread CPU "
          "median %.1f max %.1f ms (%d runs), |C| = %zu, sampled motions %zu, ratio %.2f\n",
          label, r, static_cast<long long>(points.rows()), collapse, v.label, wall[reps / 2], wall.back(),
          cpu[reps / 2], cpu.back(), reps, set.count(), n_sampled,
          static_cast<double>(set.count()) / static_cast<double>(n_sampled));
    }
  }
}

}  // namespace

void bench_reach() {
  robot::RobotModelConfig builtin;
  // (the path of this source file: CMake compiles it by its absolute path)
  builtin.urdf = std::filesystem::path(__FILE__).parent_path().parent_path() / "python" / "closerange" / "data" /
                 "robots" / "omni_lwr.urdf";
  builtin.platform = robot::PlatformConfig{1.0, 1.0, 1.5};
  Eigen::VectorXd q(7);
  q << 0.3, 0.5, 0.0, -1.0, 0.0, 0.8, 0.0;  // mid-motion
  bench_robot("built-in", builtin, q, Box{Vec3(-2.5, -2.5, 0.0), Vec3(2.5, 2.5, 2.2)}, {0.10, 0.05, 0.02});

  const char* erd = std::getenv("EXAMPLE_ROBOT_DATA_DIR");
  const std::filesystem::path tiago =
      erd ? std::filesystem::path(erd) / "robots" / "tiago_description" / "robots" / "tiago.urdf" : "";
  if (!erd || !std::filesystem::exists(tiago)) {
    std::printf("reach TIAGo: skipped (EXAMPLE_ROBOT_DATA_DIR does not name example-robot-data's share dir)\n");
    return;
  }
  robot::RobotModelConfig config;
  config.urdf = tiago;
  config.package_paths["example-robot-data"] = erd;
  config.platform = robot::PlatformConfig{1.0, 1.0, 1.5};
  const robot::RobotModel probe(config);
  Eigen::VectorXd qt = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(probe.joint_names().size()));
  for (std::size_t i = 0; i < probe.joint_names().size(); ++i) {  // the arm bent in front of the robot
    const std::string& n = probe.joint_names()[i];
    if (n == "torso_lift_joint") qt[i] = 0.15;
    if (n == "arm_1_joint") qt[i] = 0.2;
    if (n == "arm_2_joint") qt[i] = -0.3;
    if (n == "arm_4_joint") qt[i] = 1.5;
    if (n == "arm_6_joint") qt[i] = 0.3;
  }
  // A box wider than all TIAGo can reach in 0.5 s (≈ 2.3 m about B), so C(t) is not clipped.
  bench_robot("TIAGo", config, qt, Box{Vec3(-3.5, -3.5, -0.2), Vec3(3.5, 3.5, 2.4)}, {0.10, 0.05});
}
