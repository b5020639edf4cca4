#include <gtest/gtest.h>
#include <closerange/filter/self_filter.hpp>
#include <closerange/render/render.hpp>
#include <closerange/robot/robot_model.hpp>

#include <array>
#include <bit>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <functional>
#include <limits>
#include <numbers>
#include <random>

#include "render/test_meshes.hpp"

namespace closerange::filter {
namespace {

//! The optical frame (z forward, x to the right, y down) at `position` looking along `direction`.
Isometry3 camera_looking(const Vec3& position, const Vec3& direction) {
  Eigen::Matrix3d R;
  R.col(2) = direction.normalized();
  R.col(0) = Vec3(0, 0, 1).cross(R.col(2)).normalized() * -1.0;
  R.col(1) = R.col(2).cross(R.col(0));
  Isometry3 T = Isometry3::Identity();
  T.linear() = R;
  T.translation() = position;
  return T;
}

using sensor::DepthCamera;
using sensor::LaserScanner;
using sensor::Lidar;
using sensor::RangeImage;
constexpr double kDeg = std::numbers::pi / 180.0;
constexpr float kNaNf = std::numeric_limits<float>::quiet_NaN();

//! Oracle: distance from p to the nearest triangle of all meshes, by brute force.
double distance_to_meshes(const Vec3& p, const std::vector<TriangleMesh>& meshes) {
  double best = std::numeric_limits<double>::infinity();
  for (const auto& mesh : meshes)
    for (Eigen::Index f = 0; f < mesh.faces.rows(); ++f)
      best = std::min(best, render::point_triangle_distance_squared(p, mesh.vertices.row(mesh.faces(f, 0)),
                                                                    mesh.vertices.row(mesh.faces(f, 1)),
                                                                    mesh.vertices.row(mesh.faces(f, 2))));
  return std::sqrt(best);
}

template <class Model>
Vec3 ray_point(const Model& model, int u, int v, double value) {
  const Vec3 ray = model.ray(u, v);
  return value * (std::is_same_v<Model, DepthCamera> ? ray : ray.normalized());
}

std::vector<Isometry3> identity_poses(std::size_t n) { return std::vector<Isometry3>(n, Isometry3::Identity()); }

//! Checks every valid ray against the brute-force oracle; returns how many rays are robot.
//! The filter holds each mesh in a link frame at a random pose (seeded), T_base_link of the frame.
template <class Model>
int check_against_oracle(const Model& model, const std::vector<TriangleMesh>& meshes_base,
                         const Isometry3& T_base_sensor, const RangeImage& frame, double padding) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  std::vector<Isometry3> T_base_link;
  std::vector<TriangleMesh> meshes_link;
  for (const auto& mesh : meshes_base) {
    Isometry3 T = Isometry3::Identity();
    T.linear() = Eigen::Quaterniond(unit(rng), unit(rng), unit(rng), unit(rng)).normalized().toRotationMatrix();
    T.translation() = Vec3(unit(rng), unit(rng), unit(rng));
    T_base_link.push_back(T);
    meshes_link.push_back(transformed(mesh, T.inverse()));
  }
  const SelfFilter filter(SelfFilter::Config{padding}, meshes_link);
  const auto out = filter.apply(T_base_link, model, T_base_sensor, frame);
  int robot = 0;
  for (int v = 0; v < frame.height; ++v)
    for (int u = 0; u < frame.width; ++u) {
      const std::size_t i = static_cast<std::size_t>(v) * frame.width + u;
      const float m = frame.value[i];
      if (std::isnan(m)) {
        EXPECT_EQ(out.label[i], RayLabel::none);
        continue;
      }
      const double d = distance_to_meshes(T_base_sensor * ray_point(model, u, v, m), meshes_base);
      if (std::abs(d - padding) < 1e-6) continue;  // on the boundary: either label is right
      const RayLabel expected = d <= padding ? RayLabel::robot : RayLabel::obstacle;
      EXPECT_EQ(out.label[i], expected) << "ray " << u << "," << v << " distance " << d;
      robot += expected == RayLabel::robot;
    }
  return robot;
}

TEST(SelfFilter, BoxRobotPointsAtKnownDistances) {
  // A box robot [-0.2, 0.2]² × [1.8, 2.2] before a camera at the origin of B.
  const std::vector<TriangleMesh> robot{test::box_mesh(Vec3(-0.2, -0.2, 1.8), Vec3(0.2, 0.2, 2.2))};
  const auto camera = DepthCamera::from_fov(65, 49, 60.0 * kDeg, 45.0 * kDeg, 0.5, 7.0);  // pixel (32, 24) on the axis
  const SelfFilter filter(SelfFilter::Config{0.03}, robot);
  RangeImage frame{65, 49, std::vector<float>(65 * 49, 4.0f)};  // a wall at z = 4 behind
  const std::size_t centre = 24 * 65 + 32;
  auto label_at = [&](float value) {
    frame.value[centre] = value;
    return filter.apply(identity_poses(robot.size()), camera, Isometry3::Identity(), frame).label[centre];
  };
  EXPECT_EQ(label_at(1.8f), RayLabel::robot);      // on the surface
  EXPECT_EQ(label_at(1.78f), RayLabel::robot);     // 2 cm in front: within the padding
  EXPECT_EQ(label_at(1.76f), RayLabel::obstacle);  // 4 cm in front: just outside
  // 0.2 m inside the solid: farther than the padding from its surface -> obstacle (the safe side;
  // a sensor cannot see into the robot).
  EXPECT_EQ(label_at(2.0f), RayLabel::obstacle);
  EXPECT_EQ(label_at(1.825f), RayLabel::robot);  // 2.5 cm inside
  EXPECT_EQ(label_at(2.225f), RayLabel::robot);  // 2.5 cm behind the back face
  EXPECT_EQ(label_at(2.24f), RayLabel::obstacle);
  EXPECT_EQ(label_at(kNaNf), RayLabel::none);
}

TEST(SelfFilter, GrazingRayHittingAWallBehindIsObstacle) {
  const std::vector<TriangleMesh> robot{test::box_mesh(Vec3(-0.2, -0.2, 1.8), Vec3(0.2, 0.2, 2.2))};
  const auto camera = DepthCamera::from_fov(321, 241, 60.0 * kDeg, 45.0 * kDeg, 0.5, 7.0);
  // The first column whose centre ray passes beside the box's front edge x = 0.2, z = 1.8.
  const int u = static_cast<int>(std::floor(camera.project(Vec3(0.2, 0.0, 1.8))->u)) + 1, v = 120;
  const Vec3 ray = camera.ray(u, v);
  ASSERT_GT(ray.x() * 1.8, 0.2);   // the ray misses the box...
  ASSERT_LT(ray.x() * 1.8, 0.21);  // ...but passes within the padding of its front edge
  RangeImage frame{321, 241, std::vector<float>(321 * 241, 4.0f)};
  const SelfFilter filter(SelfFilter::Config{0.03}, robot);
  const std::size_t i = static_cast<std::size_t>(v) * 321 + u;
  EXPECT_EQ(filter.apply(identity_poses(robot.size()), camera, Isometry3::Identity(), frame).label[i],
            RayLabel::obstacle);
  frame.value[i] = 1.9f;  // a point beside the box's side, within the padding: robot
  ASSERT_LT(1.9 * ray.x() - 0.2, 0.03);
  EXPECT_EQ(filter.apply(identity_poses(robot.size()), camera, Isometry3::Identity(), frame).label[i], RayLabel::robot);
  frame.value[i] = 2.5f;  // behind the box, beside its back edge by more than the padding
  ASSERT_GT(std::hypot(2.5 * ray.x() - 0.2, 2.5 - 2.2), 0.03);
  EXPECT_EQ(filter.apply(identity_poses(robot.size()), camera, Isometry3::Identity(), frame).label[i],
            RayLabel::obstacle);
}

TEST(SelfFilter, CandidatesNeverMissARobotPointVersusOracle) {
  // A robot of boxes, spheres and cylinders; a camera looking at it from a pose in B; measurements
  // are the robot's depth offset by up to ±3 padding, holes, and a wall behind.
  std::mt19937 rng(42);
  const double padding = 0.04;
  std::vector<TriangleMesh> robot{test::box_mesh(Vec3(-0.3, -0.2, 0.0), Vec3(0.3, 0.2, 0.6)),
                                  test::sphere_mesh(Vec3(0.0, 0.0, 0.9), 0.15, 10, 20),
                                  test::cylinder_mesh(Vec3(0.25, 0.1, 0.0), 0.05, 0.6, 1.2, 16)};
  // Optical frame looking along about -x of B from (2, 0.3, 0.8).
  const Isometry3 T_base_cam = camera_looking(Vec3(2.0, 0.3, 0.8), Vec3(-1, -0.1, -0.05));
  const auto camera = DepthCamera::from_fov(160, 120, 57.0 * kDeg, 43.0 * kDeg, 0.6, 7.0);
  std::vector<TriangleMesh> robot_cam;
  for (const auto& m : robot) robot_cam.push_back(transformed(m, T_base_cam.inverse()));
  const auto rendered = render::render(camera, robot_cam);
  std::uniform_real_distribution<double> offset(-3.0 * padding, 3.0 * padding), unit(0.0, 1.0);
  RangeImage frame{160, 120, std::vector<float>(160 * 120)};
  for (std::size_t i = 0; i < frame.value.size(); ++i) {
    const float r = rendered.range.value[i];
    frame.value[i] = unit(rng) < 0.05 ? kNaNf : std::isnan(r) ? 3.5f : static_cast<float>(r + offset(rng));
  }
  // Also points in the air around the robot's silhouette.
  for (std::size_t i = 0; i < frame.value.size(); i += 3)
    if (std::isnan(rendered.range.value[i]) && unit(rng) < 0.5)
      frame.value[i] = static_cast<float>(1.2 + 1.2 * unit(rng));
  const int robot_rays = check_against_oracle(camera, robot, T_base_cam, frame, padding);
  EXPECT_GT(robot_rays, 1000);
}

TEST(SelfFilter, LaserTooCloseReturns) {
  // A scanner at the origin; a robot box just in front of beam 0° (x in [0.02, 0.3]).
  const LaserScanner scanner{-90.0 * kDeg, 1.0 * kDeg, 181, 0.05, 8.0};
  const std::vector<TriangleMesh> robot{test::box_mesh(Vec3(0.02, -0.05, -0.1), Vec3(0.3, 0.05, 0.1))};
  RangeImage frame{181, 1, std::vector<float>(181, 5.0f)};
  frame.value[90] = 0.03f;  // too close, 1 cm inside the robot box: robot, moved to range min
  frame.value[0] = 0.01f;   // too close at -90°: (0, -0.01, 0), 0.02 from the box, beyond the padding
  frame.value[180] = 0.0f;  // a zero return: too close, at the origin
  frame.value[10] = kNaNf;
  const SelfFilter filter(SelfFilter::Config{0.015}, robot);
  const auto out = filter.apply(identity_poses(robot.size()), scanner, Isometry3::Identity(), frame);
  EXPECT_EQ(out.label[90], RayLabel::robot);
  EXPECT_FLOAT_EQ(out.range.value[90], 0.05f);
  EXPECT_EQ(out.label[0], RayLabel::obstacle);
  EXPECT_FLOAT_EQ(out.range.value[0], 0.05f);
  EXPECT_EQ(out.label[180], RayLabel::obstacle);
  EXPECT_FLOAT_EQ(out.range.value[180], 0.05f);
  EXPECT_EQ(out.label[10], RayLabel::none);
  EXPECT_TRUE(std::isnan(out.range.value[10]));
  EXPECT_EQ(out.label[45], RayLabel::obstacle);
  EXPECT_FLOAT_EQ(out.range.value[45], 5.0f);
}

TEST(SelfFilter, LaserAndLidarAgainstOracle) {
  std::mt19937 rng(9);
  const double padding = 0.03;
  const std::vector<TriangleMesh> robot{test::cylinder_mesh(Vec3(0.6, 0.0, -0.5), 0.2, -0.5, 0.5, 24),
                                        test::box_mesh(Vec3(-0.5, -0.8, -0.2), Vec3(-0.2, 0.9, 0.3)),
                                        test::sphere_mesh(Vec3(-0.1, 0.5, 0.1), 0.1, 8, 16)};
  std::uniform_real_distribution<double> offset(-3.0 * padding, 3.0 * padding), unit(0.0, 1.0);
  Isometry3 T_base_sensor = Isometry3::Identity();
  T_base_sensor.linear() = Eigen::AngleAxisd(0.3, Vec3::UnitZ()).toRotationMatrix();
  T_base_sensor.translation() = Vec3(0.05, 0.02, 0.01);
  std::vector<TriangleMesh> robot_sensor;
  for (const auto& m : robot) robot_sensor.push_back(transformed(m, T_base_sensor.inverse()));
  auto frame_of = [&](const sensor::SensorModel& model) {
    const auto rendered = render::render(model, robot_sensor);
    RangeImage frame = rendered.range;
    for (auto& value : frame.value)
      value = std::isnan(value) ? static_cast<float>(0.3 + 2.0 * unit(rng)) : static_cast<float>(value + offset(rng));
    return frame;
  };
  const LaserScanner scanner{-135.0 * kDeg, 0.5 * kDeg, 541, 0.05, 8.0};
  EXPECT_GT(check_against_oracle(scanner, robot, T_base_sensor, frame_of(scanner), padding), 50);
  const Lidar lidar{-180.0 * kDeg, 1.0 * kDeg, 360, -15.0 * kDeg, 2.0 * kDeg, 16, 0.2, 10.0};
  EXPECT_GT(check_against_oracle(lidar, robot, T_base_sensor, frame_of(lidar), padding), 500);
}

//! The labels and values of a whole frame by their definition (SPEC §1.4, LabelledRays), ray by
//! ray with brute-force distances: none for a value that is not finite, above range max, negative
//! (or 0 for a camera), with NaN; otherwise the value moved up to range_min, and robot when the
//! measured point is within `padding` of a triangle, else floor when it is less than the margin
//! above the floor, else obstacle. Rays within 1e-6 m of either boundary are not checked.
//! Returns how many rays of each label were checked (none, obstacle, robot, floor).
template <class Model>
std::array<int, 4> check_frame_by_definition(const Model& model, const std::vector<TriangleMesh>& meshes_base,
                                             const Isometry3& T_base_sensor, const RangeImage& frame, double padding,
                                             const Floor& floor) {
  constexpr bool kCamera = std::is_same_v<Model, DepthCamera>;
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  std::vector<Isometry3> T_base_link;
  std::vector<TriangleMesh> meshes_link;
  std::vector<std::pair<Vec3, double>> spheres;  // bounding spheres in B (the oracle skips links beyond reach)
  for (const auto& mesh : meshes_base) {
    Isometry3 T = Isometry3::Identity();
    T.linear() = Eigen::Quaterniond(unit(rng), unit(rng), unit(rng), unit(rng)).normalized().toRotationMatrix();
    T.translation() = Vec3(unit(rng), unit(rng), unit(rng));
    T_base_link.push_back(T);
    meshes_link.push_back(transformed(mesh, T.inverse()));
    const Vec3 c = mesh.vertices.colwise().mean().transpose();
    spheres.emplace_back(c, (mesh.vertices.rowwise() - c.transpose()).rowwise().norm().maxCoeff());
  }
  const SelfFilter filter(SelfFilter::Config{padding}, meshes_link);
  const auto out = filter.apply(T_base_link, model, T_base_sensor, frame, floor);
  EXPECT_EQ(out.range.width, frame.width);
  EXPECT_EQ(out.range.height, frame.height);
  std::array<int, 4> counts{};
  for (int v = 0; v < frame.height; ++v)
    for (int u = 0; u < frame.width; ++u) {
      const std::size_t i = static_cast<std::size_t>(v) * frame.width + u;
      const float m = frame.value[i];
      const bool valid = std::isfinite(m) && m <= model.range_max && (kCamera ? m > 0.0f : m >= 0.0f);
      if (!valid) {
        EXPECT_EQ(out.label[i], RayLabel::none) << "ray " << u << "," << v << " value " << m;
        EXPECT_TRUE(std::isnan(out.range.value[i]));
        ++counts[0];
        continue;
      }
      EXPECT_EQ(out.range.value[i], std::max(m, static_cast<float>(model.range_min))) << "ray " << u << "," << v;
      const Vec3 p = T_base_sensor * ray_point(model, u, v, m);
      double d = std::numeric_limits<double>::infinity();
      for (std::size_t l = 0; l < meshes_base.size(); ++l)
        if ((p - spheres[l].first).norm() <= spheres[l].second + padding + 1e-6)
          d = std::min(d, distance_to_meshes(p, {meshes_base[l]}));
      const double height = p.z() - (floor.z + floor.margin);
      if (std::abs(d - padding) < 1e-6 || (d > padding && std::abs(height) < 1e-6)) continue;
      const RayLabel expected = d <= padding ? RayLabel::robot : height < 0.0 ? RayLabel::floor : RayLabel::obstacle;
      EXPECT_EQ(out.label[i], expected) << "ray " << u << "," << v << " value " << m << " distance " << d;
      ++counts[static_cast<std::size_t>(expected)];
    }
  return counts;
}

//! A robot of `links` small solids (boxes, spheres, cylinders) scattered over [lo, hi] in B.
std::vector<TriangleMesh> scattered_links(int links, const Vec3& lo, const Vec3& hi, std::mt19937& rng) {
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  std::vector<TriangleMesh> meshes;
  for (int k = 0; k < links; ++k) {
    const Vec3 c = lo + (hi - lo).cwiseProduct(Vec3(unit(rng), unit(rng), unit(rng)));
    const double r = 0.03 + 0.07 * unit(rng);
    if (k % 3 == 0)
      meshes.push_back(test::box_mesh(c - Vec3(r, 0.5 * r, r), c + Vec3(r, 0.5 * r, 1.5 * r)));
    else if (k % 3 == 1)
      meshes.push_back(test::sphere_mesh(c, r, 6, 10));
    else
      meshes.push_back(test::cylinder_mesh(c, 0.5 * r, c.z() - 2.0 * r, c.z() + 2.0 * r, 10));
  }
  return meshes;
}

TEST(SelfFilter, WholeFrameByDefinitionManyLinksFloorAndBadValues) {
  // 150 links (more than 64: the tiles' link sets alias; every link must still be searched where it
  // can matter), a floor under them, measured values of every kind: the robot's surface with noise
  // of ±2 padding, the floor, points in the air, NaN, ±inf, 0, negative, too close, beyond range.
  std::mt19937 rng(5);
  const double padding = 0.04;
  const Floor floor{0.0, 0.05};
  const auto robot = scattered_links(150, Vec3(-0.6, -0.6, 0.0), Vec3(0.6, 0.6, 1.2), rng);
  std::uniform_real_distribution<double> unit(0.0, 1.0), offset(-2.0 * padding, 2.0 * padding);
  auto frame_of = [&](const sensor::SensorModel& model, const Isometry3& T_base_sensor, double range_min,
                      double range_max) {
    std::vector<TriangleMesh> scene;
    for (const auto& m : robot) scene.push_back(transformed(m, T_base_sensor.inverse()));
    const std::size_t floor_mesh = scene.size();
    scene.push_back(transformed(test::plane_mesh(0.0, 10.0), T_base_sensor.inverse()));
    const auto rendered = render::render(model, scene);
    RangeImage frame = rendered.range;
    for (std::size_t i = 0; i < frame.value.size(); ++i) {
      float& value = frame.value[i];
      const double r = unit(rng);
      if (std::isnan(value)) {
        value = static_cast<float>(0.3 + 3.0 * unit(rng));
      } else if (rendered.mesh_id[i] == static_cast<int32_t>(floor_mesh)) {
        value = static_cast<float>(value * (1.0 + 0.05 * (unit(rng) - 0.5)));  // floor, some above the margin
      } else {
        value = static_cast<float>(value + offset(rng));
      }
      if (r < 0.01)
        value = std::numeric_limits<float>::quiet_NaN();
      else if (r < 0.015)
        value = std::numeric_limits<float>::infinity();
      else if (r < 0.02)
        value = -std::numeric_limits<float>::infinity();
      else if (r < 0.025)
        value = 0.0f;
      else if (r < 0.03)
        value = -0.5f;
      else if (r < 0.04)
        value = static_cast<float>(range_min * unit(rng));
      else if (r < 0.045)
        value = static_cast<float>(range_max * (1.0 + unit(rng)));
    }
    return frame;
  };
  // A camera above and in front, looking down at the robot and the floor.
  const Isometry3 T_base_cam = camera_looking(Vec3(1.8, 0.3, 1.9), Vec3(-1.0, -0.2, -0.8));
  const auto camera = DepthCamera::from_fov(160, 120, 57.0 * kDeg, 43.0 * kDeg, 0.6, 7.0);
  const auto cam =
      check_frame_by_definition(camera, robot, T_base_cam, frame_of(camera, T_base_cam, 0.6, 7.0), padding, floor);
  EXPECT_GT(cam[0], 500);
  EXPECT_GT(cam[1], 1000);
  EXPECT_GT(cam[2], 2000);
  EXPECT_GT(cam[3], 1000);
  // A lidar among the links, 0.5 m above the floor; a laser scanner in its plane.
  Isometry3 T_base_lidar = Isometry3::Identity();
  T_base_lidar.translation() = Vec3(0.1, -0.05, 0.5);
  const Lidar lidar{-180.0 * kDeg, 1.0 * kDeg, 360, -30.0 * kDeg, 2.0 * kDeg, 16, 0.2, 10.0};
  const auto li =
      check_frame_by_definition(lidar, robot, T_base_lidar, frame_of(lidar, T_base_lidar, 0.2, 10.0), padding, floor);
  EXPECT_GT(li[2], 300);
  EXPECT_GT(li[3], 100);
  Isometry3 T_base_laser = Isometry3::Identity();
  T_base_laser.linear() = Eigen::AngleAxisd(0.4, Vec3(0.3, 1.0, 0.0).normalized()).toRotationMatrix();
  T_base_laser.translation() = Vec3(0.0, 0.1, 0.3);
  const LaserScanner scanner{-135.0 * kDeg, 0.5 * kDeg, 541, 0.05, 8.0};
  const auto la = check_frame_by_definition(scanner, robot, T_base_laser, frame_of(scanner, T_base_laser, 0.05, 8.0),
                                            padding, floor);
  EXPECT_GT(la[2], 30);
  EXPECT_GT(la[3], 20);
}

//! Measurements within a few float steps of the floor margin (pass 1 tests in float and must
//! decide these in double): every label is the definition's, z_B = t_z + m · (b · ray) < z + margin.
template <class Model>
void check_floor_boundary(const Model& model, const Isometry3& T_base_sensor) {
  const Floor floor{0.02, 0.05};
  const SelfFilter filter(SelfFilter::Config{0.03}, {});
  RangeImage frame{model.width_rays(), model.height_rays(),
                   std::vector<float>(static_cast<std::size_t>(model.width_rays() * model.height_rays()), kNaNf)};
  const Eigen::RowVector3d b = T_base_sensor.linear().row(2);
  const double limit = floor.z + floor.margin;
  for (int v = 0; v < frame.height; ++v)
    for (int u = 0; u < frame.width; ++u) {
      const double g = b.dot(ray_point(model, u, v, 1.0));
      if (!(g < -1e-3)) continue;  // rays that do not reach the floor's margin plane
      float m = static_cast<float>((limit - T_base_sensor.translation().z()) / g);
      for (int k = (u + 3 * v) % 9 - 4; k != 0; k += k > 0 ? -1 : 1)
        m = std::nextafter(m, k > 0 ? std::numeric_limits<float>::infinity() : 0.0f);
      frame.value[static_cast<std::size_t>(v) * frame.width + u] = m;
    }
  const auto out = filter.apply({}, model, T_base_sensor, frame, floor);
  int checked = 0, on_floor = 0;
  for (int v = 0; v < frame.height; ++v)
    for (int u = 0; u < frame.width; ++u) {
      const std::size_t i = static_cast<std::size_t>(v) * frame.width + u;
      const float m = frame.value[i];
      if (std::isnan(m) || !(m >= model.range_min && m <= model.range_max)) continue;
      const double z = T_base_sensor.translation().z() + static_cast<double>(m) * b.dot(ray_point(model, u, v, 1.0));
      if (std::abs(z - limit) < 1e-12) continue;  // on the boundary in double: either label
      ++checked;
      on_floor += z < limit;
      EXPECT_EQ(out.label[i], z < limit ? RayLabel::floor : RayLabel::obstacle)
          << "ray " << u << "," << v << " value " << m << " height above the margin " << z - limit;
    }
  EXPECT_GT(checked, frame.width * frame.height / 4);
  EXPECT_GT(on_floor, checked / 4);
  EXPECT_LT(on_floor, 3 * checked / 4);
}

TEST(SelfFilter, FloorBoundaryDecidedInDouble) {
  Isometry3 T = Isometry3::Identity();
  T.linear() = Eigen::AngleAxisd(0.8 * std::numbers::pi, Vec3(1.0, 0.3, 0.0).normalized()).toRotationMatrix();
  T.translation() = Vec3(0.3, -0.2, 1.3);
  check_floor_boundary(DepthCamera::from_fov(160, 120, 57.0 * kDeg, 43.0 * kDeg, 0.3, 7.0), T);
  Isometry3 T_lidar = Isometry3::Identity();
  T_lidar.linear() = Eigen::AngleAxisd(0.5, Vec3(0.2, 1.0, 0.0).normalized()).toRotationMatrix();
  T_lidar.translation() = Vec3(0.0, 0.1, 0.9);
  check_floor_boundary(Lidar{-180.0 * kDeg, 1.0 * kDeg, 360, -15.0 * kDeg, 2.0 * kDeg, 16, 0.2, 10.0}, T_lidar);
  check_floor_boundary(LaserScanner{-135.0 * kDeg, 0.25 * kDeg, 1081, 0.05, 8.0}, T_lidar);
}

TEST(SelfFilter, FloorLabelling) {
  // A camera 1 m above the floor looking straight down; a robot box standing on the floor.
  Isometry3 T_base_cam = Isometry3::Identity();
  T_base_cam.linear() = Eigen::AngleAxisd(std::numbers::pi, Vec3::UnitX()).toRotationMatrix();  // z_cam = -z_B
  T_base_cam.translation() = Vec3(0, 0, 1.0);
  const auto camera = DepthCamera::from_fov(41, 41, 60.0 * kDeg, 60.0 * kDeg, 0.3, 7.0);  // centre pixel (20, 20)
  const std::vector<TriangleMesh> robot{test::box_mesh(Vec3(0.1, -0.1, 0.0), Vec3(0.3, 0.1, 0.5))};
  RangeImage frame{41, 41, std::vector<float>(41 * 41, 1.0f)};  // the floor everywhere
  const std::size_t centre = 20 * 41 + 20;
  frame.value[centre] = 0.97f;  // 3 cm above the floor, on the optical axis
  const std::size_t on_robot = 20 * 41 + 20 + static_cast<std::size_t>(std::lround(0.2 / 0.5 * camera.fx));
  frame.value[on_robot] = 0.5f;  // the box's top face
  frame.value[0] = 0.9f;         // 10 cm above the floor: obstacle
  const SelfFilter filter(SelfFilter::Config{0.03}, robot);
  const auto out = filter.apply(identity_poses(robot.size()), camera, T_base_cam, frame, Floor{0.0, 0.05});
  EXPECT_EQ(out.label[centre], RayLabel::floor);
  EXPECT_EQ(out.label[5 * 41 + 3], RayLabel::floor);
  EXPECT_EQ(out.label[on_robot], RayLabel::robot);
  EXPECT_EQ(out.label[0], RayLabel::obstacle);
  // Without a floor, the floor is an obstacle.
  EXPECT_EQ(filter.apply(identity_poses(robot.size()), camera, T_base_cam, frame).label[centre], RayLabel::obstacle);
  // Floor next to the robot (within the padding of its base) is robot: robot wins.
  const std::size_t beside = 20 * 41 + 20 + static_cast<std::size_t>(std::lround(0.09 / 1.0 * camera.fx));
  const double x_beside = camera.ray(static_cast<int>(beside - 20 * 41), 20).x();
  if (x_beside > 0.07 && x_beside < 0.1) {
    EXPECT_EQ(out.label[beside], RayLabel::robot);
  }
}

//! The reference path, ray by ray: every valid ray searched in every link's BVH (the same
//! triangles, the same arithmetic as the filter: the point m · ray in the sensor frame moved into
//! the link frame), robot iff some link has a triangle within the padding — by RayCaster::closest,
//! a search of its own (the filter's find_within_or_bound is not used); the other labels and the
//! values from the filter without links (pass 1 alone). The filter's fast paths (candidate tiles,
//! anchors, cleared balls) must give these labels bit for bit, and so must apply into a reused
//! output (of another frame, of another size). Returns (robot rays, non-robot rays within 3 cm
//! beyond the padding: those the cleared balls decide).
std::pair<int, int> check_against_reference(const std::vector<TriangleMesh>& meshes_link,
                                            const std::vector<Isometry3>& T_base_link, const DepthCamera& camera,
                                            const Isometry3& T_base_cam, const RangeImage& frame, double padding,
                                            const Floor& floor) {
  const SelfFilter filter(SelfFilter::Config{padding}, meshes_link);
  const auto out = filter.apply(T_base_link, camera, T_base_cam, frame, floor);
  // Into a reused output: first filled from a smaller frame of other values, then this frame.
  LabelledRays reused;
  const DepthCamera small = DepthCamera::from_fov(64, 48, 57.0 * kDeg, 43.0 * kDeg, 0.6, 7.0);
  filter.apply(T_base_link, small, T_base_cam, RangeImage{64, 48, std::vector<float>(64 * 48, 1.0f)}, floor, reused);
  filter.apply(T_base_link, camera, T_base_cam, frame, floor, reused);
  EXPECT_EQ(reused.range.width, out.range.width);
  EXPECT_EQ(reused.range.height, out.range.height);
  EXPECT_EQ(reused.label, out.label);
  EXPECT_TRUE(reused.range.value.size() == out.range.value.size() &&
              std::memcmp(reused.range.value.data(), out.range.value.data(), 4 * out.range.value.size()) == 0);
  const auto pass1 = SelfFilter(SelfFilter::Config{padding}, std::vector<TriangleMesh>(meshes_link.size()))
                         .apply(T_base_link, camera, T_base_cam, frame, floor);
  std::vector<render::RayCaster> bvh;
  std::vector<Isometry3> T_link_cam;
  for (std::size_t l = 0; l < meshes_link.size(); ++l) {
    bvh.emplace_back(std::vector<TriangleMesh>{meshes_link[l]});
    T_link_cam.push_back((T_base_cam.inverse() * T_base_link[l]).inverse());
  }
  int robot = 0, near = 0, mismatched = 0;
  for (int v = 0; v < frame.height; ++v)
    for (int u = 0; u < frame.width; ++u) {
      const std::size_t i = static_cast<std::size_t>(v) * frame.width + u;
      mismatched += std::bit_cast<uint32_t>(out.range.value[i]) != std::bit_cast<uint32_t>(pass1.range.value[i]);
      RayLabel expected = pass1.label[i];
      if (expected != RayLabel::none) {
        const Vec3 p_cam =
            static_cast<double>(frame.value[i]) * Vec3((u - camera.cx) / camera.fx, (v - camera.cy) / camera.fy, 1.0);
        bool within = false, beyond = false;
        for (std::size_t l = 0; l < bvh.size() && !within; ++l) {
          within = bvh[l].closest(T_link_cam[l] * p_cam, padding).has_value();
          beyond = beyond || bvh[l].closest(T_link_cam[l] * p_cam, padding + 0.03).has_value();
        }
        if (within) expected = RayLabel::robot;
        robot += within;
        near += beyond && !within;
      }
      if (out.label[i] != expected && ++mismatched <= 10)
        ADD_FAILURE() << "ray " << u << "," << v << " value " << frame.value[i] << ": label "
                      << static_cast<int>(out.label[i]) << ", the reference's " << static_cast<int>(expected);
    }
  EXPECT_EQ(mismatched, 0);
  return {robot, near};
}

//! Frames of a robot seen by a 640 × 480 camera, with people-sized obstacles (spheres) close to its
//! links, a floor and structured-light noise, at configurations q; each against the reference.
void check_robot_frames(const robot::RobotModel& model, const std::vector<Eigen::VectorXd>& qs,
                        const std::function<Isometry3(const robot::RobotState&)>& T_base_cam_of) {
  const auto camera = DepthCamera::from_fov(640, 480, 57.0 * kDeg, 43.0 * kDeg, 0.6, 7.0);
  const double padding = 0.05;
  const Floor floor{0.0, 0.05};
  std::vector<TriangleMesh> meshes_link;
  for (std::size_t l = 0; l < model.link_names().size(); ++l)
    meshes_link.push_back(model.collision_mesh(static_cast<int>(l)));
  std::mt19937 rng(13);
  std::normal_distribution<double> noise(0.0, 1.0);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  int robot = 0, near = 0;
  for (const auto& q : qs) {
    const robot::RobotState state = model.state(q);
    const Isometry3 T_base_cam = T_base_cam_of(state), T_cam_base = T_base_cam.inverse();
    std::vector<TriangleMesh> scene;
    for (std::size_t l = 0; l < meshes_link.size(); ++l) {
      if (meshes_link[l].vertices.rows() == 0) continue;
      const TriangleMesh m = transformed(meshes_link[l], T_cam_base * state.T_base_link[l]);
      const Vec3 lo = m.vertices.colwise().minCoeff().transpose(), hi = m.vertices.colwise().maxCoeff().transpose();
      if ((lo.array() <= 0.0).all() && (hi.array() >= 0.0).all()) continue;  // a mesh around the camera
      scene.push_back(m);
      // Hand-sized balls 0–10 cm in front of vertices of the link, on the camera's side.
      for (int k = 0; k < 3; ++k) {
        const Vec3 vertex =
            m.vertices.row(static_cast<Eigen::Index>(unit(rng) * static_cast<double>(m.vertices.rows() - 1)))
                .transpose();
        const double r = 0.03 + 0.04 * unit(rng);
        const Vec3 towards = (-vertex.normalized() + 0.5 * Vec3(unit(rng) - 0.5, unit(rng) - 0.5, 0.0)).normalized();
        scene.push_back(test::sphere_mesh(vertex + towards * (r + 0.1 * unit(rng)), r, 12, 24));
      }
    }
    scene.push_back(transformed(test::plane_mesh(0.0, 8.0), T_cam_base));
    RangeImage frame = render::render(camera, scene).range;
    for (auto& z : frame.value)
      if (!std::isnan(z)) z = static_cast<float>(z + 0.0029 * z * z * noise(rng));
    const auto [r, n] =
        check_against_reference(meshes_link, state.T_base_link, camera, T_base_cam, frame, padding, floor);
    robot += r;
    near += n;
  }
  EXPECT_GT(robot, 5000 * static_cast<int>(qs.size()));
  EXPECT_GT(near, 500 * static_cast<int>(qs.size()));  // the cleared balls have rays to decide
}

TEST(SelfFilter, BuiltInRobotFramesMatchTheReferenceBitForBit) {
  robot::RobotModelConfig config;
  config.urdf = std::filesystem::path(CLOSERANGE_DATA_DIR) / "robots" / "omni_lwr.urdf";
  const robot::RobotModel model(config);
  std::vector<Eigen::VectorXd> qs;
  const auto n = static_cast<Eigen::Index>(model.joint_names().size());
  for (int k = 0; k < 4; ++k) {
    Eigen::VectorXd q(n);
    for (Eigen::Index j = 0; j < n; ++j) q[j] = 0.8 * std::sin(0.9 * k + 0.7 * static_cast<double>(j));
    qs.push_back(q);
  }
  // The default setup's kinect_left (on its mast, looking at the arm).
  const Isometry3 T = Eigen::Translation3d(-0.55, 0.30, 1.90) * Eigen::AngleAxisd(-1.4010, Vec3::UnitZ()) *
                      Eigen::AngleAxisd(-2.1255, Vec3::UnitX());
  check_robot_frames(model, qs, [&](const robot::RobotState&) { return T; });
}

TEST(SelfFilter, TiagoFramesMatchTheReferenceBitForBit) {
  const char* erd = std::getenv("EXAMPLE_ROBOT_DATA_DIR");
  const std::filesystem::path urdf =
      erd ? std::filesystem::path(erd) / "robots" / "tiago_description" / "robots" / "tiago.urdf" : "";
  if (!erd || !std::filesystem::exists(urdf)) GTEST_SKIP() << "EXAMPLE_ROBOT_DATA_DIR does not name example-robot-data";
  robot::RobotModelConfig config;
  config.urdf = urdf;
  config.package_paths["example-robot-data"] = erd;
  const robot::RobotModel model(config);
  const auto& names = model.joint_names();
  std::vector<Eigen::VectorXd> qs;
  for (int k = 0; k < 2; ++k) {
    Eigen::VectorXd q = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(names.size()));
    for (std::size_t i = 0; i < names.size(); ++i) {  // the arm in front, the head looking at it
      const double s = std::sin(1.1 * k + 0.7 * static_cast<double>(i));
      const auto j = static_cast<Eigen::Index>(i);
      if (names[i] == "arm_1_joint") q[j] = 0.4 + 0.4 * s;
      if (names[i] == "arm_3_joint") q[j] = -1.5 + 0.5 * s;
      if (names[i] == "arm_4_joint") q[j] = 1.6 + 0.4 * s;
      if (names[i] == "head_2_joint") q[j] = -0.7;
      if (names[i].rfind("hand_", 0) == 0) q[j] = 0.5 + 0.5 * s;
    }
    qs.push_back(q);
  }
  const int head = model.link_index("xtion_optical_frame");
  ASSERT_GE(head, 0);
  check_robot_frames(model, qs,
                     [&](const robot::RobotState& s) { return s.T_base_link[static_cast<std::size_t>(head)]; });
  // And from 2.4 m in front at 0.9 m, looking back at it.
  Isometry3 T = Isometry3::Identity();
  T.linear().col(0) = Vec3::UnitY();
  T.linear().col(1) = -Vec3::UnitZ();
  T.linear().col(2) = -Vec3::UnitX();
  T.translation() = Vec3(2.4, 0.0, 0.9);
  check_robot_frames(model, qs, [&](const robot::RobotState&) { return T; });
}

