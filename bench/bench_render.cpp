//! Renderer benchmark: a 640 × 480 depth image of a robot-sized mesh set (~20 k triangles),
//! and the self filter on a frame of that scene. Prints medians of 50 runs (one core).
#include "../tests/cpp/render/test_meshes.hpp"

#include <closerange/filter/self_filter.hpp>
#include <closerange/render/render.hpp>
#include <closerange/robot/robot_model.hpp>

#include <algorithm>
#include <array>
#include <limits>
#include <stdexcept>
#include <string>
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
  const Vec3 steps[7] = {{0.0, -0.2, 0.05}, {0.05, -0.15, 0.0},  {0.1, -0.1, -0.05}, {0.12, 0.0, -0.1},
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

//! The rasteriser as it was before the float/incremental rewrite (reference for the side-by-side timing).
namespace old_raster {
using namespace closerange;
using render::Rendering;
constexpr double kNearClip = 1e-6;  // m: triangles are clipped to z >= this before projection
constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();

void check_rays(int width, int height) {
  if (width <= 0 || height <= 0) {
    throw std::invalid_argument("render: the sensor model has no rays (" + std::to_string(width) + " x " +
                                std::to_string(height) + ")");
  }
}

void check_faces(const std::vector<TriangleMesh>& meshes) {
  for (std::size_t m = 0; m < meshes.size(); ++m) {
    const auto nv = meshes[m].vertices.rows();
    const auto& faces = meshes[m].faces;
    if (faces.size() == 0) continue;
    if (faces.minCoeff() < 0 || faces.maxCoeff() >= nv) {
      throw std::invalid_argument("mesh " + std::to_string(m) + ": a face index is outside [0, " +
                                  std::to_string(nv) + ")");
    }
    if (!meshes[m].vertices.allFinite()) {
      throw std::invalid_argument("mesh " + std::to_string(m) + ": a vertex is not finite");
    }
  }
}

//! ceil(x) for 0 <= x < 2^31 without a library call.
inline int ceil_nonnegative(double x) {
  const int i = static_cast<int>(x);
  return i + (i < x);
}

//! Rasterises one convex polygon (projected vertices, counter- or clockwise) into the z-buffer.
//! Inverse depth is affine in (u, v): 1/z = wu·u + wv·v + w0 (the triangle's plane).
struct Rasteriser {
  const sensor::DepthCamera& camera;
  std::vector<float>& depth;
  std::vector<int32_t>& mesh_id;

  //! `plane(wu, wv, w0)` gives the inverse-depth plane; called only when some pixel centre may be covered.
  template <class Plane>
  void polygon(const std::array<Eigen::Vector2d, 4>& q, int n, Plane&& plane, int32_t id) {
    double umin = q[0].x(), umax = umin, vmin = q[0].y(), vmax = vmin;
    for (int i = 1; i < n; ++i) {
      umin = std::min(umin, q[i].x());
      umax = std::max(umax, q[i].x());
      vmin = std::min(vmin, q[i].y());
      vmax = std::max(vmax, q[i].y());
    }
    if (!(umax >= 0.0 && vmax >= 0.0 && umin <= camera.width - 1 && vmin <= camera.height - 1)) return;
    // Clamped in double first: near-plane vertices project far outside the image.
    const int v0 = ceil_nonnegative(std::max(0.0, vmin));
    const int v1 = static_cast<int>(std::min(camera.height - 1.0, vmax));  // floor: the value is >= 0
    const int u_first = ceil_nonnegative(std::max(0.0, umin));
    const int u_last = static_cast<int>(std::min(camera.width - 1.0, umax));
    if (v0 > v1 || u_first > u_last) return;
    // Signed area gives the orientation; edge functions are made non-negative inside.
    double area = 0.0;
    for (int i = 0; i < n; ++i) {
      const auto& a = q[i];
      const auto& b = q[(i + 1) % n];
      area += a.x() * b.y() - b.x() * a.y();
    }
    if (area == 0.0) return;
    const double sign = area > 0.0 ? 1.0 : -1.0;
    double wu = 0.0, wv = 0.0, w0 = 0.0;
    if (!plane(wu, wv, w0)) return;
    // Edge i: E(u, v) = A·u + B·v + C >= 0 inside.
    std::array<double, 4> A, B, C;
    for (int i = 0; i < n; ++i) {
      const auto& a = q[i];
      const auto& b = q[(i + 1) % n];
      A[i] = -sign * (b.y() - a.y());
      B[i] = sign * (b.x() - a.x());
      C[i] = -(A[i] * a.x() + B[i] * a.y());
    }
    const int width = camera.width;
    auto write = [&](int u, int v, float* d, int32_t* id_row) {
      const double w = wu * u + wv * v + w0;
      if (!(w > 0.0)) return;
      const auto z = static_cast<float>(1.0 / w);
      if (!(d[u] <= z)) {  // NaN (empty) or farther
        d[u] = z;
        id_row[u] = id;
      }
    };
    if (u_last - u_first < 8) {
      // Few pixel centres in the box: test each with the edge functions.
      for (int v = v0; v <= v1; ++v) {
        float* d = depth.data() + static_cast<std::size_t>(v) * width;
        int32_t* id_row = mesh_id.data() + static_cast<std::size_t>(v) * width;
        for (int u = u_first; u <= u_last; ++u) {
          bool in = true;
          for (int i = 0; i < n; ++i) in &= A[i] * u + B[i] * v + C[i] >= 0.0;
          if (in) write(u, v, d, id_row);
        }
      }
      return;
    }
    for (int v = v0; v <= v1; ++v) {
      double lo = u_first, hi = u_last;
      bool empty = false;
      for (int i = 0; i < n; ++i) {
        const double r = B[i] * v + C[i];  // A·u + r >= 0
        if (A[i] > 0.0) {
          lo = std::max(lo, -r / A[i]);
        } else if (A[i] < 0.0) {
          hi = std::min(hi, -r / A[i]);
        } else if (r < 0.0) {
          empty = true;
        }
      }
      if (empty || lo > hi) continue;
      int ua = static_cast<int>(std::ceil(lo));
      int ub = static_cast<int>(std::floor(hi));
      // The span from divisions may be off by an ulp at its ends: confirm them with the edge functions.
      auto inside = [&](int u) {
        for (int i = 0; i < n; ++i)
          if (A[i] * u + B[i] * v + C[i] < 0.0) return false;
        return true;
      };
      if (ua - 1 >= u_first && inside(ua - 1)) --ua;
      if (ub + 1 <= u_last && inside(ub + 1)) ++ub;
      while (ua <= ub && !inside(ua)) ++ua;
      while (ub >= ua && !inside(ub)) --ub;
      float* d = depth.data() + static_cast<std::size_t>(v) * width;
      int32_t* id_row = mesh_id.data() + static_cast<std::size_t>(v) * width;
      for (int u = ua; u <= ub; ++u) write(u, v, d, id_row);
    }
  }
};

Rendering render_camera(const sensor::DepthCamera& camera, const std::vector<TriangleMesh>& meshes) {
  check_rays(camera.width, camera.height);
  check_faces(meshes);
  if (!(camera.fx > 0.0 && camera.fy > 0.0)) throw std::invalid_argument("render: camera fx and fy must be > 0");
  Rendering out;
  const auto n = static_cast<std::size_t>(camera.width) * camera.height;
  out.range.width = camera.width;
  out.range.height = camera.height;
  out.range.value.assign(n, kNaN);
  out.mesh_id.assign(n, -1);
  Rasteriser raster{camera, out.range.value, out.mesh_id};
  const double fx = camera.fx, fy = camera.fy, cx = camera.cx, cy = camera.cy;
  std::vector<Eigen::Vector2d> uv;
  std::vector<uint8_t> in_front;
  for (std::size_t m = 0; m < meshes.size(); ++m) {
    const auto& mesh = meshes[m];
    const auto nv = mesh.vertices.rows();
    uv.resize(nv);
    in_front.resize(nv);
    for (Eigen::Index i = 0; i < nv; ++i) {
      const double z = mesh.vertices(i, 2);
      in_front[i] = z >= kNearClip;
      if (in_front[i]) uv[i] = {fx * mesh.vertices(i, 0) / z + cx, fy * mesh.vertices(i, 1) / z + cy};
    }
    for (Eigen::Index f = 0; f < mesh.faces.rows(); ++f) {
      const int32_t i0 = mesh.faces(f, 0), i1 = mesh.faces(f, 1), i2 = mesh.faces(f, 2);
      if (in_front[i0] && in_front[i1] && in_front[i2]) {
        // No pixel centre inside the bounding box: nothing to do (most sub-pixel triangles).
        const double umin = std::min({uv[i0].x(), uv[i1].x(), uv[i2].x()});
        const double umax = std::max({uv[i0].x(), uv[i1].x(), uv[i2].x()});
        const double vmin = std::min({uv[i0].y(), uv[i1].y(), uv[i2].y()});
        const double vmax = std::max({uv[i0].y(), uv[i1].y(), uv[i2].y()});
        if (umax < 0.0 || vmax < 0.0 || umin > camera.width - 1 || vmin > camera.height - 1) continue;
        if (ceil_nonnegative(std::max(0.0, umin)) > static_cast<int>(std::min(camera.width - 1.0, umax)) ||
            ceil_nonnegative(std::max(0.0, vmin)) > static_cast<int>(std::min(camera.height - 1.0, vmax)))
          continue;
      }
      const Vec3 p0 = mesh.vertices.row(i0).transpose();
      const Vec3 p1 = mesh.vertices.row(i1).transpose();
      const Vec3 p2 = mesh.vertices.row(i2).transpose();
      const bool in0 = p0.z() >= kNearClip, in1 = p1.z() >= kNearClip, in2 = p2.z() >= kNearClip;
      if (!in0 && !in1 && !in2) continue;
      // Plane n·p = h; along pixel ray z·((u − cx)/fx, (v − cy)/fy, 1): 1/z = (n·ray)/h.
      auto plane = [&](double& wu, double& wv, double& w0) {
        const Vec3 normal = (p1 - p0).cross(p2 - p0);
        const double h = normal.dot(p0);
        if (!(std::abs(h) > 1e-14 * normal.norm())) return false;  // seen edge-on (or degenerate)
        wu = normal.x() / (fx * h);
        wv = normal.y() / (fy * h);
        w0 = (normal.z() - normal.x() * cx / fx - normal.y() * cy / fy) / h;
        return true;
      };
      std::array<Eigen::Vector2d, 4> q;
      int count = 0;
      if (in0 && in1 && in2) {
        q[0] = uv[i0];
        q[1] = uv[i1];
        q[2] = uv[i2];
        count = 3;
      } else {
        // Sutherland–Hodgman against z >= kNearClip: a triangle gives at most a quadrilateral.
        const std::array<Vec3, 3> p{p0, p1, p2};
        const std::array<bool, 3> in{in0, in1, in2};
        for (int k = 0; k < 3; ++k) {
          const Vec3& a = p[k];
          const Vec3& b = p[(k + 1) % 3];
          if (in[k]) q[count++] = {fx * a.x() / a.z() + cx, fy * a.y() / a.z() + cy};
          if (in[k] != in[(k + 1) % 3]) {
            const double t = (kNearClip - a.z()) / (b.z() - a.z());
            const Vec3 c = a + t * (b - a);
            q[count++] = {fx * c.x() / kNearClip + cx, fy * c.y() / kNearClip + cy};
          }
        }
      }
      raster.polygon(q, count, plane, static_cast<int32_t>(m));
    }
  }
  return out;
}

}  // namespace old_raster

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
      robot_covered += std::count_if(reused.range.value.begin(), reused.range.value.end(), [](float z) { return !std::isnan(z); });
    });
    std::printf("render: built-in robot (omni_lwr, %zu triangles) 640x480 from 2.4 m in front, 20 arm configurations, "
                "%zu pixels covered on average: median %.3f ms wall, %.3f ms CPU (100 runs, reused Rendering)\n",
                robot_triangles, robot_covered / 100, robot_ms.wall_ms, robot_ms.cpu_ms);
    view = 0;
    const Timing robot_fresh_ms = median_ms(100, [&] { const auto r = render::render(camera, views[view++ % views.size()]); (void)r; });
    std::printf("render: built-in robot as above, a fresh Rendering each time: median %.3f ms wall, %.3f ms CPU (100 runs)\n",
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
  std::printf("render: depth camera 640x480, %zu triangles, %zu pixels covered: median %.3f ms wall, %.3f ms CPU (50 runs)\n",
              triangles, covered, render_ms.wall_ms, render_ms.cpu_ms);
  std::size_t old_covered = 0, mismatched = 0;
  const auto reference = old_raster::render_camera(camera, meshes);
  const Timing old_ms = median_ms(50, [&] {
    const auto r = old_raster::render_camera(camera, meshes);
    old_covered = std::count_if(r.range.value.begin(), r.range.value.end(), [](float z) { return !std::isnan(z); });
  });
  {
    const auto r = render::render(camera, meshes);
    for (std::size_t i = 0; i < r.range.value.size(); ++i)
      mismatched += !(r.mesh_id[i] == reference.mesh_id[i] &&
                      (std::isnan(r.range.value[i]) ? std::isnan(reference.range.value[i])
                                                    : std::abs(r.range.value[i] - reference.range.value[i]) <= 1e-4f));
  }
  std::printf("render: previous rasteriser (reference), %zu pixels covered: median %.3f ms wall, %.3f ms CPU (50 runs); %zu pixels differ\n",
              old_covered, old_ms.wall_ms, old_ms.cpu_ms, mismatched);
  render::Rendering reused;
  std::size_t reused_covered = 0;
  const Timing reused_ms = median_ms(50, [&] {
    render::render(camera, meshes, reused);
    reused_covered = std::count_if(reused.range.value.begin(), reused.range.value.end(), [](float z) { return !std::isnan(z); });
  });
  std::printf("render: depth camera 640x480 into a reused Rendering, %zu pixels covered: median %.3f ms wall, %.3f ms CPU (50 runs)\n",
              reused_covered, reused_ms.wall_ms, reused_ms.cpu_ms);
  const Timing empty_ms = median_ms(50, [&] { const auto r = render::render(camera, std::vector<TriangleMesh>{}); (void)r; });
  std::printf("render: depth camera 640x480, no triangles (allocation + clear): median %.3f ms wall, %.3f ms CPU (50 runs)\n",
              empty_ms.wall_ms, empty_ms.cpu_ms);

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
