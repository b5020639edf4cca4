//! Renderer benchmark: 640 × 480 depth images of the built-in robot (its URDF meshes) and of a
//! heavier robot-sized mesh set (~20 k triangles), and the self filter on a frame of that scene.
//! Prints medians (one core).
#include "../tests/cpp/render/test_meshes.hpp"

#include <closerange/filter/self_filter.hpp>
#include <closerange/render/render.hpp>
#include <closerange/robot/robot_model.hpp>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <functional>
#include <numbers>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

namespace {

using namespace closerange;

//! A 7-link arm of capsule-like links (stretched spheres), ~20 k triangles, in the optical frame
//! of a camera 1.5 m in front of it.
std::vector<TriangleMesh> arm_meshes_cam() {
  std::vector<TriangleMesh> meshes;
  Vec3 joint(0.0, 0.45, 1.6);
  const Vec3 steps[7] = {{0.0, -0.2, 0.05},  {0.05, -0.15, 0.0},  {0.1, -0.1, -0.05}, {0.12, 0.0, -0.1},
                         {0.08, 0.05, -0.1}, {0.05, 0.05, -0.05}, {0.03, 0.03, 0.0}};
  for (const Vec3& step : steps) {
    TriangleMesh link = test::sphere_mesh(Vec3::Zero(), 1.0, 24, 60);  // 2880 triangles
    const double length = step.norm();
    // Scale to an ellipsoid along `step`, radius 0.07, centred between the joints.
    const Vec3 axis = step / length;
    const Eigen::Quaterniond q = Eigen::Quaterniond::FromTwoVectors(Vec3::UnitZ(), axis);
    for (Eigen::Index i = 0; i < link.vertices.rows(); ++i) {
      Vec3 p = link.vertices.row(i).transpose();
      p = Vec3(0.07 * p.x(), 0.07 * p.y(), (0.5 * length + 0.07) * p.z());
      link.vertices.row(i) = (q * p + joint + 0.5 * step).transpose();
    }
    meshes.push_back(link);
    joint += step;
  }
  return meshes;
}

double thread_cpu_ms() {
  timespec t{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return 1e3 * static_cast<double>(t.tv_sec) + 1e-6 * static_cast<double>(t.tv_nsec);
}

//! Median wall time and median thread CPU time [ms] of `runs` calls (CPU time is the robust
//! figure on a shared machine: it leaves out time the thread waited for a core).
struct Timing {
  double wall_ms = 0.0, cpu_ms = 0.0;
};
template <class F>
Timing median_ms(int runs, F&& f) {
  std::vector<double> wall, cpu;
  for (int i = 0; i < runs; ++i) {
    const auto t0 = std::chrono::steady_clock::now();
    const double c0 = thread_cpu_ms();
    f();
    cpu.push_back(thread_cpu_ms() - c0);
    wall.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
  }
  std::nth_element(wall.begin(), wall.begin() + runs / 2, wall.end());
  std::nth_element(cpu.begin(), cpu.begin() + runs / 2, cpu.end());
  return {wall[runs / 2], cpu[runs / 2]};
}

//! The built-in robot (omni_lwr.urdf, collision meshes) in the optical frame of a 640 × 480
//! Kinect-class camera 2.4 m in front of the platform at 0.9 m height, looking back at it: the
//! whole robot, platform and arm, fills the image's height. One set of meshes per arm configuration
//! of a slow sweep of every joint (the arm at work).
std::vector<std::vector<TriangleMesh>> builtin_robot_views_cam(std::size_t& triangles) {
  robot::RobotModelConfig config;
  // (the path of this source file: CMake compiles it by its absolute path)
  config.urdf = std::filesystem::path(__FILE__).parent_path().parent_path() / "python" / "closerange" / "data" /
                "robots" / "omni_lwr.urdf";
  const robot::RobotModel model(config);
  Isometry3 T_base_cam = Isometry3::Identity();
  T_base_cam.linear().col(0) = Vec3::UnitY();   // x right
  T_base_cam.linear().col(1) = -Vec3::UnitZ();  // y down
  T_base_cam.linear().col(2) = -Vec3::UnitX();  // z along the view
  T_base_cam.translation() = Vec3(3.0, 0.0, 0.9);
  const Isometry3 T_cam_base = T_base_cam.inverse();
  std::vector<std::vector<TriangleMesh>> views;
  const auto n = static_cast<Eigen::Index>(model.joint_names().size());
  for (int k = 0; k < 20; ++k) {
    Eigen::VectorXd q(n);
    for (Eigen::Index j = 0; j < n; ++j) q[j] = 0.8 * std::sin(0.3 * k + 0.7 * static_cast<double>(j));
    std::vector<TriangleMesh> meshes;
    triangles = 0;
    for (const auto& m : model.collision_meshes_base(model.state(q))) {
      meshes.push_back(transformed(m, T_cam_base));
      triangles += m.faces.rows();
    }
    views.push_back(std::move(meshes));
  }
  return views;
}

}  // namespace

void bench_render() {
  const auto camera = sensor::DepthCamera::from_fov(640, 480, 57.0 * std::numbers::pi / 180.0,
                                                    43.0 * std::numbers::pi / 180.0, 0.6, 7.0);
  {
    std::size_t robot_triangles = 0;
    const auto views = builtin_robot_views_cam(robot_triangles);
    std::size_t view = 0, robot_covered = 0;
    render::Rendering reused;
    const Timing robot_ms = median_ms(100, [&] {
      render::render(camera, views[view++ % views.size()], reused);
      robot_covered +=
          std::count_if(reused.range.value.begin(), reused.range.value.end(), [](float z) { return !std::isnan(z); });
    });
    std::printf(
        "render: built-in robot (omni_lwr, %zu triangles) 640x480 from 2.4 m in front, 20 arm configurations, "
        "%zu pixels covered on average: median %.3f ms wall, %.3f ms CPU (100 runs, reused Rendering)\n",
        robot_triangles, robot_covered / 100, robot_ms.wall_ms, robot_ms.cpu_ms);
    view = 0;
    const Timing robot_fresh_ms = median_ms(100, [&] {
      const auto r = render::render(camera, views[view++ % views.size()]);
      (void)r;
    });
    std::printf(
        "render: built-in robot as above, a fresh Rendering each time: median %.3f ms wall, %.3f ms CPU (100 runs)\n",
        robot_fresh_ms.wall_ms, robot_fresh_ms.cpu_ms);
  }
  const auto meshes = arm_meshes_cam();
  std::size_t triangles = 0;
  for (const auto& m : meshes) triangles += m.faces.rows();
  std::size_t covered = 0;
  const Timing render_ms = median_ms(50, [&] {
    const auto r = render::render(camera, meshes);
    covered = std::count_if(r.range.value.begin(), r.range.value.end(), [](float z) { return !std::isnan(z); });
  });
  std::printf(
      "render: depth camera 640x480, %zu triangles, %zu pixels covered: median %.3f ms wall, %.3f ms CPU (50 runs)\n",
      triangles, covered, render_ms.wall_ms, render_ms.cpu_ms);
  {
    // Cross-check on the same meshes: ray casting every pixel (the slow reference).
    const auto r = render::render(camera, meshes);
    const auto reference = render::render(camera, render::RayCaster(meshes));
    std::size_t mismatched = 0;
    for (std::size_t i = 0; i < r.range.value.size(); ++i)
      mismatched += !(r.mesh_id[i] == reference.mesh_id[i] &&
                      (std::isnan(r.range.value[i]) ? std::isnan(reference.range.value[i])
                                                    : std::abs(r.range.value[i] - reference.range.value[i]) <= 1e-4f));
    std::printf(
        "render: rasteriser vs ray casting every pixel: %zu of %zu pixels differ (coverage, mesh or > 1e-4 m)\n",
        mismatched, r.range.value.size());
  }
  render::Rendering reused;
  std::size_t reused_covered = 0;
  const Timing reused_ms = median_ms(50, [&] {
    render::render(camera, meshes, reused);
    reused_covered =
        std::count_if(reused.range.value.begin(), reused.range.value.end(), [](float z) { return !std::isnan(z); });
  });
  std::printf(
      "render: depth camera 640x480 into a reused Rendering, %zu pixels covered: median %.3f ms wall, %.3f ms CPU (50 "
      "runs)\n",
      reused_covered, reused_ms.wall_ms, reused_ms.cpu_ms);
  const Timing empty_ms = median_ms(50, [&] {
    const auto r = render::render(camera, std::vector<TriangleMesh>{});
    (void)r;
  });
  std::printf(
      "render: depth camera 640x480, no triangles (allocation + clear): median %.3f ms wall, %.3f ms CPU (50 runs)\n",
      empty_ms.wall_ms, empty_ms.cpu_ms);

  const Timing bvh_ms = median_ms(50, [&] {
    const render::RayCaster caster(meshes);
    (void)caster;
  });
  std::printf("render: RayCaster build, %zu triangles: median %.3f ms wall, %.3f ms CPU (50 runs)\n", triangles,
              bvh_ms.wall_ms, bvh_ms.cpu_ms);

  // Self filter: each link mesh is held in its own frame (a frame at its first joint, turned);
  // the measured frame is the robot seen with noise, in front of a wall at 3 m.
  std::vector<Isometry3> T_base_link;  // B = the camera frame here
  std::vector<TriangleMesh> meshes_link;
  for (std::size_t l = 0; l < meshes.size(); ++l) {
    Isometry3 T = Isometry3::Identity();
    T.linear() = Eigen::AngleAxisd(0.3 * static_cast<double>(l), Vec3(1.0, 2.0, 3.0).normalized()).toRotationMatrix();
    T.translation() = meshes[l].vertices.colwise().mean().transpose();
    T_base_link.push_back(T);
    meshes_link.push_back(transformed(meshes[l], T.inverse()));
  }
  const auto robot = render::render(camera, meshes);
  std::mt19937 rng(1);
  std::normal_distribution<float> noise(0.0f, 0.005f);
  sensor::RangeImage frame{camera.width, camera.height, std::vector<float>(robot.range.value.size(), 3.0f)};
  for (std::size_t i = 0; i < frame.value.size(); ++i)
    if (!std::isnan(robot.range.value[i])) frame.value[i] = robot.range.value[i] + noise(rng);
  const Timing setup_ms = median_ms(5, [&] {
    const filter::SelfFilter f(filter::SelfFilter::Config{0.03}, meshes_link);
    (void)f;
  });
  std::printf(
      "render: self filter construction (per-link BVHs), %zu links: median %.3f ms wall, %.3f ms CPU (5 runs)\n",
      meshes.size(), setup_ms.wall_ms, setup_ms.cpu_ms);
  const filter::SelfFilter self_filter(filter::SelfFilter::Config{0.03}, meshes_link);
  const Isometry3 T_base_cam = Isometry3::Identity();
  std::size_t robot_rays = 0;
  const Timing filter_ms = median_ms(50, [&] {
    const auto labelled = self_filter.apply(T_base_link, camera, T_base_cam, frame);
    robot_rays = std::count(labelled.label.begin(), labelled.label.end(), filter::RayLabel::robot);
  });
  std::printf(
      "render: self filter 640x480, %zu triangles, %zu robot rays: median %.3f ms wall, %.3f ms CPU (50 runs)\n",
      triangles, robot_rays, filter_ms.wall_ms, filter_ms.cpu_ms);

  // A laser scanner (270°, 0.25°, 1081 beams) whose plane cuts the arm, 1 m to its side.
  const sensor::LaserScanner scanner{-135.0 * std::numbers::pi / 180.0, 0.25 * std::numbers::pi / 180.0, 1081, 0.05,
                                     10.0};
  Isometry3 T_base_laser = Isometry3::Identity();
  T_base_laser.linear().col(0) = Vec3::UnitX();
  T_base_laser.linear().col(1) = Vec3::UnitZ();
  T_base_laser.linear().col(2) = -Vec3::UnitY();
  T_base_laser.translation() = Vec3(-1.0, 0.3, 1.6);
  std::vector<TriangleMesh> meshes_laser;
  for (const auto& m : meshes) meshes_laser.push_back(transformed(m, T_base_laser.inverse()));
  const auto scan_robot = render::render(scanner, meshes_laser);
  sensor::RangeImage scan{scanner.count, 1, std::vector<float>(scanner.count, 4.0f)};
  for (int i = 0; i < scanner.count; ++i)
    if (!std::isnan(scan_robot.range.value[i])) scan.value[i] = scan_robot.range.value[i] + noise(rng);
  std::size_t laser_robot_rays = 0;
  const Timing laser_ms = median_ms(50, [&] {
    const auto labelled = self_filter.apply(T_base_link, scanner, T_base_laser, scan);
    laser_robot_rays = std::count(labelled.label.begin(), labelled.label.end(), filter::RayLabel::robot);
  });
  std::printf("render: self filter laser 1081 beams, %zu robot rays: median %.3f ms wall, %.3f ms CPU (50 runs)\n",
              laser_robot_rays, laser_ms.wall_ms, laser_ms.cpu_ms);
}

namespace {

//! Median, 95th percentile and maximum of per-frame times [ms].
struct Spread {
  double p50 = 0.0, p95 = 0.0, max = 0.0;
};
Spread spread(std::vector<double> t) {
  std::sort(t.begin(), t.end());
  const auto at = [&](double q) {
    return t[std::min(t.size() - 1, static_cast<std::size_t>(q * static_cast<double>(t.size() - 1) + 0.5))];
  };
  return {at(0.5), at(0.95), t.back()};
}

Isometry3 pose_xyz_rpy(const Vec3& xyz, double roll, double pitch, double yaw) {
  Isometry3 T = Isometry3::Identity();
  T.linear() = (Eigen::AngleAxisd(yaw, Vec3::UnitZ()) * Eigen::AngleAxisd(pitch, Vec3::UnitY()) *
                Eigen::AngleAxisd(roll, Vec3::UnitX()))
                   .toRotationMatrix();
  T.translation() = xyz;
  return T;
}

//! One self-filter case: a robot seen by a 640 × 480 Kinect-class camera over a sweep of arm
//! configurations. Per configuration the frame is the robot, the floor and a person-sized
//! cylinder rendered with the camera, with structured-light noise (σ = 0.0029 z²); the filter
//! runs with the setup's padding and floor. Prints per-frame thread CPU time p50 / p95 / max.
struct FilterCase {
  std::string name;
  const robot::RobotModel* model = nullptr;
  std::vector<Eigen::VectorXd> q;
  //! The camera's optical frame in B at a state (a camera on a moving link follows it).
  std::function<Isometry3(const robot::RobotState&)> T_base_cam;
  double padding = 0.05;
};

void run_filter_case(const FilterCase& c, const sensor::DepthCamera& camera) {
  if (const char* only = std::getenv("CLOSERANGE_SELF_FILTER_CASE"); only && c.name.find(only) == std::string::npos)
    return;  // (profiling one case)
  const char* rounds_env = std::getenv("CLOSERANGE_SELF_FILTER_ROUNDS");
  const int rounds = rounds_env ? std::max(1, std::atoi(rounds_env)) : 5;
  std::vector<TriangleMesh> meshes_link;
  std::size_t triangles = 0;
  for (std::size_t l = 0; l < c.model->link_names().size(); ++l) {
    meshes_link.push_back(c.model->collision_mesh(static_cast<int>(l)));
    triangles += static_cast<std::size_t>(meshes_link.back().faces.rows());
  }
  const filter::SelfFilter self_filter(filter::SelfFilter::Config{c.padding}, meshes_link);
  const filter::Floor floor{0.0, 0.05};
  std::mt19937 rng(3);
  std::normal_distribution<double> unit_noise(0.0, 1.0);
  struct Frame {
    std::vector<Isometry3> T_base_link;
    Isometry3 T_base_cam;
    sensor::RangeImage range;
  };
  std::vector<Frame> frames;
  std::size_t robot_pixels = 0;
  for (const auto& q : c.q) {
    const robot::RobotState state = c.model->state(q);
    Frame f{state.T_base_link, c.T_base_cam(state), {}};
    const Isometry3 T_cam_base = f.T_base_cam.inverse();
    std::vector<TriangleMesh> scene;
    for (const auto& m : c.model->collision_meshes_base(state)) {
      // Not rendered: a link whose mesh encloses the camera (a head camera sees out of its head).
      if (m.vertices.rows() > 0) {
        const TriangleMesh mc = transformed(m, T_cam_base);
        const Vec3 lo = mc.vertices.colwise().minCoeff().transpose(), hi = mc.vertices.colwise().maxCoeff().transpose();
        if ((lo.array() <= 0.0).all() && (hi.array() >= 0.0).all()) continue;
        scene.push_back(mc);
      }
    }
    const std::size_t robot_meshes = scene.size();
    scene.push_back(transformed(test::plane_mesh(0.0, 8.0), T_cam_base));
    scene.push_back(transformed(test::cylinder_mesh(Vec3(1.3, 0.9, 0.0), 0.25, 0.0, 1.8, 24), T_cam_base));
    const auto r = render::render(camera, scene);
    f.range = r.range;
    for (std::size_t i = 0; i < f.range.value.size(); ++i) {
      float& z = f.range.value[i];
      if (std::isnan(z)) continue;
      z = static_cast<float>(z + 0.0029 * z * z * unit_noise(rng));
      robot_pixels += r.mesh_id[i] >= 0 && static_cast<std::size_t>(r.mesh_id[i]) < robot_meshes;
    }
    frames.push_back(std::move(f));
  }
  std::vector<double> cpu;
  std::size_t robot_rays = 0;
  for (int round = 0; round < rounds; ++round)
    for (const auto& f : frames) {
      const double c0 = thread_cpu_ms();
      const auto labelled = self_filter.apply(f.T_base_link, camera, f.T_base_cam, f.range, floor);
      cpu.push_back(thread_cpu_ms() - c0);
      if (round == 0)
        robot_rays +=
            static_cast<std::size_t>(std::count(labelled.label.begin(), labelled.label.end(), filter::RayLabel::robot));
    }
  const Spread s = spread(cpu);
  std::printf(
      "self filter %s: %zu links, %zu triangles, padding %.2f m, 640x480, %zu configurations x %d: robot pixels %zu, "
      "robot rays %zu per frame; CPU p50 %.3f ms, p95 %.3f ms, max %.3f ms\n",
      c.name.c_str(), meshes_link.size(), triangles, c.padding, frames.size(), rounds, robot_pixels / frames.size(),
      robot_rays / frames.size(), s.p50, s.p95, s.max);
}

//! Replays camera frames of the product's simulator written by bench/self_filter_frames.py (the
//! bench's moving stream: the built-in robot at its velocity limits, the default scene's person):
//! the built-in robot, its padding 0.05 m and floor, every frame's joint state and camera pose as
//! captured. Prints per-frame thread CPU p50 / p95 / max over `rounds` passes and the slowest
//! frames. Environment: CLOSERANGE_SELF_FILTER_FRAMES (the file), _ROUNDS (5), _PICK ("44,7": only
//! those frames), _ALL (every frame's times), _ONLY (skip the synthetic cases), _REUSE (one output
//! for every frame, sized before the first). File format (little
//! endian): int32 frames, links; per frame int32 w, h, 6 double fx fy cx cy range_min range_max, 16
//! double T_base_sensor (row-major), links × 16 double T_base_link, w·h float32 range, w·h uint8
//! simulator label (unused here).
void replay_filter_frames(const std::filesystem::path& file, int rounds) {
  std::FILE* in = std::fopen(file.c_str(), "rb");
  if (!in) {
    std::printf("self filter replay: cannot open %s\n", file.c_str());
    return;
  }
  auto read = [&](void* p, std::size_t bytes) {
    if (std::fread(p, 1, bytes, in) != bytes) throw std::runtime_error("self filter replay: short file");
  };
  auto read_pose = [&] {
    std::array<double, 16> m{};
    read(m.data(), sizeof m);
    Isometry3 T = Isometry3::Identity();
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 4; ++c) T.matrix()(r, c) = m[static_cast<std::size_t>(4 * r + c)];
    return T;
  };
  int32_t count = 0, links = 0;
  read(&count, 4);
  read(&links, 4);
  struct Frame {
    sensor::DepthCamera camera;
    Isometry3 T_base_cam;
    std::vector<Isometry3> T_base_link;
    sensor::RangeImage range;
  };
  std::vector<Frame> frames;
  for (int k = 0; k < count; ++k) {
    int32_t size[2];
    double p[6];
    read(size, sizeof size);
    read(p, sizeof p);
    Frame f{sensor::DepthCamera{size[0], size[1], p[0], p[1], p[2], p[3], p[4], p[5]}, read_pose(), {}, {}};
    for (int l = 0; l < links; ++l) f.T_base_link.push_back(read_pose());
    const auto n = static_cast<std::size_t>(size[0]) * static_cast<std::size_t>(size[1]);
    f.range = sensor::RangeImage{size[0], size[1], std::vector<float>(n)};
    read(f.range.value.data(), 4 * n);
    std::vector<uint8_t> label(n);
    read(label.data(), n);
    frames.push_back(std::move(f));
  }
  if (const char* pick = std::getenv("CLOSERANGE_SELF_FILTER_PICK")) {  // "44,7": only these frames (profiling)
    std::vector<Frame> picked;
    for (const char* c = pick; *c;) {
      char* end = nullptr;
      picked.push_back(frames[static_cast<std::size_t>(std::strtol(c, &end, 10))]);
      c = *end ? end + 1 : end;
    }
    frames = picked;
  }
  std::fclose(in);
  robot::RobotModelConfig config;
  config.urdf = std::filesystem::path(__FILE__).parent_path().parent_path() / "python" / "closerange" / "data" /
                "robots" / "omni_lwr.urdf";
  const robot::RobotModel model(config);
  std::vector<TriangleMesh> meshes_link;
  for (std::size_t l = 0; l < model.link_names().size(); ++l)
    meshes_link.push_back(model.collision_mesh(static_cast<int>(l)));
  const filter::SelfFilter self_filter(filter::SelfFilter::Config{0.05}, meshes_link);
  const filter::Floor floor{0.0, 0.05};
  std::vector<double> cpu, slowest(frames.size(), 0.0);
  std::size_t robot_rays = 0;
  // _REUSE: into one output sized (its pages touched) before the first frame, as a caller keeping
  // one per sensor from its set-up would; else a fresh output per frame (apply's return value).
  const bool reuse = std::getenv("CLOSERANGE_SELF_FILTER_REUSE") != nullptr;
  filter::LabelledRays kept;
  if (reuse && !frames.empty()) {
    const auto n = frames[0].range.value.size();
    kept.range.value.assign(n, 0.0f);
    kept.label.assign(n, filter::RayLabel::none);
  }
  for (int round = 0; round < rounds; ++round)
    for (std::size_t k = 0; k < frames.size(); ++k) {
      const Frame& f = frames[k];
      const double c0 = thread_cpu_ms();
      filter::LabelledRays fresh;
      filter::LabelledRays& labelled = reuse ? kept : fresh;
      self_filter.apply(f.T_base_link, f.camera, f.T_base_cam, f.range, floor, labelled);
      const double ms = thread_cpu_ms() - c0;
      cpu.push_back(ms);
      slowest[k] = std::max(slowest[k], ms);
      if (round == 0)
        robot_rays +=
            static_cast<std::size_t>(std::count(labelled.label.begin(), labelled.label.end(), filter::RayLabel::robot));
    }
  const Spread s = spread(cpu);
  std::printf(
      "self filter replay %s: %zu camera frames x %d: robot rays %zu per frame; CPU p50 %.3f ms, p95 %.3f ms, max "
      "%.3f ms\n",
      file.filename().c_str(), frames.size(), rounds, robot_rays / std::max<std::size_t>(1, frames.size()), s.p50,
      s.p95, s.max);
  std::vector<std::size_t> order(frames.size());
  for (std::size_t k = 0; k < order.size(); ++k) order[k] = k;
  std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return slowest[a] > slowest[b]; });
  std::printf("self filter replay: slowest frames (index: max ms):");
  for (std::size_t k = 0; k < std::min<std::size_t>(5, order.size()); ++k)
    std::printf(" %zu: %.3f", order[k], slowest[order[k]]);
  std::printf("\n");
  if (std::getenv("CLOSERANGE_SELF_FILTER_ALL")) {
    for (std::size_t k = 0; k < frames.size(); ++k) {
      std::printf("frame %zu:", k);
      for (int round = 0; round < rounds; ++round)
        std::printf(" %.3f", cpu[static_cast<std::size_t>(round) * frames.size() + k]);
      std::printf("\n");
    }
  }
}
}  // namespace

