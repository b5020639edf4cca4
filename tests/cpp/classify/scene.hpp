#pragma once
//! Test support: range images ray cast from simple primitives (boxes, spheres), labelled per primitive.
#include <closerange/classify/sensor_sets.hpp>

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <variant>
#include <vector>

namespace closerange::classify::testing {

struct Primitive {
  enum class Shape { box, sphere } shape = Shape::box;
  Box box;  //!< for boxes, in B
  Vec3 centre = Vec3::Zero();
  double radius = 0.0;  //!< for spheres
  filter::RayLabel label = filter::RayLabel::obstacle;
};

//! First t ≥ 0 where origin + t·dir enters the primitive (inf when it misses).
inline double hit(const Primitive& p, const Vec3& origin, const Vec3& dir) {
  constexpr double kInf = std::numeric_limits<double>::infinity();
  if (p.shape == Primitive::Shape::sphere) {
    const Vec3 oc = origin - p.centre;
    const double a = dir.squaredNorm(), b = oc.dot(dir), c = oc.squaredNorm() - p.radius * p.radius;
    const double disc = b * b - a * c;
    if (disc < 0) return kInf;
    const double t = (-b - std::sqrt(disc)) / a;
    if (t >= 0) return t;
    return c <= 0 ? 0.0 : kInf;
  }
  double t0 = 0.0, t1 = kInf;
  for (int k = 0; k < 3; ++k) {
    if (dir[k] == 0.0) {
      if (origin[k] < p.box.min[k] || origin[k] > p.box.max[k]) return kInf;
      continue;
    }
    double ta = (p.box.min[k] - origin[k]) / dir[k], tb = (p.box.max[k] - origin[k]) / dir[k];
    if (ta > tb) std::swap(ta, tb);
    t0 = std::max(t0, ta), t1 = std::min(t1, tb);
    if (t0 > t1) return kInf;
  }
  return t0;
}

//! Ray casts `scene` for every ray of the sensor; values beyond range max (or no hit) are NaN, label none.
inline filter::LabelledRays render(const sensor::Sensor& sensor, const Isometry3& T_base_sensor,
                                   const std::vector<Primitive>& scene) {
  const int w = std::visit([](const auto& m) { return m.width_rays(); }, sensor.model);
  const int h = std::visit([](const auto& m) { return m.height_rays(); }, sensor.model);
  const double rmin = sensor::range_min(sensor.model), rmax = sensor::range_max(sensor.model);
  filter::LabelledRays rays;
  rays.range.width = w, rays.range.height = h;
  rays.range.value.assign(std::size_t(w) * h, std::numeric_limits<float>::quiet_NaN());
  rays.label.assign(std::size_t(w) * h, filter::RayLabel::none);
  for (int v = 0; v < h; ++v)
    for (int u = 0; u < w; ++u) {
      const Vec3 dir = T_base_sensor.linear() * std::visit([&](const auto& m) { return m.ray(u, v); }, sensor.model);
      double best = std::numeric_limits<double>::infinity();
      filter::RayLabel label = filter::RayLabel::none;
      for (const Primitive& p : scene) {
        const double t = hit(p, T_base_sensor.translation(), dir);
        if (t < best) best = t, label = p.label;
      }
      if (best <= rmax) {
        rays.range.value[std::size_t(v) * w + u] = static_cast<float>(std::max(best, rmin));
        rays.label[std::size_t(v) * w + u] = label;
      }
    }
  return rays;
}

//! Optical frame at `position` looking along +x of B (x right = −y of B, y down = −z of B), optionally yawed.
inline Isometry3 camera_looking_along_x(const Vec3& position) {
  Isometry3 T = Isometry3::Identity();
  Eigen::Matrix3d R;
  R.col(0) = Vec3(0, -1, 0), R.col(1) = Vec3(0, 0, -1), R.col(2) = Vec3(1, 0, 0);
  T.linear() = R;
  T.translation() = position;
  return T;
}

inline sensor::Sensor make_camera(int width, int height,
                                  sensor::InvalidPolicy invalid = sensor::InvalidPolicy::unknown) {
  sensor::Sensor s;
  s.name = "camera";
  s.model = sensor::DepthCamera::from_fov(width, height, 57.0 * M_PI / 180.0, 43.0 * M_PI / 180.0, 0.6, 7.0);
  s.invalid = invalid;
  s.noise = sensor::NoiseModel{0.0, 0.0, 0.0, 3.0};
  return s;
}

inline sensor::Sensor make_laser(sensor::InvalidPolicy invalid = sensor::InvalidPolicy::free) {
  sensor::Sensor s;
  s.name = "laser";
  sensor::LaserScanner laser;
  laser.angle_min = -135.0 * M_PI / 180.0;
  laser.angle_increment = 0.5 * M_PI / 180.0;
  laser.count = 541;
  laser.range_min = 0.05, laser.range_max = 8.0;
  s.model = laser;
  s.invalid = invalid;
  s.noise = sensor::NoiseModel{0.01, 0.0, 0.0, 3.0};
  return s;
}

inline sensor::Sensor make_lidar(sensor::InvalidPolicy invalid = sensor::InvalidPolicy::free) {
  sensor::Sensor s;
  s.name = "lidar";
  sensor::Lidar lidar;
  lidar.azimuth_min = -M_PI, lidar.azimuth_increment = 2.0 * M_PI / 180.0, lidar.azimuth_count = 180;
  lidar.elevation_min = -15.0 * M_PI / 180.0, lidar.elevation_increment = 2.0 * M_PI / 180.0;
  lidar.elevation_count = 16;
  lidar.range_min = 0.2, lidar.range_max = 10.0;
  s.model = lidar;
  s.invalid = invalid;
  s.noise = sensor::NoiseModel{0.01, 0.0, 0.0, 3.0};
  return s;
}

//! The lattice of the lidar tests' trial `trial` (0–11): 0.1 m over 4 × 4 × 3 m for the first 8, then 0.05 m
//! over 3 × 3 × 2 m.
inline Lattice lidar_trial_lattice(int trial) {
  return trial < 8 ? Lattice(0.1, Box{Vec3(-2.0, -2.0, -1.5), Vec3(2.0, 2.0, 1.5)})
                   : Lattice(0.05, Box{Vec3(-1.5, -1.5, -1.0), Vec3(1.5, 1.5, 1.0)});
}

//! The lidar of the lidar tests' trial `trial`: make_lidar's with the invalid policies in turn, every fourth
//! without noise margin, a 1° grid (VLP-16 class) or part of a turn (footprints clamped at both ends) with rows
//! to ±21°.
inline sensor::Sensor lidar_trial_sensor(int trial) {
  const sensor::InvalidPolicy policies[] = {sensor::InvalidPolicy::unknown, sensor::InvalidPolicy::free,
                                            sensor::InvalidPolicy::obstacle};
  sensor::Sensor s = make_lidar(policies[trial % 3]);
  if (trial % 4 == 1) s.noise = sensor::NoiseModel{0.0, 0.0, 0.0, 3.0};
  auto& lidar = std::get<sensor::Lidar>(s.model);
  if (trial % 4 == 3) {
    lidar.azimuth_increment = M_PI / 180.0, lidar.azimuth_count = 360;
  } else if (trial % 4 == 2) {
    lidar.azimuth_min = -2.0, lidar.azimuth_increment = M_PI / 180.0, lidar.azimuth_count = 200;
    lidar.elevation_min = -21.0 * M_PI / 180.0, lidar.elevation_increment = 3.0 * M_PI / 180.0;
  }
  return s;
}

//! Members of `a` that are not in `b`.
inline std::size_t count_not_in(const VoxelMask& a, const VoxelMask& b) {
  std::size_t n = 0;
  for (std::size_t i = 0; i < a.size(); ++i) n += a[i] && !b[i];
  return n;
}

//! 3 to 7 random boxes in the middle of a test box: obstacles (60 %), robot (25 %) and floor (15 %).
inline std::vector<Primitive> random_box_scene(std::mt19937& rng) {
  std::uniform_real_distribution<double> pos(-1.5, 1.5), size(0.1, 0.6), unit(0.0, 1.0);
  std::vector<Primitive> scene;
  const int n = 3 + static_cast<int>(rng() % 5);
  for (int i = 0; i < n; ++i) {
    Primitive p;
    const double l = unit(rng);
    p.label = l < 0.6 ? filter::RayLabel::obstacle : l < 0.85 ? filter::RayLabel::robot : filter::RayLabel::floor;
    const Vec3 lo(pos(rng), pos(rng), pos(rng));
    p.box = Box{lo, lo + Vec3(size(rng), size(rng), size(rng))};
    scene.push_back(p);
  }
  return scene;
}

}  // namespace closerange::classify::testing
