#include <closerange/filter/self_filter.hpp>
#include <closerange/render/render.hpp>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <stdexcept>
#include <string>
#include <type_traits>

namespace closerange::filter {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kTwoPi = 2.0 * std::numbers::pi;
constexpr double kGridTolerance = 1e-6;  // px or beams: slack when mapping a footprint to ray indices
constexpr double kBoxSlack = 1e-9;        // m: added to the inflated boxes against rounding
constexpr double kShortcutSlack = 1e-5;   // m: the rendered-hit shortcut (float depth) keeps this margin

//! Conservative virtual range image of the padded robot: per tile, [near, far] of every value a
//! measurement within the padding can take there. Tiles are tile × tile rays.
struct CandidateGrid {
  int width = 0, height = 0, tile = 1, tiles_u = 0, tiles_v = 0;
  std::vector<double> near, far;

  CandidateGrid(int w, int h, int t) : width(w), height(h), tile(t) {
    tiles_u = (w + t - 1) / t;
    tiles_v = (h + t - 1) / t;
    near.assign(static_cast<std::size_t>(tiles_u) * tiles_v, kInf);
    far.assign(near.size(), -kInf);
  }
  //! Ray columns [u0, u1] × rows [v0, v1] (inclusive) may hold values in [lo, hi].
  void stamp(int u0, int u1, int v0, int v1, double lo, double hi) {
    for (int tv = v0 / tile; tv <= v1 / tile; ++tv)
      for (int tu = u0 / tile; tu <= u1 / tile; ++tu) {
        const std::size_t i = static_cast<std::size_t>(tv) * tiles_u + tu;
        near[i] = std::min(near[i], lo);
        far[i] = std::max(far[i], hi);
      }
  }
  bool contains(int u, int v, double value) const {
    const std::size_t i = static_cast<std::size_t>(v / tile) * tiles_u + u / tile;
    return value >= near[i] && value <= far[i];
  }
};

int floor_index(double x) { return static_cast<int>(std::floor(std::clamp(x, -1e9, 1e9))); }
int ceil_index(double x) { return static_cast<int>(std::ceil(std::clamp(x, -1e9, 1e9))); }

//! Footprint of a box (sensor frame) on a camera: pixel rectangle and z-depth interval, for points
//! of the box with z >= z_clip (every valid measurement has z >= z_clip). Returns the pixel area
//! (0 when nothing to stamp) and stamps when `stamp` is set.
double camera_footprint(const sensor::DepthCamera& camera, const Vec3& lo, const Vec3& hi, double z_clip,
                        CandidateGrid* grid) {
  if (hi.z() < z_clip) return 0.0;
  const double z0 = std::max(lo.z(), z_clip), z1 = hi.z();
  double umin = kInf, umax = -kInf, vmin = kInf, vmax = -kInf;
  for (double z : {z0, z1})
    for (double x : {lo.x(), hi.x()})
      for (double y : {lo.y(), hi.y()}) {
        // u is linear-fractional in the point: its extremes over the box are at corners.
        const double u = camera.fx * x / z + camera.cx, v = camera.fy * y / z + camera.cy;
        umin = std::min(umin, u);
        umax = std::max(umax, u);
        vmin = std::min(vmin, v);
        vmax = std::max(vmax, v);
      }
  const int u0 = std::max(0, ceil_index(umin - kGridTolerance));
  const int u1 = std::min(camera.width - 1, floor_index(umax + kGridTolerance));
  const int v0 = std::max(0, ceil_index(vmin - kGridTolerance));
  const int v1 = std::min(camera.height - 1, floor_index(vmax + kGridTolerance));
  if (u0 > u1 || v0 > v1) return 0.0;
  if (grid) grid->stamp(u0, u1, v0, v1, z0, z1);
  return static_cast<double>(u1 - u0 + 1) * (v1 - v0 + 1);
}

//! Azimuth interval [a_lo, a_hi] of a box about the z axis; false when it spans the full turn.
bool azimuth_interval(const Vec3& lo, const Vec3& hi, double& a_lo, double& a_hi) {
  if (lo.x() <= 0.0 && hi.x() >= 0.0 && lo.y() <= 0.0 && hi.y() >= 0.0) return false;
  const double centre = std::atan2(0.5 * (lo.y() + hi.y()), 0.5 * (lo.x() + hi.x()));
  double dmin = kInf, dmax = -kInf;
  for (double x : {lo.x(), hi.x()})
    for (double y : {lo.y(), hi.y()}) {
      double d = std::atan2(y, x) - centre;
      d = std::remainder(d, kTwoPi);  // (−π, π]: the rectangle, off the origin, spans less than π
      dmin = std::min(dmin, d);
      dmax = std::max(dmax, d);
    }
  a_lo = centre + dmin;
  a_hi = centre + dmax;
  return true;
}

//! Beam columns of a grid (angle_min + c·increment, c < count) inside [a_lo, a_hi] modulo 2π.
template <class F>
void for_columns(double angle_min, double increment, int count, bool full, double a_lo, double a_hi, F&& f) {
  if (full) return f(0, count - 1);
  double base = std::fmod(a_lo - angle_min, kTwoPi);
  if (base < 0.0) base += kTwoPi;
  const double span = a_hi - a_lo;
  for (int k = -1; k <= 1; ++k) {
    const double lo = (base + k * kTwoPi) / increment, hi = (base + span + k * kTwoPi) / increment;
    const int c0 = std::max(0, ceil_index(lo - kGridTolerance));
    const int c1 = std::min(count - 1, floor_index(hi + kGridTolerance));
    if (c0 <= c1) f(c0, c1);
  }
}

//! Distance interval from the origin to the points of a box.
void distance_interval(const Vec3& lo, const Vec3& hi, double& d_lo, double& d_hi) {
  d_lo = (lo.cwiseMax(-hi)).cwiseMax(0.0).norm();  // distance from the origin to the box
  d_hi = lo.cwiseAbs().cwiseMax(hi.cwiseAbs()).norm();
}

double laser_footprint(const sensor::LaserScanner& scanner, const Vec3& lo, const Vec3& hi, CandidateGrid* grid) {
  if (lo.z() > 0.0 || hi.z() < 0.0) return 0.0;  // laser points lie in the plane z = 0
  double a_lo = 0.0, a_hi = 0.0, d_lo = 0.0, d_hi = 0.0;
  const bool full = !azimuth_interval(lo, hi, a_lo, a_hi);
  distance_interval(lo, hi, d_lo, d_hi);
  double area = 0.0;
  for_columns(scanner.angle_min, scanner.angle_increment, scanner.count, full, a_lo, a_hi, [&](int c0, int c1) {
    area += c1 - c0 + 1;
    if (grid) grid->stamp(c0, c1, 0, 0, d_lo, d_hi);
  });
  return area;
}

double lidar_footprint(const sensor::Lidar& lidar, const Vec3& lo, const Vec3& hi, CandidateGrid* grid) {
  double a_lo = 0.0, a_hi = 0.0, d_lo = 0.0, d_hi = 0.0;
  const bool full = !azimuth_interval(lo, hi, a_lo, a_hi);
  distance_interval(lo, hi, d_lo, d_hi);
  // Elevation atan2(z, ρ) is monotone in z and, for fixed z, in ρ: extremes at ρ_min or ρ_max.
  const double rho_min = Eigen::Vector2d(std::max({lo.x(), -hi.x(), 0.0}), std::max({lo.y(), -hi.y(), 0.0})).norm();
  const double rho_max = Eigen::Vector2d(std::max(std::abs(lo.x()), std::abs(hi.x())),
                                         std::max(std::abs(lo.y()), std::abs(hi.y())))
                             .norm();
  const double e_hi = std::atan2(hi.z(), hi.z() >= 0.0 ? rho_min : rho_max);
  const double e_lo = std::atan2(lo.z(), lo.z() >= 0.0 ? rho_max : rho_min);
  const int r0 = std::max(0, ceil_index((e_lo - lidar.elevation_min) / lidar.elevation_increment - kGridTolerance));
  const int r1 = std::min(lidar.elevation_count - 1,
                          floor_index((e_hi - lidar.elevation_min) / lidar.elevation_increment + kGridTolerance));
  if (r0 > r1) return 0.0;
  double area = 0.0;
  for_columns(lidar.azimuth_min, lidar.azimuth_increment, lidar.azimuth_count, full, a_lo, a_hi, [&](int c0, int c1) {
    area += static_cast<double>(c1 - c0 + 1) * (r1 - r0 + 1);
    if (grid) grid->stamp(c0, c1, r0, r1, d_lo, d_hi);
  });
  return area;
}

template <class Model>
LabelledRays apply_model(const Model& model, double padding, const std::vector<TriangleMesh>& meshes_base,
                         const Isometry3& T_base_sensor, const sensor::RangeImage& range,
                         const std::optional<Floor>& floor) {
  constexpr bool kCamera = std::is_same_v<Model, sensor::DepthCamera>;
  const int width = model.width_rays(), height = model.height_rays();
  if (range.width != width || range.height != height ||
      range.value.size() != static_cast<std::size_t>(width) * static_cast<std::size_t>(height)) {
    throw std::invalid_argument("self filter: range image " + std::to_string(range.width) + " x " +
                                std::to_string(range.height) + " (" + std::to_string(range.value.size()) +
                                " values) differs from the sensor's " + std::to_string(width) + " x " +
                                std::to_string(height));
  }
  const std::size_t n = range.value.size();
  LabelledRays out;
  out.range = range;
  out.label.assign(n, RayLabel::none);

  // Valid measurements: finite, within range max; cameras > 0, scanners >= 0.
  double value_min = kInf;
  std::vector<uint8_t> valid(n, 0);
  for (std::size_t i = 0; i < n; ++i) {
    const double m = range.value[i];
    const bool ok = std::isfinite(m) && m <= model.range_max && (kCamera ? m > 0.0 : m >= 0.0);
    valid[i] = ok;
    if (ok) value_min = std::min(value_min, m);
    else out.range.value[i] = std::numeric_limits<float>::quiet_NaN();
  }

  std::vector<TriangleMesh> meshes_sensor;
  meshes_sensor.reserve(meshes_base.size());
  const Isometry3 T_sensor_base = T_base_sensor.inverse();
  for (const auto& mesh : meshes_base) meshes_sensor.push_back(transformed(mesh, T_sensor_base));

  const render::RayCaster caster(meshes_sensor);
  std::optional<CandidateGrid> grid;
  std::optional<render::Rendering> rendering;
  if (caster.triangle_count() > 0 && value_min < kInf) {
    grid.emplace(width, height, kCamera ? 8 : 1);
    // Virtual range image of the padded robot: a cut through the BVH, boxes inflated by the padding.
    const auto& nodes = caster.nodes();
    const double inflate = padding + kBoxSlack;
    const double max_area = kCamera ? 1024.0 : 16.0;
    std::vector<int32_t> stack{0};
    while (!stack.empty()) {
      const auto& node = nodes[stack.back()];
      stack.pop_back();
      const Vec3 lo = node.lo.array() - inflate, hi = node.hi.array() + inflate;
      auto footprint = [&](CandidateGrid* g) {
        if constexpr (kCamera) return camera_footprint(model, lo, hi, value_min, g);
        else if constexpr (std::is_same_v<Model, sensor::LaserScanner>) return laser_footprint(model, lo, hi, g);
        else return lidar_footprint(model, lo, hi, g);
      };
      const double area = footprint(nullptr);
      if (area == 0.0) continue;
      if (node.count == 0 && area > max_area) {
        stack.push_back(node.first);
        stack.push_back(node.first + 1);
      } else {
        footprint(&*grid);
      }
    }
    if constexpr (kCamera) rendering = render::render(model, meshes_sensor);
    else rendering = render::render(model, caster);
  }

  const double range_min = model.range_min;
  for (int v = 0; v < height; ++v)
    for (int u = 0; u < width; ++u) {
      const std::size_t i = static_cast<std::size_t>(v) * width + u;
      if (!valid[i]) continue;
      const double m = range.value[i];
      const Vec3 ray = model.ray(u, v);
      const Vec3 p_sensor = m * ray;
      RayLabel label = RayLabel::obstacle;
      if (grid && grid->contains(u, v, m)) {
        const double rendered = rendering->range.value[i];
        // The rendered hit is a robot point on the same ray: within the padding -> robot at once.
        if (std::isfinite(rendered) && std::abs(m - rendered) * ray.norm() <= padding - kShortcutSlack) {
          label = RayLabel::robot;
        } else if (caster.closest(p_sensor, padding)) {
          label = RayLabel::robot;
        }
      }
      if (label != RayLabel::robot && floor && (T_base_sensor * p_sensor).z() < floor->z + floor->margin) {
        label = RayLabel::floor;
      }
      out.label[i] = label;
      if (m < range_min) out.range.value[i] = static_cast<float>(range_min);
    }
  return out;
}

}  // namespace

SelfFilter::SelfFilter(const Config& config) : config_(config) {
  if (!(std::isfinite(config.padding) && config.padding >= 0.0)) {
    throw std::invalid_argument("self filter: padding must be finite and >= 0, got " + std::to_string(config.padding));
  }
}

LabelledRays SelfFilter::apply(const std::vector<TriangleMesh>& meshes_base, const sensor::SensorModel& model,
                               const Isometry3& T_base_sensor, const sensor::RangeImage& range,
                               const std::optional<Floor>& floor) const {
  return std::visit(
      [&](const auto& m) { return apply_model(m, config_.padding, meshes_base, T_base_sensor, range, floor); }, model);
}

}  // namespace closerange::filter
