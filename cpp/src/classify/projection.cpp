#include <closerange/classify/projection.hpp>

#include "projection_parts.hpp"

#include <algorithm>
#if defined(__SSE2__)
#include <emmintrin.h>
#endif
#include <array>
#include <bit>
#include <cmath>
#include <cstddef>
#include <cstring>
#include <limits>
#include <numbers>
#include <stdexcept>

namespace closerange::classify {
namespace {

using namespace projection_parts;

//! out[i] = min(a[i], b[i], c[i], d[i]) for i < n (one row of a table level).
CLOSERANGE_SIMD_CLONES
void min4(int16_t* __restrict out, const int16_t* __restrict a, const int16_t* __restrict b,
          const int16_t* __restrict c, const int16_t* __restrict d, std::size_t n) {
  for (std::size_t i = 0; i < n; ++i) out[i] = std::min(std::min(a[i], b[i]), std::min(c[i], d[i]));
}

//! One row of a table level from two rows of the level below (RayTable::build): out[i] for i in [0, n) is the min
//! of the windows a, b (row a, `shift` entries on) and c, d (row c, the same), each where it exists. Entry i of
//! the output is entry i − lead of rows a and c; b and d exist from i = lead − shift on, and until i = mid.
void double_row(int16_t* out, const int16_t* a, const int16_t* c, std::size_t shift, std::size_t lead, std::size_t mid,
                std::size_t n) {
  const std::size_t from_b = lead > shift ? lead - shift : 0;
  std::fill(out, out + from_b, kNoRayEntry);  // every window there lies before the grid
  if (lead > from_b) {                        // only b and d
    const std::size_t j = from_b + shift - lead;
    min4(out + from_b, a + j, c + j, a + j, c + j, lead - from_b);
  }
  if (mid > lead) min4(out + lead, a, a + shift, c, c + shift, mid - lead);
  if (n > mid) min4(out + mid, a + (mid - lead), c + (mid - lead), a + (mid - lead), c + (mid - lead), n - mid);
}

//! Level 0 of the table: per ray its free end f floored to whole millimetres in the lane of its hidden kind, and
//! 65535 − f in lane 3 (detail::ray_span's semantics, computed branch-free in two passes that vectorise). On the
//! way, the frame's obstacle points as detail::obstacle_points makes them (their rays ascending and values, from
//! the same comparisons), appended to `point_ray` and `point_value` chunk by chunk (no zero-filled room for them, no
//! count of the obstacle rays beforehand: a recycled table's vectors keep their capacity).
CLOSERANGE_SIMD_CLONES
void fill_level0(const filter::LabelledRays& rays, double rmin, double rmax, sensor::InvalidPolicy policy,
                 const sensor::NoiseModel& noise, int16_t* table, std::vector<uint32_t>& point_ray,
                 std::vector<double>& point_value) {
  // A no return's span depends on the policy alone: made once.
  const detail::RaySpan no_return =
      detail::ray_span(filter::RayLabel::none, std::numeric_limits<float>::quiet_NaN(), rmin, rmax, policy, noise);
  const int32_t no_return_f = quantize(no_return.free_end);
  const auto no_return_kind = static_cast<int32_t>(no_return.hidden);
  const std::size_t n = rays.label.size();
  constexpr double kLowest = std::numeric_limits<double>::lowest();
  const double nk = noise.k, s0 = noise.s0, s1 = noise.s1, s2 = noise.s2;
  constexpr std::size_t kChunk = 512;
  alignas(32) std::array<int32_t, kChunk> f, kind;
  alignas(32) std::array<int16_t, kChunk> lane0, lane1, lane2, lane3;
  alignas(32) std::array<double, kChunk> value_used;
  alignas(32) std::array<uint8_t, kChunk> point;
  std::array<uint32_t, kChunk + 1> chunk_ray;  // the chunk's points, and the spare place
  std::array<double, kChunk + 1> chunk_value;
  constexpr auto kObstacle = static_cast<uint8_t>(filter::RayLabel::obstacle);
  for (std::size_t begin = 0; begin < n; begin += kChunk) {
    const std::size_t len = std::min(kChunk, n - begin);
    const float* __restrict raw = rays.range.value.data() + begin;
    const auto* __restrict label = reinterpret_cast<const uint8_t*>(rays.label.data() + begin);
    for (std::size_t i = 0; i < len; ++i) {
      // As ray_span: a measured ray's value clamped to range_min, its free end the noise margin before it.
      const double value = raw[i];
      // finite and within range_max (NaN fails both comparisons, ±∞ one of them)
      const bool measured = (label[i] != 0) & (value <= rmax) & (value >= kLowest);
      // std::max(value, rmin) and NoiseModel::margin spelled out (calls would not inline into this clone)
      const double m = value < rmin ? rmin : value;
      const double fe = m - nk * (s0 + s1 * m + s2 * m * m);
      // quantize(), branch-free: NaN and f ≤ 0 give 0, truncation = floor for f > 0.
      double mm = fe * 1000.0;
      mm = mm > 0.0 ? mm : 0.0;
      mm = mm < 65534.0 ? mm : 65534.0;
      f[i] = measured ? static_cast<int32_t>(mm) : no_return_f;
      // The lane of the hidden kind: obstacle (1) → 0, robot (2) → 1, floor (3) and anything else → 2.
      int32_t lab = label[i];
      lab = lab < 3 ? lab : 3;
      kind[i] = measured ? lab - 1 : no_return_kind;
      // An obstacle point (detail::obstacle_points): labelled obstacle, finite, within range_max; its value m.
      value_used[i] = m;
      point[i] = static_cast<uint8_t>(measured & (label[i] == kObstacle));
    }
    // Compacted: every ray labelled obstacle written at the next free place, kept when it is a point (at most one
    // write past the points, into the spare place). Labels come in runs (surfaces): the test predicts well.
    std::size_t points = 0;
    for (std::size_t i = 0; i < len; ++i) {
      if (label[i] != kObstacle) continue;
      chunk_ray[points] = static_cast<uint32_t>(begin + i);
      chunk_value[points] = value_used[i];
      points += point[i];
    }
    point_ray.insert(point_ray.end(), chunk_ray.data(), chunk_ray.data() + points);
    point_value.insert(point_value.end(), chunk_value.data(), chunk_value.data() + points);
    for (std::size_t i = 0; i < len; ++i) {
      const int32_t entry = f[i] - 32768, k = kind[i];
      lane0[i] = static_cast<int16_t>(k == 0 ? entry : int32_t{kNoRayEntry});
      lane1[i] = static_cast<int16_t>(k == 1 ? entry : int32_t{kNoRayEntry});
      lane2[i] = static_cast<int16_t>(k == 2 ? entry : int32_t{kNoRayEntry});
      lane3[i] = static_cast<int16_t>(32767 - f[i]);
    }
    int16_t* __restrict out = table + 4 * begin;
    for (std::size_t i = 0; i < len; ++i) {
      out[4 * i + 0] = lane0[i], out[4 * i + 1] = lane1[i], out[4 * i + 2] = lane2[i], out[4 * i + 3] = lane3[i];
    }
  }
}

//! Cells that the sensor's rays can reach inside the box: [lo, hi] per axis (empty when hi < lo).
void reachable_cells(const Frame& frame, double reach, Vec3i& lo, Vec3i& hi) {
  const Lattice& lattice = frame.lattice;
  const Box box = lattice.bounds();
  Box aabb{frame.origin_base, frame.origin_base};
  if (const auto* camera = frame.camera) {
    for (double u : {-0.5, camera->width - 0.5})
      for (double v : {-0.5, camera->height - 0.5}) {
        const Vec3 ray((u - camera->cx) / camera->fx, (v - camera->cy) / camera->fy, 1.0);
        const Vec3 p = frame.T_base_sensor * (reach * ray);  // z ≤ distance ≤ reach covers the box
        aabb.min = aabb.min.cwiseMin(p), aabb.max = aabb.max.cwiseMax(p);
      }
  } else if (frame.planar) {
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

//! See Frame::cross_distance.
double cross_distance(const sensor::SensorModel& model, double resolution) {
  const double ball = 0.5 * resolution - 2.0 * kCrossShrink;  // the voxel's inscribed ball, shrunk
  if (const auto* camera = std::get_if<sensor::DepthCamera>(&model)) {
    // Image plane z = 1: the nearest ray lies within half a pixel diagonal of the centre's projection; points of
    // that plane within ρ/|c| of it see directions within asin(ρ/|c|) of the centre's, inside the ball's cone.
    return ball / (0.5 * std::hypot(1.0 / camera->fx, 1.0 / camera->fy));
  }
  if (const auto* lidar = std::get_if<sensor::Lidar>(&model)) {
    // The nearest ray is within half a step in azimuth and in elevation: an angle ≤ (Δa + Δe) / 2 ≤ asin(ρ/|c|).
    return ball / (0.5 * (lidar->azimuth_increment + lidar->elevation_increment));
  }
  return 0.0;  // a planar scanner's rays never cover a voxel
}

//! Bits (Lattice::index) of the cells in [lo, hi] that some ray crosses as ray_crosses tells, before its free end
//! (from the table's level 0, rounded up to the next millimetre: a longer walk only adds cells that the ray's own
//! hidden part keeps from being free). Each ray walks its cells (Amanatides–Woo), each cell then checked exactly.
std::vector<uint64_t> crossed_cells(const Lattice& lattice, const sensor::Sensor& sensor,
                                    const Isometry3& T_base_sensor, const PreparedRays& prepared, const Vec3i& lo,
                                    const Vec3i& hi) {
  std::vector<uint64_t> bits((lattice.size() + 63) / 64, 0);
  const double r = lattice.resolution(), rmin = sensor::range_min(sensor.model);
  const Box region{lo.cast<double>() * r, (hi + Vec3i::Ones()).cast<double>() * r};
  const Vec3 origin = T_base_sensor.translation();
  const Vec3i first = lattice.min_cell();
  const Vec3i& dims = lattice.dims();
  // A lidar's directions from per-column and per-row sines and cosines (Lidar::ray's values, w + h of them).
  const auto* lidar = std::get_if<sensor::Lidar>(&sensor.model);
  std::vector<double> cos_a, sin_a, cos_e, sin_e;
  if (lidar) {
    for (int u = 0; u < prepared.width; ++u) {
      const double a = lidar->azimuth_min + u * lidar->azimuth_increment;
      cos_a.push_back(std::cos(a)), sin_a.push_back(std::sin(a));
    }
    for (int v = 0; v < prepared.height; ++v) {
      const double e = lidar->elevation_min + v * lidar->elevation_increment;
      cos_e.push_back(std::cos(e)), sin_e.push_back(std::sin(e));
    }
  }
  for (int v = 0; v < prepared.height; ++v)
    for (int u = 0; u < prepared.width; ++u) {
      const int16_t* lanes = prepared.rays->table.get() + 4 * (std::size_t(v) * prepared.width + u);
      const double f = (65535 - static_cast<int>(static_cast<uint16_t>(lanes[3] + 32768)) + 1) * 1e-3;
      if (!(f > rmin)) continue;
      const Vec3 dir =
          T_base_sensor.linear() * (lidar ? Vec3(cos_e[std::size_t(v)] * cos_a[std::size_t(u)],
                                                 cos_e[std::size_t(v)] * sin_a[std::size_t(u)], sin_e[std::size_t(v)])
                                          : detail::ray_direction(sensor.model, u, v));
      double t0 = 0.0, t1 = 0.0;
      if (!detail::clip_to_box(origin, dir, region, t0, t1)) continue;
      t0 = std::max(t0, rmin), t1 = std::min(t1, f);
      if (!(t1 > t0)) continue;
      const Vec3 start = origin + t0 * dir;
      Vec3i cell((start / r).array().floor().cast<int>());
      cell = cell.cwiseMax(lo).cwiseMin(hi);
      Vec3i step;
      Vec3 t_max, t_delta;
      for (int a = 0; a < 3; ++a) {
        if (dir[a] > 0.0) {
          step[a] = 1, t_max[a] = ((cell[a] + 1) * r - origin[a]) / dir[a], t_delta[a] = r / dir[a];
        } else if (dir[a] < 0.0) {
          step[a] = -1, t_max[a] = (cell[a] * r - origin[a]) / dir[a], t_delta[a] = -r / dir[a];
        } else {
          step[a] = 0, t_max[a] = std::numeric_limits<double>::infinity(), t_delta[a] = t_max[a];
        }
      }
      // The cell shrunk by kCrossShrink, as ray_crosses clips it: per axis the interval [enter, leave] of ray
      // parameter inside the slab (a ray parallel to it: everything or nothing), updated only on the axis stepped.
      // (times the inverse: within an ulp or two of the quotient, far inside the shrink)
      std::array<double, 3> enter, leave;
      const Vec3 inv_dir = dir.cwiseInverse();
      auto slab = [&](int a) {
        const double lo_a = cell[a] * r + kCrossShrink, hi_a = (cell[a] + 1) * r - kCrossShrink;
        if (dir[a] == 0.0) {
          const bool inside = origin[a] >= lo_a && origin[a] <= hi_a;
          enter[a] = inside ? 0.0 : std::numeric_limits<double>::infinity();
          leave[a] = inside ? std::numeric_limits<double>::infinity() : 0.0;
          return;
        }
        double ta = (lo_a - origin[a]) * inv_dir[a], tb = (hi_a - origin[a]) * inv_dir[a];
        if (ta > tb) std::swap(ta, tb);
        enter[a] = ta, leave[a] = tb;
      };
      for (int a = 0; a < 3; ++a) slab(a);
      const double past_min = rmin + kCrossShrink;
      for (int guard = 0; guard < 4 * (dims.sum() + 3); ++guard) {
        // As clip_to_box: c0 = max(0, enters), c1 = min(leaves); crossed when c1 > c0 and c1 > range_min.
        const double c0 = std::max(std::max(0.0, enter[0]), std::max(enter[1], enter[2]));
        const double c1 = std::min(std::min(leave[0], leave[1]), leave[2]);
        if (c1 > c0 && c1 > past_min) {
          const std::size_t k =
              (static_cast<std::size_t>(cell.z() - first.z()) * dims.y() + (cell.y() - first.y())) * dims.x() +
              (cell.x() - first.x());
          bits[k >> 6] |= uint64_t{1} << (k & 63);
        }
        int a = 0;
        if (t_max[1] < t_max[a]) a = 1;
        if (t_max[2] < t_max[a]) a = 2;
        if (t_max[a] > t1) break;
        cell[a] += step[a];
        if (cell[a] < lo[a] || cell[a] > hi[a]) break;
        t_max[a] += t_delta[a];
        slab(a);
      }
    }
  return bits;
}

//! PreparedTable::row_table from level 0 in `t.table`: level 0 transposed (column by column), then per level the
//! min of two windows of the level below, half a window apart.
void build_row_table(int width, int height, PreparedTable& t) {
  t.row_levels = 0;
  while (t.row_levels < kMaxRowLevel && (2 << t.row_levels) <= width) ++t.row_levels;
  const std::size_t level = 4 * std::size_t(width) * height, column = 4 * std::size_t(height);
  t.row_table.assign(level * static_cast<std::size_t>(t.row_levels + 1), kNoRayEntry);
  for (int v = 0; v < height; ++v)
    for (int u = 0; u < width; ++u) {
      std::memcpy(t.row_table.data() + column * u + 4 * std::size_t(v),
                  t.table.get() + 4 * (std::size_t(v) * width + u), 4 * sizeof(int16_t));
    }
  for (int k = 1; k <= t.row_levels; ++k) {
    const int16_t* prev = t.row_table.data() + (k - 1) * level;
    int16_t* next = t.row_table.data() + k * level;
    const std::size_t shift = column * static_cast<std::size_t>(1 << (k - 1));
    const std::size_t valid = column * static_cast<std::size_t>(width - (1 << k) + 1);
    min4(next, prev, prev, prev + shift, prev + shift, valid);
  }
}

//! PreparedTable::min_level: the narrowest window level that a camera's footprint inside the grid can need.
//! A voxel (side r) whose corners lie in front of the camera projects onto the convex hull of its corners'
//! projections, which holds its inscribed ball's image; that ball (radius r/2, centre at distance ≤ D, the box's
//! farthest corner) spans at least fx·(tan(φ + α) − tan(φ − α)) ≥ 2·fx·α ≥ fx·r/D pixels in u, α = asin(r/2 / d)
//! and d ≤ D its centre's distance in the x-z plane (likewise fy·r/D in v). Its bracket (floor and ceil, padded by
//! kUvPad) is then wider than that by more than one ray: at least floor(fx·r/D) + 2 rays, so it reads level
//! floor(log2 of that) or above; nodes hold voxels and have wider footprints. Footprints clamped at the grid's
//! edge read windows reaching past it (RayTable::query). Scanners: 1 (every level).
int table_min_level(const Lattice& lattice, const sensor::Sensor& sensor, const Isometry3& T_base_sensor) {
  const auto* camera = std::get_if<sensor::DepthCamera>(&sensor.model);
  if (camera == nullptr) return 1;
  const double D = detail::max_corner_distance(T_base_sensor.translation(), lattice.bounds());
  if (!(D > 0.0)) return 1;
  const double pixels = std::min(camera->fx, camera->fy) * lattice.resolution() / D * (1.0 - 1e-9);
  if (!(pixels < 1e6)) return 1;
  const auto rays = static_cast<unsigned>(std::floor(pixels)) + 2;
  return std::max(1, static_cast<int>(std::bit_width(rays)) - 1);
}

}  // namespace

namespace projection_parts {

//! The levels above 0, from level 0 (see the declaration).
void RayTable::build(int16_t* storage, std::vector<int16_t>& scratch) const {
  if (levels_ <= 1) return;
  int16_t* slot_a = storage + level0_size_;  // level min_level
  int16_t* slot_b = nullptr;                 // level min_level + 1, or scratch
  if (levels_ > min_level_ + 1) {
    slot_b = slot_a + level_size_;
  } else if (min_level_ > 1) {
    scratch.resize(level_size_);
    slot_b = scratch.data();
  }
  // The level below k's slot: level j lives in slot_a when min_level − j is even, else in slot_b (so that
  // min_level lands in slot_a); levels above min_level in their own slots.
  auto slot = [&](int j) -> int16_t* {
    if (j > min_level_) return slot_a + std::size_t(j - min_level_) * level_size_;
    return (min_level_ - j) % 2 == 0 ? slot_a : slot_b;
  };
  const std::size_t row = 4 * std::size_t(stride_), n = row;
  const std::vector<int16_t> neutral(row, kNoRayEntry);  // a row of the level below outside the grid
  for (int k = 1; k < levels_; ++k) {
    const int su = 1 << (k - 1), sv = k <= kv_ ? 1 << (k - 1) : 0;
    int16_t* next = slot(k);
    // The level below: level 0 unpadded (its rows 4·width entries, windows from column 0), else padded.
    const int16_t* prev = k == 1 ? storage : slot(k - 1);
    const int prev_pad = k == 1 ? 0 : pad_;
    const std::size_t prev_row = k == 1 ? 4 * std::size_t(width_) : row;
    // Output column u at entry 4·(u + pad); the level below's from u = −prev_pad (its entry 0). b and d (at
    // u + su) lie inside the grid up to u = width − 1 − su.
    const std::size_t lead = 4 * std::size_t(pad_ - prev_pad);
    const std::size_t mid = std::max(lead, 4 * std::size_t(std::max(0, pad_ + width_ - su)));
    auto prev_at = [&](int v) -> const int16_t* {
      if (v < -prev_pad || v >= height_) return neutral.data();  // a window wholly outside the grid
      return prev + std::size_t(v + prev_pad) * prev_row;
    };
    for (int v = -pad_; v < height_; ++v) {
      double_row(next + std::size_t(v + pad_) * row, prev_at(v), prev_at(v + sv), 4 * std::size_t(su), lead, mid, n);
    }
  }
}

}  // namespace projection_parts

using namespace projection_parts;

PreparedRays prepare_rays(const Lattice& lattice, const sensor::Sensor& sensor, const Isometry3& T_base_sensor,
                          const filter::LabelledRays& rays, const Config& config) {
  return prepare_rays(lattice, sensor, T_base_sensor, rays, config, nullptr);
}

std::shared_ptr<const PreparedTable> reserve_table(const Lattice& lattice, const sensor::Sensor& sensor,
                                                   const Isometry3& T_base_sensor) {
  const auto [width, height] = std::visit(
      [](const auto& m) {
        return std::pair{m.width_rays(), m.height_rays()};
      },
      sensor.model);
  auto table = std::make_shared<PreparedTable>();
  table->min_level = table_min_level(lattice, sensor, T_base_sensor);
  table->table_capacity = RayTable(width, height, table->min_level, nullptr).storage_size();
  table->table.reset(new int16_t[table->table_capacity]);
  // Touched now, so that the first frame finds its pages mapped.
  std::memset(table->table.get(), 0, table->table_capacity * sizeof(int16_t));
  return table;
}

PreparedRays prepare_rays(const Lattice& lattice, const sensor::Sensor& sensor, const Isometry3& T_base_sensor,
                          const filter::LabelledRays& rays, const Config& config,
                          std::shared_ptr<const PreparedTable> recycled) {
  Config unrestricted = config;
  unrestricted.restrict_to = {}, unrestricted.restrict_bits = nullptr;
  detail::validate(lattice, sensor, T_base_sensor, rays, unrestricted);
  const int width = rays.range.width, height = rays.range.height;
  const double rmin = sensor::range_min(sensor.model), rmax = sensor::range_max(sensor.model);
  // A recycled table that nothing else holds is ours to rewrite (it was made mutable, by make_shared, here).
  std::shared_ptr<PreparedTable> prepared_table = recycled && recycled.use_count() == 1
                                                      ? std::const_pointer_cast<PreparedTable>(std::move(recycled))
                                                      : std::make_shared<PreparedTable>();
  recycled.reset();
  prepared_table->min_level = table_min_level(lattice, sensor, T_base_sensor);
  const RayTable shape(width, height, prepared_table->min_level, nullptr);
  prepared_table->table_size = shape.storage_size();
  if (prepared_table->table_capacity < prepared_table->table_size) {
    prepared_table->table.reset(new int16_t[prepared_table->table_size]);  // uninitialised: each entry written once
    prepared_table->table_capacity = prepared_table->table_size;
  }
  prepared_table->row_table.clear(), prepared_table->row_levels = 0;
  // Level 0 and the obstacle points in one pass over the rays (room for every ray reserved: a recycled table's
  // vectors have it already, a fresh one's pages are faulted in only where points are written).
  std::vector<uint32_t>& point_ray = prepared_table->obstacle_rays;
  std::vector<double>& point_value = prepared_table->obstacle_values;
  point_ray.clear(), point_value.clear();
  point_ray.reserve(rays.label.size()), point_value.reserve(rays.label.size());
  fill_level0(rays, rmin, rmax, sensor.invalid, sensor.noise, prepared_table->table.get(), point_ray, point_value);
  std::vector<uint32_t>& row_begin = prepared_table->obstacle_row_begin;
  row_begin.resize(static_cast<std::size_t>(height) + 1);
  for (int v = 0; v <= height; ++v) {  // the rays ascend: row v's points start at the first ray of row v or after
    row_begin[static_cast<std::size_t>(v)] = static_cast<uint32_t>(
        std::lower_bound(point_ray.begin(), point_ray.end(), static_cast<uint32_t>(std::size_t(v) * width)) -
        point_ray.begin());
  }
  std::vector<int16_t> scratch;
  shape.build(prepared_table->table.get(), scratch);
  if (std::holds_alternative<sensor::Lidar>(sensor.model)) build_row_table(width, height, *prepared_table);
  PreparedRays prepared{lattice, sensor, T_base_sensor, config.free_space, width, height, {}, nullptr};
  prepared.obstacle_cells = detail::bin_points(lattice, sensor, T_base_sensor, width, prepared_table->obstacle_rays,
                                               prepared_table->obstacle_values, prepared_table->obstacle_row_begin);
  prepared.rays = std::move(prepared_table);
  return prepared;
}

PreparedRays place_prepared(const PreparedRays& prepared, const Isometry3& T_base_sensor) {
  if (!prepared.rays) throw std::invalid_argument("sensor '" + prepared.sensor.name + "': rays: not prepared");
  if (!T_base_sensor.matrix().allFinite()) {
    throw std::invalid_argument("sensor '" + prepared.sensor.name + "': T_base_sensor: not finite");
  }
  const PreparedTable& t = *prepared.rays;
  return PreparedRays{prepared.lattice,
                      prepared.sensor,
                      T_base_sensor,
                      prepared.free_space,
                      prepared.width,
                      prepared.height,
                      detail::bin_points(prepared.lattice, prepared.sensor, T_base_sensor, prepared.width,
                                         t.obstacle_rays, t.obstacle_values, t.obstacle_row_begin),
                      prepared.rays};
}

SensorSets compute_sensor_sets(const PreparedRays& prepared, const Config& config) {
  SensorSets sets;
  compute_sensor_sets_into(prepared, config, sets);
  return sets;
}

namespace {

//! compute_sensor_bits_into; `columns_allowed` false: the reference, a lidar in any pose too by the node hierarchy
//! and an upright scanner's azimuths computed at every corner (Frame::upright false).
//! `settle` false: no node settled whole (Frame::settle).
void compute_into(const PreparedRays& prepared, const Config& config, SensorBits& sets, bool columns_allowed,
                  bool settle = true) {
  const Lattice& lattice = prepared.lattice;
  const sensor::Sensor& sensor = prepared.sensor;
  if (config.method != Method::projection) {
    throw std::invalid_argument("sensor '" + sensor.name + "': method: prepared rays serve the projection only");
  }
  detail::validate_restriction(lattice, sensor, config);
  if (!prepared.rays) throw std::invalid_argument("sensor '" + sensor.name + "': rays: not prepared");
  const std::size_t n = lattice.size(), word_count = (n + 63) / 64;
  const bool all = config.outputs == Outputs::all;
  // A set of this size from the last call is zero outside the words that call wrote: only those are cleared (at
  // 0.02 m a scan plane's few layers instead of 6.9 M cells per set). Any other storage is cleared whole.
  const std::size_t clear_begin = std::min(sets.written_begin, word_count),
                    clear_end = std::min(sets.written_end, word_count);
  auto clear = [&](fuse::CellBits& bits) {
    if (bits.size() == n && bits.word_count() == word_count) {
      if (clear_begin < clear_end) std::fill(bits.words() + clear_begin, bits.words() + clear_end, uint64_t{0});
    } else {
      bits.assign(n);  // reuses the storage it has
    }
  };
  for (fuse::CellBits* bits : {&sets.P, &sets.O, &sets.F}) clear(*bits);
  for (fuse::CellBits* bits : {&sets.R, &sets.U, &sets.V}) {
    if (all) {
      clear(*bits);
    } else {
      *bits = fuse::CellBits();  // released
    }
  }
  // The words this call writes: the obstacle points' and (below) those of the cells it classifies.
  sets.written_begin = word_count, sets.written_end = 0;
  auto written = [&](std::size_t first_cell, std::size_t last_cell) {
    sets.written_begin = std::min(sets.written_begin, first_cell >> 6);
    sets.written_end = std::max(sets.written_end, (last_cell >> 6) + 1);
  };
  for (const std::size_t index : prepared.obstacle_cells) {
    if (Members(config)(index)) sets.P.set(index), written(index, index);
  }
  const Isometry3& T_base_sensor = prepared.T_base_sensor;
  const Isometry3 T_sensor_base = T_base_sensor.inverse();
  const bool planar = std::holds_alternative<sensor::LaserScanner>(sensor.model);
  const auto* camera = std::get_if<sensor::DepthCamera>(&sensor.model);
  const RayTable table(prepared.width, prepared.height, prepared.rays->min_level, prepared.rays->table.get());
  Vec3i lo, hi;
  {
    const Restriction everything(lattice, Members(Config{}), Vec3i::Zero(), -Vec3i::Ones());  // not read here
    const Frame bounds_frame{lattice,
                             sensor,
                             T_base_sensor,
                             config,
                             prepared.width,
                             prepared.height,
                             sensor::range_min(sensor.model),
                             sensor::range_max(sensor.model),
                             table,
                             T_base_sensor.translation(),
                             T_sensor_base,
                             camera,
                             planar,
                             0.0,
                             everything,
                             false,
                             nullptr,
                             true};
    reachable_cells(bounds_frame, detail::max_corner_distance(T_base_sensor.translation(), lattice.bounds()), lo, hi);
  }
  if ((hi.array() < lo.array()).any()) return;
  // The restriction's members within the reachable cells only (a scan plane's few layers, not the whole mask).
  const Restriction restriction(lattice, Members(config), lo - lattice.min_cell(), hi - lattice.min_cell());
  if (restriction.empty_region()) return;
  if (!restriction.members.all()) {  // only the restriction's bounding box
    lo = lo.cwiseMax(restriction.lo + lattice.min_cell()), hi = hi.cwiseMin(restriction.hi + lattice.min_cell());
  }
  if ((hi.array() < lo.array()).any()) return;
  written(lattice.index(lo), lattice.index(hi));  // every cell classified lies in [lo, hi]
  // Scanners that may free space: the cells their rays cross, once, instead of a search per voxel. A lidar goes
  // column by column when upright (classify_lidar_columns), else voxel by voxel (classify_lidar_voxels); both find
  // a crossing ray per voxel among its bracket's, without these bits.
  const bool is_lidar = std::holds_alternative<sensor::Lidar>(sensor.model);
  const bool columns = columns_allowed && is_lidar && upright(T_base_sensor);
  const bool lidar_voxels = columns_allowed && is_lidar && !columns;
  const double cross = cross_distance(sensor.model, lattice.resolution());
  std::vector<uint64_t> crossed;
  if (!columns && !lidar_voxels && camera == nullptr && (!planar || config.free_space == FreeSpace::paper)) {
    crossed = crossed_cells(lattice, sensor, T_base_sensor, prepared, lo, hi);
  }
  const Frame frame{lattice,
                    sensor,
                    T_base_sensor,
                    config,
                    prepared.width,
                    prepared.height,
                    sensor::range_min(sensor.model),
                    sensor::range_max(sensor.model),
                    table,
                    T_base_sensor.translation(),
                    T_sensor_base,
                    camera,
                    planar,
                    cross,
                    restriction,
                    columns_allowed && camera == nullptr && upright(T_base_sensor),
                    crossed.empty() ? nullptr : crossed.data(),
                    settle,
                    !all && planar && config.free_space == FreeSpace::strict};
  const Out out{sets.P.words(),
                sets.O.words(),
                all ? sets.R.words() : nullptr,
                all ? sets.U.words() : nullptr,
                sets.F.words(),
                all ? sets.V.words() : nullptr};
  if (columns) {
    classify_lidar_columns(frame, *prepared.rays, lo, hi, out);
  } else if (lidar_voxels) {
    classify_lidar_voxels(frame, *prepared.rays, lo, hi, out);
  } else {
    classify_node(frame, lo, hi, out);
  }
}

//! Per byte value b: the 8 bytes whose byte k in memory is bit k of b (for either byte order).
constexpr std::array<uint64_t, 256> kSpread = [] {
  std::array<uint64_t, 256> t{};
  constexpr bool little = std::endian::native == std::endian::little;
  for (std::size_t b = 0; b < 256; ++b)
    for (std::size_t k = 0; k < 8; ++k) t[b] |= static_cast<uint64_t>((b >> k) & 1) << (8 * (little ? k : 7 - k));
  return t;
}();

//! `bits` as a byte mask (0 / 1 per cell) in `mask`, reusing its storage.
void expand(const fuse::CellBits& bits, VoxelMask& mask) {
  const std::size_t n = bits.size();
  // Another size: zeroed once here, then only the words with members written; the same size: every word written.
  const bool zeroed = mask.size() != n;
  if (zeroed) mask.assign(n, 0);
  uint8_t* out = mask.data();
  const uint64_t* words = bits.words();
  for (std::size_t w = 0; w < bits.word_count(); ++w) {
    const std::size_t first = w << 6, count = std::min<std::size_t>(64, n - first);
    const uint64_t word = words[w];
    if (word == 0) {
      if (!zeroed) std::memset(out + first, 0, count);
      continue;
    }
    if (count < 64) {
      for (std::size_t k = 0; k < count; ++k) out[first + k] = static_cast<uint8_t>((word >> k) & 1);
      continue;
    }
    // Eight cells at a time: byte k of kSpread[b] is bit k of b.
    for (std::size_t k = 0; k < 8; ++k) {
      const uint64_t bytes = kSpread[(word >> (8 * k)) & 0xFF];
      std::memcpy(out + first + 8 * k, &bytes, 8);
    }
  }
}

//! The bit sets as byte masks; sets left out (size 0) released.
void expand_all(const SensorBits& bits, SensorSets& sets) {
  for (const auto& [from, to] : {std::pair{&bits.P, &sets.P},
                                 {&bits.O, &sets.O},
                                 {&bits.R, &sets.R},
                                 {&bits.U, &sets.U},
                                 {&bits.F, &sets.F},
                                 {&bits.V, &sets.V}}) {
    if (from->size() == 0) {
      VoxelMask().swap(*to);
    } else {
      expand(*from, *to);
    }
  }
}

//! compute_into's sets as masks, for the reference paths (detail::compute_sensor_sets_*).
SensorSets reference_sets(const PreparedRays& prepared, const Config& config, bool columns_allowed, bool settle) {
  SensorBits bits;
  compute_into(prepared, config, bits, columns_allowed, settle);
  SensorSets sets;
  expand_all(bits, sets);
  return sets;
}

}  // namespace

void compute_sensor_bits_into(const PreparedRays& prepared, const Config& config, SensorBits& bits) {
  compute_into(prepared, config, bits, true);
}

void compute_sensor_sets_into(const PreparedRays& prepared, const Config& config, SensorSets& sets) {
  SensorBits bits;
  compute_into(prepared, config, bits, true);
  expand_all(bits, sets);
}

SensorSets detail::compute_sensor_sets_by_voxels(const PreparedRays& prepared, const Config& config) {
  return reference_sets(prepared, config, false, false);
}

SensorSets detail::compute_sensor_sets_by_nodes(const PreparedRays& prepared, const Config& config) {
  return reference_sets(prepared, config, false, true);
}

SensorSets classify_projection(const Lattice& lattice, const sensor::Sensor& sensor, const Isometry3& T_base_sensor,
                               const filter::LabelledRays& rays, const Config& config) {
  detail::validate(lattice, sensor, T_base_sensor, rays, config);
  Config projection = config;
  projection.method = Method::projection;
  return compute_sensor_sets(prepare_rays(lattice, sensor, T_base_sensor, rays, config), projection);
}

SensorSets detail::compute_sensor_sets_unsettled(const PreparedRays& prepared, const Config& config) {
  return reference_sets(prepared, config, true, false);
}

}  // namespace closerange::classify
