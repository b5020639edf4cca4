//! Reachability grid C(t), a fresh sweep configured as the pipeline does (horizon 0.5 s, times floored
//! to T/5): median and max compute time (one thread; wall and thread CPU, the machine is shared) at
//! 0.10, 0.05 and 0.02 m, and the over-approximation |C| / |cells touched by dense surface samples
//! under sampled admissible motions|, on
//!  - the built-in robot (omni_lwr.urdf, platform 1.0 / 1.0 m/s, 1.5 rad/s; a mid-motion arm state),
//!  - TIAGo from example-robot-data with its hand (25 finger joints) and the same platform, when
//!    EXAMPLE_ROBOT_DATA_DIR names the package's share dir (`make bench-stages` sets it).
//! Side by side (alternating run by run): the arm's sampled sweep moving every boundary cube through the
//! whole interval (SampledCubes::boundary, the reference and the sweep before the armsweep helper's
//! change) and the default; and the default kept as the pipeline keeps it, compact(compute()) beside
//! compute_compact (the byte ticks straight from the sweep). (Earlier comparisons — leaf_collapse 0,
//! AlignedBalls::sampled, AlignedChain::floats — are recorded in docs/reachability.md.)
//! `closerange_bench reach-once` computes one C(t) (for callgrind): CLOSERANGE_REACH_R (m, default 0.05),
//! CLOSERANGE_REACH_CHAIN (ticks | floats), CLOSERANGE_REACH_CUBES (front | boundary), CLOSERANGE_REACH_ROBOT
//! (built-in | tiago), CLOSERANGE_REACH_REPS (computes, default 1).
#include "../tests/cpp/reach/robot_motions.hpp"

#include <closerange/reach/reachability_grid.hpp>

#include <time.h>
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <limits>
#include <optional>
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
      reach::SampledCubes cubes;
      const char* label;
    };
    const std::vector<Variant> variants = {
        Variant{reach::SampledCubes::boundary, "arm: every boundary cube, whole interval"},
        Variant{reach::SampledCubes::front, "default"}};
    const double collapse_default = reach::ReachabilityGrid::Config{}.leaf_collapse;
    std::vector<reach::ReachabilityGrid> grids;
    for (const Variant& v : variants) {
      reach::ReachabilityGrid::Config config;
      config.sampled_cubes = v.cubes;
      config.horizon = kHorizon;
      config.time_step = kHorizon / 5.0;
      config.point_radius = 1.25 * spacing;  // what the sample points cover (test_reach_robot_model)
      config.leaf_collapse = collapse_default;
      grids.emplace_back(config);
    }
    // The variants alternate run by run (the machine is shared: side by side, not one after another).
    std::vector<std::vector<double>> wall(variants.size()), cpu(variants.size());
    std::vector<std::size_t> cells(variants.size());
    // Beside them, the default as the pipeline keeps it (a CompactReachableSet): compact(compute()), the
    // pipeline's call before compute_compact, and compute_compact.
    std::vector<double> cpu_then_compact, cpu_compact;
    const int reps = r < 0.03 ? 3 : 9;
    auto thread_ms = [] {
      timespec c;
      clock_gettime(CLOCK_THREAD_CPUTIME_ID, &c);
      return static_cast<double>(c.tv_sec) * 1e3 + static_cast<double>(c.tv_nsec) * 1e-6;
    };
    for (int rep = 0; rep < reps; ++rep) {
      for (std::size_t k = 0; k < variants.size(); ++k) {
        timespec c0, c1;
        clock_gettime(CLOCK_THREAD_CPUTIME_ID, &c0);
        const auto t0 = std::chrono::steady_clock::now();
        const reach::ReachableSet set = grids[k].compute(lattice, state, points, links);
        wall[k].push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
        clock_gettime(CLOCK_THREAD_CPUTIME_ID, &c1);
        cpu[k].push_back(static_cast<double>(c1.tv_sec - c0.tv_sec) * 1e3 +
                         static_cast<double>(c1.tv_nsec - c0.tv_nsec) * 1e-6);
        cells[k] = set.count();
      }
      const reach::ReachabilityGrid& grid = grids.back();
      double t0 = thread_ms();
      const reach::CompactReachableSet a =
          reach::compact(grid.compute(lattice, state, points, links), grid.config().horizon);
      cpu_then_compact.push_back(thread_ms() - t0);
      t0 = thread_ms();
      const reach::CompactReachableSet b = grid.compute_compact(lattice, state, points, links);
      cpu_compact.push_back(thread_ms() - t0);
      if (a.ticks != b.ticks) std::printf("reach %s: compute_compact differs from compact(compute())\n", label);
    }
    std::sort(cpu_then_compact.begin(), cpu_then_compact.end());
    std::sort(cpu_compact.begin(), cpu_compact.end());
    std::printf(
        "reach %s: r = %.2f m, default kept compact: compact(compute()) thread CPU median %.1f max %.1f ms, "
        "compute_compact median %.1f max %.1f ms (%d runs)\n",
        label, r, cpu_then_compact[reps / 2], cpu_then_compact.back(), cpu_compact[reps / 2], cpu_compact.back(), reps);
    for (std::size_t k = 0; k < variants.size(); ++k) {
      std::sort(wall[k].begin(), wall[k].end());
      std::sort(cpu[k].begin(), cpu[k].end());
      std::printf(
          "reach %s: r = %.2f m, %lld points, leaf_collapse %.2f m, %s: wall median %.1f max %.1f ms, thread CPU "
          "median %.1f max %.1f ms (%d runs), |C| = %zu, sampled motions %zu, ratio %.2f\n",
          label, r, static_cast<long long>(points.rows()), collapse_default, variants[k].label, wall[k][reps / 2],
          wall[k].back(), cpu[k][reps / 2], cpu[k].back(), reps, cells[k], n_sampled,
          static_cast<double>(cells[k]) / static_cast<double>(n_sampled));
    }
  }
}

