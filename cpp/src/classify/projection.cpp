#include <closerange/classify/projection.hpp>

#include "ray_span.hpp"

#include <algorithm>
#include <array>
#include <bit>
#include <cmath>
#include <limits>
#include <numbers>

namespace closerange::classify {
namespace {

using detail::Hidden;
constexpr double kTwoPi = 2.0 * std::numbers::pi;
constexpr uint16_t kNoRay = 65535;      //!< table value of a pixel without a ray of that kind
constexpr double kFarPad = 1e-4;        //!< [m] added to a voxel's far value: OctoMap traces rays in float
constexpr double kCrossShrink = 1e-5;   //!< [m] a ray certifying a voxel must cross it shrunk by this much
constexpr double kUvPad = 1e-6;         //!< [rays] before rounding a footprint outward
constexpr int kMaxCrossingChecks = 256; //!< rays tried when looking for one that crosses a voxel

//! f in whole millimetres, rounded down (conservative for O, R, U and for F), clamped to [0, 65534].
uint16_t quantize(double f) {
  if (!(f > 0.0)) return 0;
  const double mm = std::floor(f * 1000.0);
  return mm >= 65534.0 ? uint16_t(65534) : static_cast<uint16_t>(mm);
}

//! Square min sparse table: level k holds the min over the 2^k × 2^k window starting at each ray.
//! Its levels live in `storage` (a per-thread scratch buffer, so that frames do not page-fault it anew).
class MinTable {
 public:
  MinTable(int width, int height, std::vector<uint16_t>& storage) : width_(width) {
    const std::size_t n = std::size_t(width) * height;
    levels_ = 1;
    while (levels_ <= 6 && (1 << levels_) <= std::min(width, height)) ++levels_;  // windows up to 64 × 64
    storage.resize(n * levels_);  // level 0 is filled by the caller
    data_ = storage.data();
    level_size_ = n;
    std::vector<uint16_t> row(width);
    for (int k = 1; k < levels_; ++k) {
      const int s = 1 << (k - 1);
      const uint16_t* prev = data_ + (k - 1) * n;
      uint16_t* next = storage.data() + k * n;
      std::fill(next, next + n, kNoRay);
      const int valid_w = width - (1 << k) + 1, valid_h = height - (1 << k) + 1;
      for (int v = 0; v < valid_h; ++v) {
        const uint16_t* a = prev + std::size_t(v) * width;
        const uint16_t* b = prev + std::size_t(v + s) * width;
        for (int u = 0; u < width; ++u) row[u] = std::min(a[u], b[u]);
        uint16_t* out = next + std::size_t(v) * width;
        for (int u = 0; u < valid_w; ++u) out[u] = std::min(row[u], row[u + s]);
      }
    }
  }

  //! Min over rays [u0, u1] × [v0, v1] (inclusive, non-empty, inside the grid).
  uint16_t query(int u0, int u1, int v0, int v1) const {
    const int extent = std::min(u1 - u0 + 1, v1 - v0 + 1);
    const int k = std::min(static_cast<int>(std::bit_width(static_cast<unsigned>(extent))) - 1, levels_ - 1);
    const int s = 1 << k;
    const uint16_t* level = data_ + k * level_size_;
    uint16_t best = kNoRay;
    for (int v = v0;; v += s) {
      const uint16_t* row = level + std::size_t(std::min(v, v1 - s + 1)) * width_;
      for (int u = u0;; u += s) {
        best = std::min(best, row[std::min(u, u1 - s + 1)]);
        if (u + s > u1) break;
      }
      if (v + s > v1) break;
    }
    return best;
  }

