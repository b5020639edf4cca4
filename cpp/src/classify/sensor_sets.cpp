#include <closerange/classify/projection.hpp>
#include <closerange/classify/ray_traversal.hpp>
#include <closerange/classify/sensor_sets.hpp>

#include "ray_span.hpp"

#include <algorithm>
#include <sstream>
#include <stdexcept>

namespace closerange::classify {
namespace detail {

void validate(const Lattice& lattice, const sensor::Sensor& sensor, const Isometry3& T_base_sensor,
              const filter::LabelledRays& rays, const Config& config) {
  const int width = std::visit([](const auto& m) { return m.width_rays(); }, sensor.model);
  const int height = std::visit([](const auto& m) { return m.height_rays(); }, sensor.model);
  auto fail = [&](const std::string& what) { throw std::invalid_argument("sensor '" + sensor.name + "': " + what); };
  if (width <= 0 || height <= 0) fail("model: ray grid is empty");
  const double rmin = sensor::range_min(sensor.model), rmax = sensor::range_max(sensor.model);
  if (!(rmin > 0.0) || !(rmax > rmin) || !std::isfinite(rmax)) fail("range: need 0 < min < max");
  if (const auto* camera = std::get_if<sensor::DepthCamera>(&sensor.model)) {
    if (!(camera->fx > 0.0) || !(camera->fy > 0.0)) fail("intrinsics: fx and fy must be positive");
  } else if (const auto* laser = std::get_if<sensor::LaserScanner>(&sensor.model)) {
    if (!(laser->angle_increment > 0.0)) fail("angle.increment: must be positive");
  } else if (const auto* lidar = std::get_if<sensor::Lidar>(&sensor.model)) {
    if (!(lidar->azimuth_increment > 0.0)) fail("angle.increment: must be positive");
    if (!(lidar->elevation_increment > 0.0)) fail("elevation.increment: must be positive");
  }
  if (rays.range.width != width || rays.range.height != height) {
    std::ostringstream msg;
    msg << "range image is " << rays.range.width << "x" << rays.range.height << ", the model has " << width << "x"
        << height << " rays";
    fail(msg.str());
  }
  const std::size_t n = static_cast<std::size_t>(width) * height;
  if (rays.range.value.size() != n) fail("range.value: size differs from width x height");
  if (rays.label.size() != n) fail("label: size differs from the range image");
  if (!T_base_sensor.matrix().allFinite()) fail("T_base_sensor: not finite");
  if (!config.restrict_to.empty() && config.restrict_to.size() != lattice.size()) {
    fail("restrict_to: size differs from the lattice");
  }
}

bool clip_to_box(const Vec3& origin, const Vec3& dir, const Box& box, double& t0, double& t1) {
  t0 = 0.0;
  t1 = std::numeric_limits<double>::infinity();
  for (int a = 0; a < 3; ++a) {
    if (dir[a] == 0.0) {
      if (origin[a] < box.min[a] || origin[a] > box.max[a]) return false;
      continue;
    }
    double ta = (box.min[a] - origin[a]) / dir[a];
    double tb = (box.max[a] - origin[a]) / dir[a];
    if (ta > tb) std::swap(ta, tb);
    t0 = std::max(t0, ta);
    t1 = std::min(t1, tb);
    if (t0 > t1) return false;
  }
  return true;
}

double max_corner_distance(const Vec3& p, const Box& box) {
  Vec3 far;
  for (int a = 0; a < 3; ++a) far[a] = std::max(std::abs(p[a] - box.min[a]), std::abs(p[a] - box.max[a]));
  return far.norm();
}

std::vector<std::size_t> obstacle_cells(const Lattice& lattice, const sensor::Sensor& sensor,
                                        const Isometry3& T_base_sensor, const filter::LabelledRays& rays) {
  const double rmin = sensor::range_min(sensor.model), rmax = sensor::range_max(sensor.model);
  const Box box = lattice.bounds();
  const double cut = max_corner_distance(T_base_sensor.translation(), box);
  const int width = rays.range.width;
  const double inv_resolution = 1.0 / lattice.resolution();
  const auto* camera = std::get_if<sensor::DepthCamera>(&sensor.model);
  std::vector<std::size_t> cells;
  // A camera's ray components per column and row, as DepthCamera::ray computes them (same values).
  std::vector<double> ray_x, ray_y;
  if (camera) {
    for (int u = 0; u < camera->width; ++u) ray_x.push_back((u - camera->cx) / camera->fx);
    for (int v = 0; v < camera->height; ++v) ray_y.push_back((v - camera->cy) / camera->fy);
  }
  const std::size_t count = rays.label.size();
  for (std::size_t i = 0; i < count; ++i) {
    if (rays.label[i] != filter::RayLabel::obstacle) continue;
    // ray_span's obstacle point, inlined: a finite return within range_max, moved up to range_min.
    const float raw = rays.range.value[i];
    if (!(std::isfinite(raw) && raw <= rmax)) continue;
    const double value = std::max<double>(raw, rmin);
    if (value > cut) continue;  // a value above the cut is surely outside the box
    const int u = static_cast<int>(i % width), v = static_cast<int>(i / width);
    const Vec3 ray = camera ? Vec3(ray_x[u], ray_y[v], 1.0) : ray_direction(sensor.model, u, v);
    const Vec3 p_base = T_base_sensor * (value * ray);
    const Vec3i cell((p_base * inv_resolution).array().floor().cast<int>());  // Lattice::cell_of, inlined
    if (!lattice.contains(cell)) continue;
    cells.push_back(lattice.index(cell));
  }
  return cells;
}

void bin_obstacle_points(const Lattice& lattice, const sensor::Sensor& sensor, const Isometry3& T_base_sensor,
                         const filter::LabelledRays& rays, std::span<const uint8_t> restrict_to, VoxelMask& P) {
  for (const std::size_t index : obstacle_cells(lattice, sensor, T_base_sensor, rays)) {
    if (restrict_to.empty() || restrict_to[index]) P[index] = 1;
  }
}

void apply_restriction(const Config& config, SensorSets& sets) {
  if (config.restrict_to.empty()) return;
  for (VoxelMask* mask : {&sets.P, &sets.O, &sets.R, &sets.U, &sets.F, &sets.V}) {
    for (std::size_t i = 0; i < mask->size(); ++i) (*mask)[i] = (*mask)[i] && config.restrict_to[i];
  }
}

}  // namespace detail

SensorSets compute_sensor_sets(const Lattice& lattice, const sensor::Sensor& sensor, const Isometry3& T_base_sensor,
                               const filter::LabelledRays& rays, const Config& config) {
  return config.method == Method::traversal ? classify_traversal(lattice, sensor, T_base_sensor, rays, config)
                                            : classify_projection(lattice, sensor, T_base_sensor, rays, config);
}

}  // namespace closerange::classify