//! A robot of the bench: its model, the state's joint positions and a box wider than its C(t).
struct BenchRobot {
  robot::RobotModelConfig config;
  Eigen::VectorXd q;
  Box box;
};

BenchRobot built_in_robot() {
  BenchRobot b;
  // (the path of this source file: CMake compiles it by its absolute path)
  b.config.urdf = std::filesystem::path(__FILE__).parent_path().parent_path() / "python" / "closerange" / "data" /
                  "robots" / "omni_lwr.urdf";
  b.config.platform = robot::PlatformConfig{1.0, 1.0, 1.5};
  b.q.resize(7);
  b.q << 0.3, 0.5, 0.0, -1.0, 0.0, 0.8, 0.0;  // mid-motion
  b.box = Box{Vec3(-2.5, -2.5, 0.0), Vec3(2.5, 2.5, 2.2)};
  return b;
}

//! TIAGo from example-robot-data (EXAMPLE_ROBOT_DATA_DIR), or nothing when it is not there.
std::optional<BenchRobot> tiago_robot() {
  const char* erd = std::getenv("EXAMPLE_ROBOT_DATA_DIR");
  const std::filesystem::path tiago =
      erd ? std::filesystem::path(erd) / "robots" / "tiago_description" / "robots" / "tiago.urdf" : "";
  if (!erd || !std::filesystem::exists(tiago)) return std::nullopt;
  BenchRobot b;
  b.config.urdf = tiago;
  b.config.package_paths["example-robot-data"] = erd;
  b.config.platform = robot::PlatformConfig{1.0, 1.0, 1.5};
  const robot::RobotModel probe(b.config);
  b.q = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(probe.joint_names().size()));
  for (std::size_t i = 0; i < probe.joint_names().size(); ++i) {  // the arm bent in front of the robot
    const std::string& n = probe.joint_names()[i];
    if (n == "torso_lift_joint") b.q[i] = 0.15;
    if (n == "arm_1_joint") b.q[i] = 0.2;
    if (n == "arm_2_joint") b.q[i] = -0.3;
    if (n == "arm_4_joint") b.q[i] = 1.5;
    if (n == "arm_6_joint") b.q[i] = 0.3;
  }
  // A box wider than all TIAGo can reach in 0.5 s (≈ 2.3 m about B), so C(t) is not clipped.
  b.box = Box{Vec3(-3.5, -3.5, -0.2), Vec3(3.5, 3.5, 2.4)};
  return b;
}

}  // namespace