 private:
  int width_;
  int levels_ = 1;
  std::size_t level_size_ = 0;
  const uint16_t* data_ = nullptr;
};

//! A rectangle of rays, inclusive.
struct Rect {
  int u0, u1, v0, v1;
  bool empty() const { return u0 > u1 || v0 > v1; }
};

//! Everything a voxel classifier needs of the frame.
struct Frame {
  const Lattice& lattice;
  const sensor::Sensor& sensor;
  const Isometry3& T_base_sensor;
  const Config& config;
  int width, height;
  double range_min, range_max;
  std::vector<float> free_end;  //!< per ray [m]
  std::array<MinTable, 3> tables;  //!< per Hidden kind
  Vec3 origin_base;
  Isometry3 T_sensor_base;
};

std::array<MinTable, 3> build_tables(int width, int height, const std::vector<float>& free_end,
                                     const std::vector<Hidden>& hidden) {
  thread_local std::array<std::vector<uint16_t>, 3> storage;
  const std::size_t n = free_end.size();
  for (auto& st : storage) {
    if (st.size() < n) st.resize(n);
    std::fill(st.begin(), st.begin() + n, kNoRay);
  }
  for (std::size_t i = 0; i < n; ++i) storage[static_cast<int>(hidden[i])][i] = quantize(free_end[i]);
  return {MinTable(width, height, storage[0]), MinTable(width, height, storage[1]),
          MinTable(width, height, storage[2])};
}

//! The verdict on one voxel from its rectangles of rays.
struct Footprint {
  std::array<Rect, 2> rects{Rect{0, -1, 0, -1}, Rect{0, -1, 0, -1}};  //!< the second for azimuth wrap-around
  bool inside_grid = false;  //!< bracketed by rays of the grid on every side (strict free space)
  double near = 0.0, far = 0.0;  //!< the voxel's interval of ray parameter (z or distance) [m]
};

//! True when ray (u, v) crosses the cell (shrunk) past range_min; the ray's free end is beyond the cell.
bool ray_crosses(const Frame& frame, const Box& cell_box, int u, int v) {
  const Vec3 dir = frame.T_base_sensor.linear() * detail::ray_direction(frame.sensor.model, u, v);
  const Box shrunk{cell_box.min.array() + kCrossShrink, cell_box.max.array() - kCrossShrink};
  double t0 = 0.0, t1 = 0.0;
  if (!detail::clip_to_box(frame.origin_base, dir, shrunk, t0, t1)) return false;
  return t1 > t0 && t1 > frame.range_min + kCrossShrink;
}

//! Finds one ray of the footprint that crosses the cell: first the ray nearest the projected centre.
bool some_ray_crosses(const Frame& frame, const Footprint& fp, const Box& cell_box) {
  const Vec3 centre_sensor = frame.T_sensor_base * (0.5 * (cell_box.min + cell_box.max));
  if (const auto proj = std::visit([&](const auto& m) { return m.project(centre_sensor); }, frame.sensor.model)) {
    int u = static_cast<int>(std::lround(proj->u)), v = static_cast<int>(std::lround(proj->v));
    if (std::holds_alternative<sensor::Lidar>(frame.sensor.model)) u = ((u % frame.width) + frame.width) % frame.width;
    if (u >= 0 && u < frame.width && v >= 0 && v < frame.height && ray_crosses(frame, cell_box, u, v)) return true;
  }
  int checks = 0;
  for (const Rect& r : fp.rects) {
    for (int v = r.v0; v <= r.v1; ++v)
      for (int u = r.u0; u <= r.u1; ++u) {
        if (ray_crosses(frame, cell_box, u, v)) return true;
        if (++checks >= kMaxCrossingChecks) return false;  // give up: not free (conservative)
      }
  }
  return false;
}

//! Classifies one voxel given its footprint; writes its sets.
void classify_voxel(const Frame& frame, const Footprint& fp, const Box& cell_box, std::size_t index,
                    SensorSets& sets) {
  bool any_rays = false;
  std::array<uint16_t, 3> q{kNoRay, kNoRay, kNoRay};
  for (const Rect& r : fp.rects) {
    if (r.empty()) continue;
    any_rays = true;
    for (int h = 0; h < 3; ++h) q[h] = std::min(q[h], frame.tables[h].query(r.u0, r.u1, r.v0, r.v1));
  }
  if (!any_rays) return;
  const double far_mm = (fp.far + kFarPad) * 1000.0;
  const bool o = q[0] <= far_mm, r = q[1] <= far_mm, u = q[2] <= far_mm;
  const bool in_view = fp.far >= frame.range_min - kFarPad && fp.near <= frame.range_max + kFarPad;
  sets.O[index] = o, sets.R[index] = r, sets.U[index] = u, sets.V[index] = in_view;
  if (o || r || u || !in_view) return;
  if (frame.config.free_space == FreeSpace::strict) {
    if (!fp.inside_grid || fp.near < frame.range_min || fp.far > frame.range_max) return;
  }
  // Every ray of the rectangles passes beyond the voxel: it is free if one of them crosses it.
  if (some_ray_crosses(frame, fp, cell_box)) sets.F[index] = 1;
}

//! Inclusive ray range [floor(lo), ceil(hi)] clamped to [0, n − 1]; `inside` tells whether it needed no clamping.
std::pair<int, int> bracket(double lo, double hi, int n, bool& inside) {
  const int a = static_cast<int>(std::floor(lo - kUvPad)), b = static_cast<int>(std::ceil(hi + kUvPad));
  inside = inside && a >= 0 && b <= n - 1;
  return {std::max(a, 0), std::min(b, n - 1)};
}

// ---- per model: the footprint of a voxel from its 8 corners in the sensor frame ----

//! `c`: the corners as (u, v, z) — pixel coordinates and z-depth — precomputed per lattice vertex (u, v are
//! NaN for a corner at z ≤ 0).
Footprint camera_footprint(const Frame& frame, const std::array<Vec3, 8>& c) {
  Footprint fp;
  double zmin = c[0].z(), zmax = c[0].z();
  for (const Vec3& p : c) zmin = std::min(zmin, p.z()), zmax = std::max(zmax, p.z());
  fp.near = std::max(zmin, 0.0), fp.far = zmax;
  if (zmax <= 0.0) return fp;  // behind the camera: no ray reaches it
  if (zmin <= 1e-9) {          // crosses the camera plane: any ray might cross it, never free
    fp.rects[0] = Rect{0, frame.width - 1, 0, frame.height - 1};
    return fp;
  }
  double umin = c[0].x(), umax = c[0].x(), vmin = c[0].y(), vmax = c[0].y();
  for (const Vec3& p : c) {
    umin = std::min(umin, p.x()), umax = std::max(umax, p.x()), vmin = std::min(vmin, p.y()), vmax = std::max(vmax, p.y());
  }
  fp.inside_grid = true;
  const auto [u0, u1] = bracket(umin, umax, frame.width, fp.inside_grid);
  const auto [v0, v1] = bracket(vmin, vmax, frame.height, fp.inside_grid);
  fp.rects[0] = Rect{u0, u1, v0, v1};
  return fp;
}

double wrap_pi(double a) {  // into [-π, π)
  a = std::fmod(a + std::numbers::pi, kTwoPi);
  if (a < 0) a += kTwoPi;
  return a - std::numbers::pi;
}

//! Azimuth columns of the footprint (with wrap-around), for grids of `count` columns from `a_min` by `inc`.
void azimuth_rects(const std::array<Vec3, 8>& c, const Vec3& centre, double half_diagonal, double a_min, double inc,
                   int count, int v0, int v1, Footprint& fp) {
  const double rho_c = std::hypot(centre.x(), centre.y());
  if (rho_c <= half_diagonal + 1e-9) {  // the z axis may pass through the voxel: all azimuths
    fp.inside_grid = false;
    fp.rects[0] = Rect{0, count - 1, v0, v1};
    return;
  }
  const double a_c = std::atan2(centre.y(), centre.x());
  double dlo = 0.0, dhi = 0.0;
  for (const Vec3& p : c) {
    const double d = wrap_pi(std::atan2(p.y(), p.x()) - a_c);
    dlo = std::min(dlo, d), dhi = std::max(dhi, d);
  }
  double start = std::fmod(a_c + dlo - a_min, kTwoPi);
  if (start < 0) start += kTwoPi;
  const double u_lo = start / inc, u_hi = (start + dhi - dlo) / inc;
  const double period = kTwoPi / inc;
  const int a = static_cast<int>(std::floor(u_lo - kUvPad)), b = static_cast<int>(std::ceil(u_hi + kUvPad));
  fp.inside_grid = fp.inside_grid && a >= 0 && b <= count - 1;
  fp.rects[0] = Rect{std::max(a, 0), std::min(b, count - 1), v0, v1};
  if (b > period - 1.0) {  // reaches past a full turn: the grid's first columns
    fp.rects[1] = Rect{std::max(0, static_cast<int>(std::floor(u_lo - period - kUvPad))),
                       std::min(count - 1, static_cast<int>(std::ceil(u_hi - period + kUvPad))), v0, v1};
  } else if (a < 0) {  // starts before the first column: the last columns, one turn on
    fp.rects[1] = Rect{std::max(0, static_cast<int>(std::floor(u_lo + period - kUvPad))), count - 1, v0, v1};
  }
}

double distance_to_box(const Vec3& p, const Box& box) {
  return (p.cwiseMax(box.min).cwiseMin(box.max) - p).norm();
}

Footprint scanner_footprint(const Frame& frame, const sensor::SensorModel& model, const std::array<Vec3, 8>& c,
                            const Box& cell_box) {
  Footprint fp;
  double zmin = c[0].z(), zmax = c[0].z();
  for (const Vec3& p : c) zmin = std::min(zmin, p.z()), zmax = std::max(zmax, p.z());
  const auto* laser = std::get_if<sensor::LaserScanner>(&model);
  if (laser && (zmin > 1e-9 || zmax < -1e-9)) return fp;  // off the scan plane
  double dfar = 0.0, rho_max = 0.0;
  Vec3 centre = Vec3::Zero();
  for (const Vec3& p : c) {
    dfar = std::max(dfar, p.squaredNorm());
    rho_max = std::max(rho_max, p.x() * p.x() + p.y() * p.y());
    centre += p;
  }
  rho_max = std::sqrt(rho_max);
  centre /= 8.0;
  fp.far = std::sqrt(dfar);
  fp.near = distance_to_box(frame.origin_base, cell_box);
  const double half_diagonal = 0.5 * std::sqrt(3.0) * frame.lattice.resolution();
  if (laser) {
    fp.inside_grid = false;                      // a plane of rays never covers a voxel
    azimuth_rects(c, centre, half_diagonal, laser->angle_min, laser->angle_increment, laser->count, 0, 0, fp);
    return fp;
  }
  const auto& lidar = std::get<sensor::Lidar>(model);
  // Elevation bounds: z is exact at the corners; the distance from the z axis is bounded below via the centre.
  const double rho_lo = std::max(0.0, std::hypot(centre.x(), centre.y()) - half_diagonal);
  const double e_hi = zmax >= 0.0 ? std::atan2(zmax, rho_lo) : std::atan2(zmax, rho_max);
  const double e_lo = zmin <= 0.0 ? std::atan2(zmin, rho_lo) : std::atan2(zmin, rho_max);
  fp.inside_grid = true;
  const auto [v0, v1] = bracket((e_lo - lidar.elevation_min) / lidar.elevation_increment,
                                (e_hi - lidar.elevation_min) / lidar.elevation_increment, lidar.elevation_count,
                                fp.inside_grid);
  if (v0 > v1) return fp;
  azimuth_rects(c, centre, half_diagonal, lidar.azimuth_min, lidar.azimuth_increment, lidar.azimuth_count, v0, v1,
                fp);
  return fp;
}

//! Cells that the sensor's rays can reach inside the box: [lo, hi] per axis (empty when hi < lo).
void reachable_cells(const Frame& frame, double reach, Vec3i& lo, Vec3i& hi) {
  const Lattice& lattice = frame.lattice;
  const Box box = lattice.bounds();
  Box aabb{frame.origin_base, frame.origin_base};
  if (const auto* camera = std::get_if<sensor::DepthCamera>(&frame.sensor.model)) {
    for (double u : {-0.5, camera->width - 0.5})
      for (double v : {-0.5, camera->height - 0.5}) {
        const Vec3 ray((u - camera->cx) / camera->fx, (v - camera->cy) / camera->fy, 1.0);
        const Vec3 p = frame.T_base_sensor * (reach * ray);  // z ≤ distance ≤ reach covers the box
        aabb.min = aabb.min.cwiseMin(p), aabb.max = aabb.max.cwiseMax(p);
      }
  } else if (std::holds_alternative<sensor::LaserScanner>(frame.sensor.model)) {
    const Vec3 n = frame.T_base_sensor.linear().col(2);  // the scan plane's disk of radius `reach`
    for (int a = 0; a < 3; ++a) {
      const double e = reach * std::sqrt(std::max(0.0, 1.0 - n[a] * n[a]));
      aabb.min[a] -= e, aabb.max[a] += e;
    }
  } else {
    aabb.min.array() -= reach, aabb.max.array() += reach;
  }
  const double r = lattice.resolution();
  aabb.min.array() -= r, aabb.max.array() += r;
  const Vec3i first = lattice.min_cell(), last = lattice.min_cell() + lattice.dims() - Vec3i::Ones();
  lo = lattice.cell_of(aabb.min.cwiseMax(box.min)).cwiseMax(first);
  hi = lattice.cell_of(aabb.max.cwiseMin(box.max)).cwiseMin(last);
}

}  // namespace

SensorSets classify_projection(const Lattice& lattice, const sensor::Sensor& sensor, const Isometry3& T_base_sensor,
                               const filter::LabelledRays& rays, const Config& config) {
  detail::validate(lattice, sensor, T_base_sensor, rays, config);
  const std::size_t n = lattice.size();
  SensorSets sets{VoxelMask(n, 0), VoxelMask(n, 0), VoxelMask(n, 0), VoxelMask(n, 0), VoxelMask(n, 0),
                  VoxelMask(n, 0)};
  detail::bin_obstacle_points(lattice, sensor, T_base_sensor, rays, sets.P);

  const int width = rays.range.width, height = rays.range.height;
  const double rmin = sensor::range_min(sensor.model), rmax = sensor::range_max(sensor.model);
  std::vector<float> free_end(rays.label.size());
  std::vector<Hidden> hidden(rays.label.size());
  for (std::size_t i = 0; i < rays.label.size(); ++i) {
    const detail::RaySpan span =
        detail::ray_span(rays.label[i], rays.range.value[i], rmin, rmax, sensor.invalid, sensor.noise);
    free_end[i] = static_cast<float>(span.free_end), hidden[i] = span.hidden;
  }
  std::array<MinTable, 3> tables = build_tables(width, height, free_end, hidden);
  Frame frame{lattice, sensor, T_base_sensor, config, width, height, rmin, rmax, std::move(free_end),
              std::move(tables), T_base_sensor.translation(), T_base_sensor.inverse()};

  const Box box = lattice.bounds();
  const double reach = detail::max_corner_distance(frame.origin_base, box);
  Vec3i lo, hi;
  reachable_cells(frame, reach, lo, hi);
  if ((hi.array() < lo.array()).any()) {
    detail::apply_restriction(config, sets);
    return sets;
  }

  // Corner positions in the sensor frame, two layers of lattice vertices at a time.
  const Isometry3 T_sensor_base = T_base_sensor.inverse();
  const double res = lattice.resolution();
  const int vx = hi.x() - lo.x() + 2, vy = hi.y() - lo.y() + 2;
  std::array<std::vector<Vec3>, 2> layer{std::vector<Vec3>(std::size_t(vx) * vy), std::vector<Vec3>(std::size_t(vx) * vy)};
  const auto* camera = std::get_if<sensor::DepthCamera>(&sensor.model);
  auto fill_layer = [&](int k, std::vector<Vec3>& out) {
    const Vec3 step_x = T_sensor_base.linear().col(0) * res, step_y = T_sensor_base.linear().col(1) * res;
    const Vec3 start = T_sensor_base * Vec3(lo.x() * res, lo.y() * res, k * res);
    for (int j = 0; j < vy; ++j) {
      Vec3 p = start + j * step_y;
      for (int i = 0; i < vx; ++i, p += step_x) {
        Vec3& o = out[std::size_t(j) * vx + i];
        if (!camera) {
          o = p;
        } else if (p.z() > 1e-9) {
          const double inv_z = 1.0 / p.z();
          o = Vec3(camera->fx * p.x() * inv_z + camera->cx, camera->fy * p.y() * inv_z + camera->cy, p.z());
        } else {
          o = Vec3(std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::quiet_NaN(), p.z());
        }
      }
    }
  };
  fill_layer(lo.z(), layer[0]);
  std::array<Vec3, 8> corners;
  for (int z = lo.z(); z <= hi.z(); ++z) {
    const std::vector<Vec3>& bottom = layer[(z - lo.z()) % 2];
    std::vector<Vec3>& top = layer[(z - lo.z() + 1) % 2];
    fill_layer(z + 1, top);
    for (int y = lo.y(); y <= hi.y(); ++y) {
      for (int x = lo.x(); x <= hi.x(); ++x) {
        const Vec3i cell(x, y, z);
        const std::size_t index = lattice.index(cell);
        if (!config.restrict_to.empty() && !config.restrict_to[index]) continue;
        const std::size_t i00 = std::size_t(y - lo.y()) * vx + (x - lo.x());
        const std::size_t idx[4] = {i00, i00 + 1, i00 + vx, i00 + vx + 1};
        for (int c = 0; c < 4; ++c) corners[c] = bottom[idx[c]], corners[c + 4] = top[idx[c]];
        const Box cell_box = lattice.cell_box(cell);
        const Footprint fp = camera ? camera_footprint(frame, corners) : scanner_footprint(frame, sensor.model, corners, cell_box);
        classify_voxel(frame, fp, cell_box, index, sets);
      }
    }
  }
  detail::apply_restriction(config, sets);
  return sets;
}

}  // namespace closerange::classify