TEST(SelfFilter, BadInputThrows) {
  EXPECT_THROW(SelfFilter(SelfFilter::Config{-0.01}, {}), std::invalid_argument);
  EXPECT_THROW(SelfFilter(SelfFilter::Config{std::nan("")}, {}), std::invalid_argument);
  TriangleMesh bad = test::box_mesh(Vec3::Zero(), Vec3::Ones());
  bad.faces(3, 1) = 100;
  try {
    SelfFilter(SelfFilter::Config{0.03}, {TriangleMesh{}, bad});
    ADD_FAILURE() << "no throw";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("link 1"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("face 3"), std::string::npos) << e.what();
  }
  const SelfFilter filter(SelfFilter::Config{0.03}, {TriangleMesh{}});
  const auto camera = DepthCamera::from_fov(8, 6, 1.0, 1.0, 0.5, 5.0);
  EXPECT_THROW(
      filter.apply(identity_poses(1), camera, Isometry3::Identity(), RangeImage{8, 5, std::vector<float>(40, 1.0f)}),
      std::invalid_argument);
  EXPECT_THROW(
      filter.apply(identity_poses(2), camera, Isometry3::Identity(), RangeImage{8, 6, std::vector<float>(48, 1.0f)}),
      std::invalid_argument);
  // No robot geometry: every valid ray is obstacle.
  const auto out =
      filter.apply(identity_poses(1), camera, Isometry3::Identity(), RangeImage{8, 6, std::vector<float>(48, 1.0f)});
  for (auto label : out.label) EXPECT_EQ(label, RayLabel::obstacle);
}

}  // namespace
}  // namespace closerange::filter