void bench_reach() {
  const BenchRobot builtin = built_in_robot();
  bench_robot("built-in", builtin.config, builtin.q, builtin.box, {0.10, 0.05, 0.02});
  const std::optional<BenchRobot> tiago = tiago_robot();
  if (!tiago) {
    std::printf("reach TIAGo: skipped (EXAMPLE_ROBOT_DATA_DIR does not name example-robot-data's share dir)\n");
    return;
  }
  bench_robot("TIAGo", tiago->config, tiago->q, tiago->box, {0.10, 0.05});
}

//! One C(t) in the bench's configuration, for callgrind (--toggle-collect on ReachabilityGrid::compute).
void bench_reach_once() {
  const char* r_env = std::getenv("CLOSERANGE_REACH_R");
  const char* chain_env = std::getenv("CLOSERANGE_REACH_CHAIN");
  const char* robot_env = std::getenv("CLOSERANGE_REACH_ROBOT");
  const double r = r_env ? std::atof(r_env) : 0.05;
  const bool floats = chain_env && std::string(chain_env) == "floats";
  const std::optional<BenchRobot> b =
      robot_env && std::string(robot_env) == "tiago" ? tiago_robot() : std::optional<BenchRobot>(built_in_robot());
  if (!b) {
    std::printf("reach-once: TIAGo not found (EXAMPLE_ROBOT_DATA_DIR)\n");
    return;
  }
  const robot::RobotModel model(b->config);
  const robot::RobotState state = model.state(b->q);
  const Lattice lattice(r, b->box);
  const double spacing = std::min(0.05, r / 2.0);
  std::vector<int> links;
  const Points3 points = model.sample_points_base(state, spacing, &links);
  reach::ReachabilityGrid::Config config;
  config.horizon = 0.5;
  config.time_step = 0.1;
  config.point_radius = 1.25 * spacing;
  config.aligned_chain = floats ? reach::AlignedChain::floats : reach::AlignedChain::ticks;
  const char* cubes_env = std::getenv("CLOSERANGE_REACH_CUBES");
  const bool boundary = cubes_env && std::string(cubes_env) == "boundary";
  config.sampled_cubes = boundary ? reach::SampledCubes::boundary : reach::SampledCubes::front;
  const char* reps_env = std::getenv("CLOSERANGE_REACH_REPS");  // more than one: for perf
  const int reps = reps_env ? std::max(1, std::atoi(reps_env)) : 1;
  const reach::ReachabilityGrid grid(config);
  reach::ReachableSet set;
  for (int rep = 0; rep < reps; ++rep) set = grid.compute(lattice, state, points, links);
  std::printf("reach-once: r = %.2f m, chain %s, arm cubes %s, |C| = %zu\n", r, floats ? "floats" : "ticks",
              boundary ? "boundary" : "front", set.count());
  // The least times too (to compare builds): their sum over C and an FNV-1a hash of min_time's bits.
  double time_sum = 0.0;
  uint64_t hash = 1469598103934665603ull;
  for (const float t : set.min_time) {
    if (t < std::numeric_limits<float>::infinity()) time_sum += t;
    uint32_t bits = 0;
    std::memcpy(&bits, &t, sizeof bits);
    hash = (hash ^ bits) * 1099511628211ull;
  }
  std::printf("reach-once: sum of least times over C %.3f s, hash of min_time %016llx\n", time_sum,
              static_cast<unsigned long long>(hash));
}
