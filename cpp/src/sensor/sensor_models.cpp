#include <closerange/sensor/sensor.hpp>

#include <cmath>
#include <numbers>

namespace closerange::sensor {
namespace {

//! Wraps an angle difference into [-π, π).
double wrap_angle(double a) {
  a = std::fmod(a + std::numbers::pi, 2.0 * std::numbers::pi);
  if (a < 0) a += 2.0 * std::numbers::pi;
  return a - std::numbers::pi;
}

}  // namespace

DepthCamera DepthCamera::from_fov(int width, int height, double horizontal, double vertical, double range_min,
                                  double range_max) {
  DepthCamera camera;
  camera.width = width;
  camera.height = height;
  camera.fx = (width / 2.0) / std::tan(horizontal / 2.0);
  camera.fy = (height / 2.0) / std::tan(vertical / 2.0);
  camera.cx = (width - 1) / 2.0;
  camera.cy = (height - 1) / 2.0;
  camera.range_min = range_min;
  camera.range_max = range_max;
  return camera;
}

Vec3 DepthCamera::ray(int u, int v) const { return Vec3((u - cx) / fx, (v - cy) / fy, 1.0); }

std::optional<Projection> DepthCamera::project(const Vec3& p_sensor) const {
  if (!(p_sensor.z() > 0.0)) return std::nullopt;
  return Projection{fx * p_sensor.x() / p_sensor.z() + cx, fy * p_sensor.y() / p_sensor.z() + cy, p_sensor.z()};
}

Vec3 LaserScanner::ray(int u, int /*v*/) const {
  const double a = angle_min + u * angle_increment;
  return Vec3(std::cos(a), std::sin(a), 0.0);
}

std::optional<Projection> LaserScanner::project(const Vec3& p_sensor) const {
  const double rho = std::hypot(p_sensor.x(), p_sensor.y());
  const double distance = p_sensor.norm();
  if (!(distance > 0.0)) return std::nullopt;
  const double azimuth = std::atan2(p_sensor.y(), p_sensor.x());
  const double elevation = std::atan2(p_sensor.z(), rho);
  return Projection{(azimuth - angle_min) / angle_increment, elevation / angle_increment, distance};
}

Vec3 Lidar::ray(int u, int v) const {
  const double a = azimuth_min + u * azimuth_increment;
  const double e = elevation_min + v * elevation_increment;
  return Vec3(std::cos(e) * std::cos(a), std::cos(e) * std::sin(a), std::sin(e));
}

std::optional<Projection> Lidar::project(const Vec3& p_sensor) const {
  const double rho = std::hypot(p_sensor.x(), p_sensor.y());
  const double distance = p_sensor.norm();
  if (!(distance > 0.0)) return std::nullopt;
  const double azimuth = std::atan2(p_sensor.y(), p_sensor.x());
  const double elevation = std::atan2(p_sensor.z(), rho);
  // Azimuth column relative to azimuth_min, wrapped so that a full turn stays contiguous.
  double da = azimuth - azimuth_min;
  da = wrap_angle(da - std::numbers::pi) + std::numbers::pi;  // [0, 2π)
  return Projection{da / azimuth_increment, (elevation - elevation_min) / elevation_increment, distance};
}

double range_min(const SensorModel& model) {
  return std::visit([](const auto& m) { return m.range_min; }, model);
}

double range_max(const SensorModel& model) {
  return std::visit([](const auto& m) { return m.range_max; }, model);
}

bool beams_wrap(const SensorModel& model) {
  auto wraps = [](double increment, int count) {
    return count > 1 && !((count - 1) * increment < 2.0 * std::numbers::pi);
  };
  if (const auto* laser = std::get_if<LaserScanner>(&model)) return wraps(laser->angle_increment, laser->count);
  if (const auto* lidar = std::get_if<Lidar>(&model)) return wraps(lidar->azimuth_increment, lidar->azimuth_count);
  return false;
}

}  // namespace closerange::sensor