//! The self filter on robots seen by their own 640 × 480 cameras: the built-in robot from its
//! Kinect masts (default_setup.yaml), TIAGo (example-robot-data, when EXAMPLE_ROBOT_DATA_DIR names
//! it) from its head camera and from a camera 2.4 m in front.
void bench_self_filter() {
  if (const char* file = std::getenv("CLOSERANGE_SELF_FILTER_FRAMES")) {
    const char* rounds = std::getenv("CLOSERANGE_SELF_FILTER_ROUNDS");
    replay_filter_frames(file, rounds ? std::max(1, std::atoi(rounds)) : 5);
    if (std::getenv("CLOSERANGE_SELF_FILTER_ONLY")) return;
  }
  const auto camera = sensor::DepthCamera::from_fov(640, 480, 57.0 * std::numbers::pi / 180.0,
                                                    43.0 * std::numbers::pi / 180.0, 0.6, 7.0);
  const int configurations = 20;
  {
    robot::RobotModelConfig config;
    config.urdf = std::filesystem::path(__FILE__).parent_path().parent_path() / "python" / "closerange" / "data" /
                  "robots" / "omni_lwr.urdf";
    const robot::RobotModel model(config);
    FilterCase c;
    c.model = &model;
    const auto n = static_cast<Eigen::Index>(model.joint_names().size());
    for (int k = 0; k < configurations; ++k) {
      Eigen::VectorXd q(n);
      for (Eigen::Index j = 0; j < n; ++j) q[j] = 0.8 * std::sin(0.3 * k + 0.7 * static_cast<double>(j));
      c.q.push_back(q);
    }
    c.name = "built-in, kinect_left";
    c.T_base_cam = [](const robot::RobotState&) {
      return pose_xyz_rpy(Vec3(-0.55, 0.30, 1.90), -2.1255, 0.0, -1.4010);
    };
    run_filter_case(c, camera);
    c.name = "built-in, kinect_right";
    c.T_base_cam = [](const robot::RobotState&) {
      return pose_xyz_rpy(Vec3(-0.55, -0.30, 1.90), -2.1255, 0.0, -1.7406);
    };
    run_filter_case(c, camera);
  }
  const char* erd = std::getenv("EXAMPLE_ROBOT_DATA_DIR");
  const std::filesystem::path tiago =
      erd ? std::filesystem::path(erd) / "robots" / "tiago_description" / "robots" / "tiago.urdf" : "";
  if (!erd || !std::filesystem::exists(tiago)) {
    std::printf("self filter TIAGo: skipped (EXAMPLE_ROBOT_DATA_DIR does not name example-robot-data's share dir)\n");
    return;
  }
  robot::RobotModelConfig config;
  config.urdf = tiago;
  config.package_paths["example-robot-data"] = erd;
  const robot::RobotModel model(config);
  FilterCase c;
  c.model = &model;
  const auto& names = model.joint_names();
  for (int k = 0; k < configurations; ++k) {
    Eigen::VectorXd q = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(names.size()));
    for (std::size_t i = 0; i < names.size(); ++i) {  // the arm at work in front of the robot, the head looking at it
      const std::string& j = names[i];
      const double s = std::sin(0.3 * k + 0.7 * static_cast<double>(i));
      if (j == "torso_lift_joint") q[static_cast<Eigen::Index>(i)] = 0.15 + 0.1 * s;
      if (j == "arm_1_joint") q[static_cast<Eigen::Index>(i)] = 0.4 + 0.4 * s;
      if (j == "arm_2_joint") q[static_cast<Eigen::Index>(i)] = -0.3 + 0.3 * s;
      if (j == "arm_3_joint") q[static_cast<Eigen::Index>(i)] = -1.5 + 0.5 * s;
      if (j == "arm_4_joint") q[static_cast<Eigen::Index>(i)] = 1.6 + 0.4 * s;
      if (j == "arm_5_joint" || j == "arm_6_joint" || j == "arm_7_joint") q[static_cast<Eigen::Index>(i)] = 0.8 * s;
      if (j == "head_2_joint") q[static_cast<Eigen::Index>(i)] = -0.7;
      if (j.rfind("hand_", 0) == 0) q[static_cast<Eigen::Index>(i)] = 0.5 + 0.5 * s;
    }
    c.q.push_back(q);
  }
  const int head = model.link_index("xtion_optical_frame");
  if (head >= 0) {
    c.name = "TIAGo, head camera (xtion_optical_frame)";
    c.T_base_cam = [head](const robot::RobotState& s) { return s.T_base_link[static_cast<std::size_t>(head)]; };
    run_filter_case(c, camera);
  }
  c.name = "TIAGo, camera 2.4 m in front at 0.9 m";
  c.T_base_cam = [](const robot::RobotState&) {
    Isometry3 T = Isometry3::Identity();
    T.linear().col(0) = Vec3::UnitY();
    T.linear().col(1) = -Vec3::UnitZ();
    T.linear().col(2) = -Vec3::UnitX();
    T.translation() = Vec3(2.4, 0.0, 0.9);
    return T;
  };
  run_filter_case(c, camera);
}
