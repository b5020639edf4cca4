#include <closerange/classify/projection.hpp>
#include <closerange/classify/ray_traversal.hpp>
#include <closerange/classify/sensor_sets.hpp>

#include "ray_span.hpp"

#include <algorithm>
#include <array>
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
  if (sensor::beams_wrap(sensor.model))
    fail("angle: beams wrap onto each other (they must span less than a full turn)");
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
  validate_restriction(lattice, sensor, config);
}

void validate_restriction(const Lattice& lattice, const sensor::Sensor& sensor, const Config& config) {
  auto fail = [&](const std::string& what) { throw std::invalid_argument("sensor '" + sensor.name + "': " + what); };
  if (!config.restrict_to.empty() && config.restrict_to.size() != lattice.size()) {
    fail("restrict_to: size differs from the lattice");
  }
  if (config.restrict_bits != nullptr) {
    if (config.restrict_bits->size() != lattice.size()) fail("restrict_bits: size differs from the lattice");
    if (!config.restrict_to.empty()) fail("restrict_bits: restrict_to is given too");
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

ObstaclePoints obstacle_points(const sensor::Sensor& sensor, const filter::LabelledRays& rays) {
  const double rmin = sensor::range_min(sensor.model), rmax = sensor::range_max(sensor.model);
  const int width = rays.range.width, height = rays.range.height;
  const auto* label = reinterpret_cast<const uint8_t*>(rays.label.data());
  const float* value = rays.range.value.data();
  constexpr auto kObstacle = static_cast<uint8_t>(filter::RayLabel::obstacle);
  std::size_t candidates = 0;
  for (std::size_t i = 0; i < rays.label.size(); ++i) candidates += label[i] == kObstacle;
  ObstaclePoints points;
  points.ray.resize(candidates);
  points.value.resize(candidates);
  points.row_begin.resize(static_cast<std::size_t>(height) + 1);
  // Branch-free compaction: every candidate is written, kept when it is a point.
  uint32_t kept = 0;
  for (int v = 0; v < height; ++v) {
    points.row_begin[static_cast<std::size_t>(v)] = kept;
    const std::size_t row = static_cast<std::size_t>(v) * width;
    for (int u = 0; u < width; ++u) {
      const std::size_t i = row + static_cast<std::size_t>(u);
      if (label[i] != kObstacle) continue;
      // ray_span's obstacle point, inlined: a finite return within range_max, moved up to range_min.
      const float raw = value[i];
      points.ray[kept] = static_cast<uint32_t>(i);
      points.value[kept] = std::max<double>(raw, rmin);
      kept += std::isfinite(raw) && raw <= rmax ? 1 : 0;
    }
  }
  points.row_begin[static_cast<std::size_t>(height)] = kept;
  points.ray.resize(kept);
  points.value.resize(kept);
  return points;
}

namespace {

//! A camera's points of row v, [begin, end) of `ray`/`value`, binned into `cells`: the arithmetic of
//! `T_base_sensor * (m * Vec3(ray_x[u], ray_y, 1.0))` and Lattice::cell_of spelled out (the same operations in the
//! same order, so bit for bit the same cells), in chunks whose arithmetic vectorises.
CLOSERANGE_SIMD_CLONES
void bin_camera_row(const Eigen::Matrix<double, 3, 4>& M, double inv_resolution, const Vec3i& first, const Vec3i& dims,
                    double cut, const double* ray_x, double ray_y, uint32_t row, const uint32_t* ray,
                    const double* value, uint32_t begin, uint32_t end, std::vector<std::size_t>& cells) {
  constexpr uint32_t kChunk = 256;
  alignas(32) std::array<double, kChunk> rx;
  alignas(32) std::array<int32_t, kChunk> cx, cy, cz;
  alignas(32) std::array<uint32_t, kChunk> in_box_at, linear_at;
  std::array<std::size_t, kChunk> index;
  const double m00 = M(0, 0), m01 = M(0, 1), m02 = M(0, 2), m03 = M(0, 3), m10 = M(1, 0), m11 = M(1, 1), m12 = M(1, 2),
               m13 = M(1, 3), m20 = M(2, 0), m21 = M(2, 1), m22 = M(2, 2), m23 = M(2, 3);
  const int32_t fx = first.x(), fy = first.y(), fz = first.z();
  for (uint32_t b = begin; b < end; b += kChunk) {
    const std::size_t len = std::min(kChunk, end - b);
    const uint32_t* __restrict rays = ray + b;  // this row's points: ray − row is the column
    for (std::size_t j = 0; j < len; ++j) rx[j] = ray_x[rays[j] - row];
    const double* __restrict m = value + b;
    double* __restrict rxp = rx.data();
    int32_t* __restrict cxp = cx.data();
    int32_t* __restrict cyp = cy.data();
    int32_t* __restrict czp = cz.data();
    uint32_t* __restrict in_box = in_box_at.data();
    uint32_t* __restrict linear = linear_at.data();
    for (std::size_t j = 0; j < len; ++j) {
      const double px = m[j] * rxp[j], py = m[j] * ray_y, pz = m[j] * 1.0;
      const double x = m00 * px + m01 * py + m02 * pz + m03;
      const double y = m10 * px + m11 * py + m12 * pz + m13;
      const double z = m20 * px + m21 * py + m22 * pz + m23;
      cxp[j] = static_cast<int32_t>(std::floor(x * inv_resolution)) - fx;
      cyp[j] = static_cast<int32_t>(std::floor(y * inv_resolution)) - fy;
      czp[j] = static_cast<int32_t>(std::floor(z * inv_resolution)) - fz;
    }
    // The cut: a value above it is surely outside the box; then Lattice::contains and Lattice::index. Written
    // branch-free into the chunk's buffer (every point written, kept when inside), then appended.
    const auto nx = static_cast<uint32_t>(dims.x()), ny = static_cast<uint32_t>(dims.y()),
               nz = static_cast<uint32_t>(dims.z());
    std::size_t kept = 0;
    if (std::size_t(nx) * ny * nz <= std::size_t{0xFFFFFFFF}) {
      // Lattices of up to 2^32 cells (all in practice): the tests and the index in 32 bits, in a pass that
      // vectorises (an outside point's wrapped index is not kept), then the compaction alone.
      for (std::size_t j = 0; j < len; ++j) {
        const auto ux = static_cast<uint32_t>(cxp[j]), uy = static_cast<uint32_t>(cyp[j]),
                   uz = static_cast<uint32_t>(czp[j]);
        in_box[j] = static_cast<uint32_t>(!(m[j] > cut) & (ux < nx) & (uy < ny) & (uz < nz));
        linear[j] = (uz * ny + uy) * nx + ux;
      }
      for (std::size_t j = 0; j < len; ++j) {
        index[kept] = linear[j];
        kept += in_box[j];
      }
      cells.insert(cells.end(), index.begin(), index.begin() + static_cast<std::ptrdiff_t>(kept));
      continue;
    }
    for (std::size_t j = 0; j < len; ++j) {
      // (unsigned comparisons: a negative coordinate wraps above every dimension)
      const auto ux = static_cast<uint32_t>(cx[j]), uy = static_cast<uint32_t>(cy[j]),
                 uz = static_cast<uint32_t>(cz[j]);
      const bool inside = !(m[j] > cut) & (ux < nx) & (uy < ny) & (uz < nz);
      index[kept] = (static_cast<std::size_t>(uz) * ny + uy) * nx + ux;
      kept += inside ? 1 : 0;
    }
    cells.insert(cells.end(), index.begin(), index.begin() + static_cast<std::ptrdiff_t>(kept));
  }
}

}  // namespace

std::vector<std::size_t> bin_points(const Lattice& lattice, const sensor::Sensor& sensor,
                                    const Isometry3& T_base_sensor, int width, std::span<const uint32_t> ray,
                                    std::span<const double> value, std::span<const uint32_t> row_begin) {
  const Box box = lattice.bounds();
  const double cut = max_corner_distance(T_base_sensor.translation(), box);
  const double inv_resolution = 1.0 / lattice.resolution();
  const auto* camera = std::get_if<sensor::DepthCamera>(&sensor.model);
  std::vector<std::size_t> cells;
  cells.reserve(ray.size());
  const Vec3i first = lattice.min_cell();
  const Vec3i& dims = lattice.dims();
  const int rows = static_cast<int>(row_begin.size()) - 1;
  if (camera) {
    // A camera's ray components per column and row, as DepthCamera::ray computes them (same values).
    std::vector<double> ray_x(static_cast<std::size_t>(camera->width));
    for (int u = 0; u < camera->width; ++u) ray_x[static_cast<std::size_t>(u)] = (u - camera->cx) / camera->fx;
    const Eigen::Matrix<double, 3, 4> M = T_base_sensor.matrix().topRows<3>();
    for (int v = 0; v < rows; ++v) {
      const auto r = static_cast<std::size_t>(v);
      if (row_begin[r] == row_begin[r + 1]) continue;
      bin_camera_row(M, inv_resolution, first, dims, cut, ray_x.data(), (v - camera->cy) / camera->fy,
                     static_cast<uint32_t>(r * static_cast<std::size_t>(width)), ray.data(), value.data(), row_begin[r],
                     row_begin[r + 1], cells);
    }
    return cells;
  }
  for (int v = 0; v < rows; ++v) {
    const std::size_t row = static_cast<std::size_t>(v) * width;
    for (uint32_t k = row_begin[static_cast<std::size_t>(v)]; k < row_begin[static_cast<std::size_t>(v) + 1]; ++k) {
      const double m = value[k];
      if (m > cut) continue;  // a value above the cut is surely outside the box
      const Vec3 p_base = T_base_sensor * (m * ray_direction(sensor.model, static_cast<int>(ray[k] - row), v));
      const Vec3i cell((p_base * inv_resolution).array().floor().cast<int>());  // Lattice::cell_of, inlined
      if (!lattice.contains(cell)) continue;
      cells.push_back(lattice.index(cell));
    }
  }
  return cells;
}

std::vector<std::size_t> obstacle_cells(const Lattice& lattice, const sensor::Sensor& sensor,
                                        const Isometry3& T_base_sensor, const filter::LabelledRays& rays) {
  const ObstaclePoints points = obstacle_points(sensor, rays);
  return bin_points(lattice, sensor, T_base_sensor, rays.range.width, points.ray, points.value, points.row_begin);
}

void bin_obstacle_points(const Lattice& lattice, const sensor::Sensor& sensor, const Isometry3& T_base_sensor,
                         const filter::LabelledRays& rays, std::span<const uint8_t> restrict_to, VoxelMask& P) {
  for (const std::size_t index : obstacle_cells(lattice, sensor, T_base_sensor, rays)) {
    if (restrict_to.empty() || restrict_to[index]) P[index] = 1;
  }
}

void apply_restriction(const Config& config, SensorSets& sets) {
  if (config.restrict_bits != nullptr) {
    for (VoxelMask* mask : {&sets.P, &sets.O, &sets.R, &sets.U, &sets.F, &sets.V}) {
      for (std::size_t i = 0; i < mask->size(); ++i) (*mask)[i] = (*mask)[i] && config.restrict_bits->test(i);
    }
  }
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
