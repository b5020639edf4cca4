//! Renderer benchmark: a 640 × 480 depth image of a robot-sized mesh set (~20 k triangles),
//! and the self filter on a frame of that scene. Prints medians of 50 runs (one core).
#include <closerange/filter/self_filter.hpp>
#include <closerange/render/render.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <numbers>
#include <random>
#include <vector>

namespace {

using namespace closerange;

TriangleMesh bench_sphere(const Vec3& centre, double radius, int rings, int segments) {
  TriangleMesh mesh;
  mesh.vertices.resize((rings + 1) * segments, 3);
  for (int r = 0; r <= rings; ++r)
    for (int s = 0; s < segments; ++s) {
      const double th = std::numbers::pi * r / rings, ph = 2.0 * std::numbers::pi * s / segments;
      mesh.vertices.row(r * segments + s) =
          (centre + radius * Vec3(std::sin(th) * std::cos(ph), std::sin(th) * std::sin(ph), std::cos(th))).transpose();
    }
  mesh.faces.resize(2 * rings * segments, 3);
  int f = 0;
  for (int r = 0; r < rings; ++r)
    for (int s = 0; s < segments; ++s) {
      const int a = r * segments + s, b = r * segments + (s + 1) % segments;
      mesh.faces.row(f++) << a, b, a + segments;
      mesh.faces.row(f++) << b, b + segments, a + segments;
    }
  return mesh;
}

//! A 7-link arm of capsule-like links (stretched spheres), ~20 k triangles, in the optical frame
//! of a camera 1.5 m in front of it.
std::vector<TriangleMesh> arm_meshes_cam() {
  std::vector<TriangleMesh> meshes;
  Vec3 joint(0.0, 0.45, 1.6);
  const Vec3 steps[7] = {{0.0, -0.2, 0.05}, {0.05, -0.15, 0.0},  {0.1, -0.1, -0.05}, {0.12, 0.0, -0.1},
                         {0.08, 0.05, -0.1}, {0.05, 0.05, -0.05}, {0.03, 0.03, 0.0}};
  for (const Vec3& step : steps) {
    TriangleMesh link = bench_sphere(Vec3::Zero(), 1.0, 24, 60);  // 2880 triangles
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
  return 1e3 * t.tv_sec + 1e-6 * t.tv_nsec;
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

}  // namespace

void bench_render() {
  const auto camera = sensor::DepthCamera::from_fov(640, 480, 57.0 * std::numbers::pi / 180.0,
                                                    43.0 * std::numbers::pi / 180.0, 0.6, 7.0);
  const auto meshes = arm_meshes_cam();
  std::size_t triangles = 0;
  for (const auto& m : meshes) triangles += m.faces.rows();
  std::size_t covered = 0;
  const Timing render_ms = median_ms(50, [&] {
    const auto r = render::render(camera, meshes);
    covered = std::count_if(r.range.value.begin(), r.range.value.end(), [](float z) { return !std::isnan(z); });
  });
  std::printf("render: depth camera 640x480, %zu triangles, %zu pixels covered: median %.3f ms wall, %.3f ms CPU (50 runs)\n",
              triangles, covered, render_ms.wall_ms, render_ms.cpu_ms);

  const Timing bvh_ms = median_ms(50, [&] { const render::RayCaster caster(meshes); (void)caster; });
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
  std::printf("render: self filter construction (per-link BVHs), %zu links: median %.3f ms wall, %.3f ms CPU (5 runs)\n",
              meshes.size(), setup_ms.wall_ms, setup_ms.cpu_ms);
  const filter::SelfFilter self_filter(filter::SelfFilter::Config{0.03}, meshes_link);
  const Isometry3 T_base_cam = Isometry3::Identity();
  std::size_t robot_rays = 0;
  const Timing filter_ms = median_ms(50, [&] {
    const auto labelled = self_filter.apply(T_base_link, camera, T_base_cam, frame);
    robot_rays = std::count(labelled.label.begin(), labelled.label.end(), filter::RayLabel::robot);
  });
  std::printf("render: self filter 640x480, %zu triangles, %zu robot rays: median %.3f ms wall, %.3f ms CPU (50 runs)\n",
              triangles, robot_rays, filter_ms.wall_ms, filter_ms.cpu_ms);

  // A laser scanner (270°, 0.25°, 1081 beams) whose plane cuts the arm, 1 m to its side.
  const sensor::LaserScanner scanner{-135.0 * std::numbers::pi / 180.0, 0.25 * std::numbers::pi / 180.0, 1081, 0.05, 10.0};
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
