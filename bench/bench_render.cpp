//! Renderer benchmark: 640 × 480 depth images of the built-in robot (its URDF meshes) and of a
//! heavier robot-sized mesh set (~20 k triangles), and the self filter on a frame of that scene.
//! Prints medians (one core).
#include "../tests/cpp/render/test_meshes.hpp"

#include <closerange/filter/self_filter.hpp>
#include <closerange/render/render.hpp>
#include <closerange/robot/robot_model.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <numbers>
#include <random>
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
