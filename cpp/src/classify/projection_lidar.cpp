//! The projection's lidar paths: an upright lidar column by column, a lidar in any other pose by blocks of 4³
//! cells, then voxel by voxel.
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

namespace closerange::classify::projection_parts {

// ---- an upright lidar, column by column ----

//! m[c] = min(m[c], p[c]) for the 4 lanes of a table entry.
inline void min_lanes(int16_t* m, const int16_t* p) {
#if defined(__SSE2__)
  const __m128i a = _mm_loadl_epi64(reinterpret_cast<const __m128i*>(m));
  const __m128i b = _mm_loadl_epi64(reinterpret_cast<const __m128i*>(p));
  _mm_storel_epi64(reinterpret_cast<__m128i*>(m), _mm_min_epi16(a, b));
#else
  for (int c = 0; c < 4; ++c) m[c] = std::min(m[c], p[c]);
#endif
}

//! m[i] = min(m[i], p[i]) for i < n (vectorises; inlined, no clones: n is a few dozen).
inline void min_into(int16_t* __restrict m, const int16_t* __restrict p, std::size_t n) {
  for (std::size_t i = 0; i < n; ++i) m[i] = std::min(m[i], p[i]);
}

//! Whether the lidar's z axis is B's z axis exactly (its pose rotates about z only, as a mast-mounted lidar's and
//! odometry's do): a voxel's azimuths then depend on its (x, y) column alone, its elevations on that column's
//! distances from the axis and on its z.
bool upright(const Isometry3& T_base_sensor) {
  const auto& L = T_base_sensor.linear();
  return L(0, 2) == 0.0 && L(1, 2) == 0.0 && L(2, 0) == 0.0 && L(2, 1) == 0.0 && L(2, 2) == 1.0;
}

//! Conservative elevation rows of an upright lidar without atan2: row a's elevation θ_a = min + a·inc, and an
//! elevation e = atan2(z, ρ) (ρ > 0) lies at or above θ_a + δ exactly when ρ·tan(θ_a + δ) ≤ z. With δ at least
//! the footprint's pad (kUvPad rows) and far above the rounding of these products, the bracket [first, last] found
//! holds the rows that floor / ceil of (e − min) / inc with that pad would give (today's bracket), and may be wider.
class ElevationRows {
 public:
  explicit ElevationRows(const sensor::Lidar& lidar) : n_(lidar.elevation_count) {
    const double delta = 1e-6 * std::max(1.0, lidar.elevation_increment);
    constexpr double kInf = std::numeric_limits<double>::infinity();
    constexpr double kHalfPi = 0.5 * std::numbers::pi;
    up_.resize(static_cast<std::size_t>(n_) + 2), down_.resize(static_cast<std::size_t>(n_) + 2);
    for (int a = -1; a <= n_; ++a) {
      const double theta = lidar.elevation_min + a * lidar.elevation_increment;
      const double t_up = theta + delta, t_down = theta - delta;
      // Beyond ±π/2 (no elevation lies there): a test that never holds where holding would narrow the bracket.
      up_[static_cast<std::size_t>(a + 1)] = t_up >= kHalfPi ? kInf : t_up <= -kHalfPi ? -kInf : std::tan(t_up);
      down_[static_cast<std::size_t>(a + 1)] = t_down >= kHalfPi ? kInf : t_down <= -kHalfPi ? -kInf : std::tan(t_down);
    }
  }
  //! The largest row a in [−1, n] with θ_a + δ ≤ atan2(z, ρ) (−2: none), for ρ > 0; `a` is a starting guess.
  int floor_row(double z, double rho, int a) const {
    while (a + 1 <= n_ && rho * up_[static_cast<std::size_t>(a + 2)] <= z) ++a;
    while (a >= -1 && !(rho * up_[static_cast<std::size_t>(a + 1)] <= z)) --a;
    return a;
  }
  //! ceil_row(z, ρ, ·) == −1: the elevation lies below every row by δ.
  bool below_all(double z, double rho) const { return rho * down_[0] >= z; }
  //! floor_row(z, ρ, ·) == n: the elevation lies above every row by δ.
  bool above_all(double z, double rho) const { return rho * up_[static_cast<std::size_t>(n_) + 1] <= z; }
  //! The smallest row b in [−1, n] with θ_b − δ ≥ atan2(z, ρ) (n + 1: none), for ρ > 0; `b` is a starting guess.
  int ceil_row(double z, double rho, int b) const {
    while (b - 1 >= -1 && rho * down_[static_cast<std::size_t>(b)] >= z) --b;
    while (b <= n_ && !(rho * down_[static_cast<std::size_t>(b + 1)] >= z)) ++b;
    return b;
  }

  //! The thresholds of floor_row and ceil_row at distance ρ > 0 along a column: up[a + 1] = ρ·tan(θ_a + δ) and
  //! down[b + 1] = ρ·tan(θ_b − δ) for a, b in [−1, n], padded with +∞ (tests that do not hold) to n + 6 entries.
  void thresholds(double rho, double* up, double* down) const {
    for (std::size_t i = 0; i < up_.size(); ++i) up[i] = rho * up_[i], down[i] = rho * down_[i];
    for (std::size_t i = up_.size(); i < up_.size() + 4; ++i) up[i] = down[i] = kPadInf;
  }
  //! floor_row(z, ρ, a) for a at most the answer, on thresholds(ρ)'s `up`: three steps branch-free, then in turn.
  static int advance_floor(const double* up, double z, int a) {
    const auto at = [&](int row) { return up[static_cast<std::size_t>(row + 1)]; };
    const int c = int(at(a + 1) <= z) + int(at(a + 2) <= z) + int(at(a + 3) <= z);
    a += c;
    if (c == 3) {
      while (at(a + 1) <= z) ++a;  // +∞ past row n stops it
    }
    return a;
  }
  //! ceil_row(z, ρ, b) for b at most the answer, on thresholds(ρ)'s `down`.
  static int advance_ceil(const double* down, double z, int b) {
    const auto at = [&](int row) { return down[static_cast<std::size_t>(row + 1)]; };
    const int c = int(at(b) < z) + int(at(b + 1) < z) + int(at(b + 2) < z);
    b += c;
    if (c == 3) {
      while (at(b) < z) ++b;  // +∞ past row n stops it at n + 1
    }
    return b;
  }
  std::size_t threshold_size() const { return up_.size() + 4; }

 private:
  static constexpr double kPadInf = std::numeric_limits<double>::infinity();
  int n_;
  std::vector<double> up_, down_;  //!< tan(θ_a ± δ) at [a + 1]
};

//! An upright lidar's sets, column by column of the cells [lo, hi]: per (x, y) column its azimuth columns (as
//! azimuth_rects makes them from the column's corners, which every voxel of it shares) and per ray row the min of
//! the table's level 0 over them (PreparedTable::row_table); per voxel its rows from ElevationRows (atan2 on the
//! columns that may hold the axis), then what classify_voxel decides from the combined lanes. Conservative as
//! classify_voxel: the bracket holds every ray that may cross the voxel (its rows at least scanner_footprint's). F:
//! where the voxel is surely crossed (Frame::cross_distance), or else where one of the bracket's rays (each passing
//! beyond the voxel) crosses it shrunk past range_min, as ray_crosses tells — found from the column's horizontal
//! spans per azimuth column, not by walking every ray (crossed_cells) as the node hierarchy does for scanners.
//! Against the node hierarchy on the same frame: O, R, U, V contain its sets, F is contained in its F (tested).
void classify_lidar_columns(const Frame& frame, const PreparedTable& table, const Vec3i& lo, const Vec3i& hi,
                            const Out& out) {
  const std::size_t level_size = 4 * static_cast<std::size_t>(frame.width) * frame.height;
  const std::size_t column_size = 4 * static_cast<std::size_t>(frame.height);
  const auto& lidar = std::get<sensor::Lidar>(frame.sensor.model);
  const Lattice& lattice = frame.lattice;
  const double res = lattice.resolution();
  const int rows = lidar.elevation_count, width = frame.width;
  const Vec3i ext = hi - lo + Vec3i::Ones();
  const Isometry3& T = frame.T_sensor_base;
  const std::size_t vx = static_cast<std::size_t>(ext.x()) + 1;
  // The (x, y) vertices in the sensor frame, with their azimuths (shared by the columns around them).
  std::vector<Corner> vertex(vx * (static_cast<std::size_t>(ext.y()) + 1));
  for (int j = 0; j <= ext.y(); ++j)
    for (int i = 0; i <= ext.x(); ++i) {
      vertex[static_cast<std::size_t>(j) * vx + i] =
          make_corner(frame, T * Vec3((lo.x() + i) * res, (lo.y() + j) * res, 0.0));
    }
  // The cells' z planes in the sensor frame.
  std::vector<double> zs(static_cast<std::size_t>(ext.z()) + 1);
  for (int k = 0; k <= ext.z(); ++k) zs[static_cast<std::size_t>(k)] = (lo.z() + k) * res + T.translation().z();
  // Per plane of cells: the square of its farthest z from the sensor (of its two faces) and of its gap to the origin.
  std::vector<double> far_z2(static_cast<std::size_t>(ext.z())), near_z2(far_z2.size());
  for (int k = 0; k < ext.z(); ++k) {
    const auto sk = static_cast<std::size_t>(k);
    const int z = lo.z() + k;
    far_z2[sk] = std::max(zs[sk] * zs[sk], zs[sk + 1] * zs[sk + 1]);
    const double gz = std::max({0.0, z * res - frame.origin_base.z(), frame.origin_base.z() - (z + 1) * res});
    near_z2[sk] = gz * gz;
  }
  const ElevationRows elevation(lidar);
  std::vector<double> up_lo(elevation.threshold_size()), down_lo(up_lo.size()), up_max(up_lo.size()),
      down_max(up_lo.size());
  const double half_diagonal = 0.5 * std::sqrt(3.0) * res;  // as scanner_footprint's, of the voxel
  const double e_min = lidar.elevation_min, e_inc = lidar.elevation_increment;
  const Vec3 o = frame.origin_base;
  const Members& members = frame.restriction.members;
  const bool strict = frame.config.free_space == FreeSpace::strict;
  const Vec3i first = lattice.min_cell();
  const Vec3i& dims = lattice.dims();
  const std::size_t plane = static_cast<std::size_t>(dims.x()) * dims.y();
  std::vector<int16_t> row_lanes(4 * static_cast<std::size_t>(rows));  // per ray row its 4 lanes
  std::vector<int> v_lo(static_cast<std::size_t>(ext.z())), v_hi(static_cast<std::size_t>(ext.z()));
  std::vector<uint8_t> rows_inside(static_cast<std::size_t>(ext.z()));
  // The rays' directions in B, as ray_crosses makes them (Lidar::ray from per-column and per-row sines and cosines).
  std::vector<double> cos_a(static_cast<std::size_t>(width)), sin_a(cos_a.size()),
      cos_e(static_cast<std::size_t>(rows)), sin_e(cos_e.size());
  for (int u = 0; u < width; ++u) {
    const double a = lidar.azimuth_min + u * lidar.azimuth_increment;
    cos_a[static_cast<std::size_t>(u)] = std::cos(a), sin_a[static_cast<std::size_t>(u)] = std::sin(a);
  }
  for (int v = 0; v < rows; ++v) {
    const double e = e_min + v * e_inc;
    cos_e[static_cast<std::size_t>(v)] = std::cos(e), sin_e[static_cast<std::size_t>(v)] = std::sin(e);
  }
  const Eigen::Matrix3d R = frame.T_base_sensor.linear();
  auto dir = [&](int u, int v) {
    const auto su = static_cast<std::size_t>(u), sv = static_cast<std::size_t>(v);
    return Vec3(R * Vec3(cos_e[sv] * cos_a[su], cos_e[sv] * sin_a[su], sin_e[sv]));
  };
  // Per azimuth column its rays' horizontal direction in B (unit), per row tan(elevation).
  std::vector<Eigen::Vector2d> horizontal(static_cast<std::size_t>(width));
  for (std::size_t u = 0; u < horizontal.size(); ++u) {
    horizontal[u] = (R.topLeftCorner<2, 2>() * Eigen::Vector2d(cos_a[u], sin_a[u])).normalized();
  }
  std::vector<double> tan_e(static_cast<std::size_t>(rows)), inv_tan_e(tan_e.size());
  for (std::size_t v = 0; v < tan_e.size(); ++v) tan_e[v] = sin_e[v] / cos_e[v], inv_tan_e[v] = 1.0 / tan_e[v];
  std::vector<Eigen::Vector2d> inv_horizontal(horizontal.size());
  for (std::size_t u = 0; u < horizontal.size(); ++u) inv_horizontal[u] = horizontal[u].cwiseInverse();
  std::vector<std::pair<double, double>> span(static_cast<std::size_t>(width));
  std::array<Corner, 4> corners;  // a voxel's 8 corners have these 4 positions in x and y, the same azimuths
  for (int j = 0; j < ext.y(); ++j)
    for (int i = 0; i < ext.x(); ++i) {
      const int x = lo.x() + i, y = lo.y() + j;
      // The column's azimuth columns and distances from the axis, as scanner_footprint makes them.
      for (int c = 0; c < 4; ++c) corners[c] = vertex[static_cast<std::size_t>(j + (c >> 1)) * vx + i + (c & 1)];
      double cx = 0.0, cy = 0.0, rho_max2 = 0.0;
      for (int c = 0; c < 4; ++c) {
        const Vec3& p = corners[c].p;
        cx += p.x(), cy += p.y(), rho_max2 = std::max(rho_max2, p.x() * p.x() + p.y() * p.y());
      }
      // (sqrt rather than hypot: within an ulp, far inside ElevationRows' δ and azimuth_rects' axis margin)
      const double rho_c = std::sqrt(0.0625 * (cx * cx + cy * cy)), rho_max = std::sqrt(rho_max2);
      const double rho_lo = std::max(0.0, rho_c - half_diagonal);
      Footprint fp;
      fp.inside_grid = true;
      azimuth_rects(corners, rho_c, half_diagonal, lidar.azimuth_min, lidar.azimuth_increment, lidar.azimuth_count, 0,
                    rows - 1, fp);
      const bool columns_inside = fp.inside_grid;
      bool spans_ready = false;  // span[u] for this column's azimuth columns, when a voxel needs them
      // Per voxel its rows; the rows any voxel of the column needs.
      int a = -1, b = rows;
      int need_lo = rows, need_hi = -1;
      // The voxels below the lowest row (their top's ceil_row is −1) and above the highest (their bottom's floor_row
      // is n) are a prefix and a suffix of the column (both rows are monotone in z): found by bisection, skipped.
      int k_begin = 0, k_end = ext.z();
      if (rho_lo > 0.0) {
        auto below = [&](int k) {
          const double zt = zs[static_cast<std::size_t>(k) + 1];
          return elevation.below_all(zt, zt >= 0.0 ? rho_lo : rho_max);
        };
        auto above = [&](int k) {
          const double zb = zs[static_cast<std::size_t>(k)];
          return elevation.above_all(zb, zb <= 0.0 ? rho_lo : rho_max);
        };
        int lo_k = 0, hi_k = ext.z();  // first k not below
        while (lo_k < hi_k) {
          const int mid = (lo_k + hi_k) / 2;
          if (below(mid))
            lo_k = mid + 1;
          else
            hi_k = mid;
        }
        k_begin = lo_k;
        lo_k = k_begin, hi_k = ext.z();  // first k above
        while (lo_k < hi_k) {
          const int mid = (lo_k + hi_k) / 2;
          if (above(mid))
            hi_k = mid;
          else
            lo_k = mid + 1;
        }
        k_end = lo_k;
        for (int k = 0; k < k_begin; ++k) v_lo[static_cast<std::size_t>(k)] = 1, v_hi[static_cast<std::size_t>(k)] = 0;
        for (int k = k_end; k < ext.z(); ++k)
          v_lo[static_cast<std::size_t>(k)] = 1, v_hi[static_cast<std::size_t>(k)] = 0;
      }
      if (rho_lo > 0.0) {
        // Both rows are monotone in z across the sign change of ρ's choice too, so each search goes on from the
        // last plane's answer (a below the first, b = −1 not below it: the voxel k_begin is not below every row).
        elevation.thresholds(rho_lo, up_lo.data(), down_lo.data());
        elevation.thresholds(rho_max, up_max.data(), down_max.data());
        a = -2, b = -1;
      }
      for (int k = k_begin; k < k_end; ++k) {
        const double zmin = zs[static_cast<std::size_t>(k)], zmax = zs[static_cast<std::size_t>(k) + 1];
        int first_row = 0, last_row = 0;
        if (rho_lo > 0.0) {
          a = ElevationRows::advance_floor(zmin <= 0.0 ? up_lo.data() : up_max.data(), zmin, a);
          b = ElevationRows::advance_ceil(zmax >= 0.0 ? down_lo.data() : down_max.data(), zmax, b);
          first_row = a, last_row = b;
        } else {  // the column may hold the axis: today's bracket with atan2
          atan2_rows(zmin, zmax, rho_lo, rho_max, e_min, e_inc, first_row, last_row);
        }
        rows_inside[static_cast<std::size_t>(k)] = first_row >= 0 && last_row <= rows - 1;
        const int v0 = std::max(first_row, 0), v1 = std::min(last_row, rows - 1);
        v_lo[static_cast<std::size_t>(k)] = v0, v_hi[static_cast<std::size_t>(k)] = v1;
        if (v0 <= v1) need_lo = std::min(need_lo, v0), need_hi = std::max(need_hi, v1);
      }
      if (need_lo > need_hi) continue;  // no voxel of the column meets a row
      // Per needed row: the min of each lane over the column's azimuth columns, all rows at once (the row table holds
      // each azimuth column's rows together).
      const std::size_t need_begin = 4 * static_cast<std::size_t>(need_lo);
      const std::size_t need_len = 4 * static_cast<std::size_t>(need_hi - need_lo + 1);
      std::fill(row_lanes.begin() + static_cast<std::ptrdiff_t>(need_begin),
                row_lanes.begin() + static_cast<std::ptrdiff_t>(need_begin + need_len), kNoRayEntry);
      for (const Rect& r : fp.rects) {
        if (r.u0 > r.u1) continue;
        // As RayTable::query along one row, on the row table's windows of 2^k columns.
        const int k =
            std::min(static_cast<int>(std::bit_width(static_cast<unsigned>(r.u1 - r.u0 + 1))) - 1, table.row_levels);
        const int step = 1 << k;
        const int16_t* level = table.row_table.data() + static_cast<std::size_t>(k) * level_size + need_begin;
        for (int u = r.u0;; u += step) {
          min_into(row_lanes.data() + need_begin,
                   level + column_size * static_cast<std::size_t>(std::min(u, r.u1 - step + 1)), need_len);
          if (u + step > r.u1) break;
        }
      }
      // Distances: per axis the gap from the origin to the cell (x, y fixed along the column).
      const double gx = std::max({0.0, x * res - o.x(), o.x() - (x + 1) * res});
      const double gy = std::max({0.0, y * res - o.y(), o.y() - (y + 1) * res});
      const double gxy2 = gx * gx + gy * gy;
      const std::size_t column = static_cast<std::size_t>(y - first.y()) * dims.x() + (x - first.x());
      for (int k = 0; k < ext.z(); ++k) {
        const int v0 = v_lo[static_cast<std::size_t>(k)], v1 = v_hi[static_cast<std::size_t>(k)];
        if (v0 > v1) continue;
        const int z = lo.z() + k;
        const std::size_t index = static_cast<std::size_t>(z - first.z()) * plane + column;
        if (!members(index)) continue;
        alignas(8) std::array<int16_t, 4> m;
        std::memcpy(m.data(), row_lanes.data() + 4 * static_cast<std::size_t>(v0), sizeof m);
        for (int v = v0 + 1; v <= v1; ++v) min_lanes(m.data(), row_lanes.data() + 4 * static_cast<std::size_t>(v));
        if (std::min({m[0], m[1], m[2]}) == kNoRayEntry) continue;  // no ray (Lanes::any_ray: not from lane 3)
        const double far = std::sqrt(rho_max2 + far_z2[static_cast<std::size_t>(k)]);
        const double near = std::sqrt(gxy2 + near_z2[static_cast<std::size_t>(k)]);
        // classify_voxel, on these lanes: a lane's value is its entry + 32768, exactly (integers in double).
        const double far_entry = (far + kFarPad) * 1000.0 - 32768.0;
        const bool hid_o = m[0] <= far_entry, hid_r = m[1] <= far_entry, hid_u = m[2] <= far_entry;
        const bool in_view = far >= frame.range_min - kFarPad && near <= frame.range_max + kFarPad;
        put_bit(out.O, index, hid_o);
        if (out.R) put_bit(out.R, index, hid_r), put_bit(out.U, index, hid_u), put_bit(out.V, index, in_view);
        if (hid_o || hid_r || hid_u || !in_view) continue;
        const bool inside_grid = columns_inside && rows_inside[static_cast<std::size_t>(k)];
        if (strict && (!inside_grid || near < frame.range_min || far > frame.range_max)) continue;
        const bool surely =
            inside_grid && frame.cross_distance > 0.0 && near >= frame.range_min && far < frame.cross_distance;
        if (surely) {
          put_bit(out.F, index, true);
          continue;
        }
        // Some ray of the bracket (each passes beyond the voxel) crosses it shrunk, past range_min, as ray_crosses
        // tells, on the column's horizontal extents: per azimuth column u the interval [ρ0, ρ1] of horizontal
        // distance where its rays cross the column's square (shrunk); a ray of row v rises tan(e_v) per metre of it.
        if (!spans_ready) {
          spans_ready = true;
          const double sx0 = x * res + kCrossShrink, sx1 = (x + 1) * res - kCrossShrink;
          const double sy0 = y * res + kCrossShrink, sy1 = (y + 1) * res - kCrossShrink;
          for (const Rect& r : fp.rects)
            for (int u = r.u0; u <= r.u1; ++u) {
              const Eigen::Vector2d& d = horizontal[static_cast<std::size_t>(u)];
              double c0 = 0.0, c1 = std::numeric_limits<double>::infinity();
              const std::array<double, 4> bounds{sx0, sx1, sy0, sy1};
              for (int axis = 0; axis < 2; ++axis) {
                const double oa = axis == 0 ? o.x() : o.y(), da = d[axis];
                const double lo_a = bounds[2 * static_cast<std::size_t>(axis)],
                             hi_a = bounds[2 * static_cast<std::size_t>(axis) + 1];
                if (da == 0.0) {
                  if (oa < lo_a || oa > hi_a) c0 = 1.0, c1 = 0.0;
                  continue;
                }
                // (times the inverse: within an ulp or two of the quotient, far inside the shrink)
                const double inv = inv_horizontal[static_cast<std::size_t>(u)][axis];
                double ta = (lo_a - oa) * inv, tb = (hi_a - oa) * inv;
                if (ta > tb) std::swap(ta, tb);
                c0 = std::max(c0, ta), c1 = std::min(c1, tb);
              }
              span[static_cast<std::size_t>(u)] = {c0, c1};
            }
        }
        const double z0 = z * res + kCrossShrink - o.z(), z1 = (z + 1) * res - kCrossShrink - o.z();
        bool crossed = false;
        for (int v = v0; v <= v1 && !crossed; ++v) {
          const auto sv = static_cast<std::size_t>(v);
          const double ce = cos_e[sv], te = tan_e[sv];
          if (!(ce > 1e-6)) {  // (near) vertical rays: the ray's own clip
            const Box cell_box{Vec3(x * res, y * res, z * res), Vec3((x + 1) * res, (y + 1) * res, (z + 1) * res)};
            for (const Rect& r : fp.rects)
              for (int u = r.u0; u <= r.u1 && !crossed; ++u) crossed = ray_crosses_dir(frame, cell_box, dir(u, v));
            continue;
          }
          // The z slab in horizontal distance.
          double zlo = 0.0, zhi = std::numeric_limits<double>::infinity();
          if (te == 0.0) {
            if (z0 > 0.0 || z1 < 0.0) continue;
          } else {
            zlo = z0 * inv_tan_e[sv], zhi = z1 * inv_tan_e[sv];
            if (zlo > zhi) std::swap(zlo, zhi);
          }
          const double past = (frame.range_min + kCrossShrink) * ce;  // t > range_min + shrink, as ρ = t·cos e
          for (const Rect& r : fp.rects)
            for (int u = r.u0; u <= r.u1 && !crossed; ++u) {
              const auto [c0, c1] = span[static_cast<std::size_t>(u)];
              const double enter = std::max(c0, zlo), leave = std::min(c1, zhi);
              crossed = leave > enter && leave > past;
            }
        }
        if (crossed) put_bit(out.F, index, true);
      }
    }
}

// ---- a lidar in any other pose, voxel by voxel ----

//! The diamond angle of (x, y) ≠ 0: in [0, 4) (0 on +x, 1 on +y, 2 on −x, 3 on −y), increasing with the angle
//! atan2(y, x) taken in [0, 2π), for one division instead of an atan2. Half a turn adds exactly 2: two directions
//! less than π apart in angle are less than 2 apart in it. Its slope is 1/(|cos| + |sin|)² ∈ [1/2, 1] per radian.
inline double diamond(double x, double y) {
  if (y >= 0.0) return x >= 0.0 ? y / (x + y) : 1.0 - x / (y - x);
  return x < 0.0 ? 2.0 - y / (-x - y) : 3.0 + x / (x - y);
}

//! A lidar's azimuth columns of a box from its corners' diamond angles, measured from azimuth_min (so that the
//! grid's seam lies at 0), without atan2: column u's angle α_u = u·inc, and the box's angles reach α_u + δ exactly
//! when their diamond angle reaches that of α_u + δ (the diamond angle is monotone). With δ twice the footprint's
//! pad (kUvPad columns), far above the rounding of these diamond angles (≈ 1e-16 against a margin of 1e-6·inc/2),
//! the columns found hold those that azimuth_rects' floor and ceil give, rects included, and may be wider.
class AzimuthColumns {
 public:
  explicit AzimuthColumns(const sensor::Lidar& lidar)
      : count_(lidar.azimuth_count), full_turn_(lidar.azimuth_count * lidar.azimuth_increment >= kTwoPi - 1e-9) {
    const double inc = lidar.azimuth_increment, delta = 2.0 * kUvPad * inc;
    // Unwrapped diamond angles of α_u ± δ for u in [−1, count] at [u + 1] (4 per turn; a whole turn from the
    // diamond angle's own turn, within 0.3 of 2α/π), then +∞.
    auto unwrapped = [](double alpha) {
      const double d = diamond(std::cos(alpha), std::sin(alpha));
      return d + 4.0 * std::round((alpha * (2.0 / std::numbers::pi) - d) / 4.0);
    };
    for (int u = -1; u <= count_; ++u) {
      up_.push_back(unwrapped(u * inc + delta)), down_.push_back(unwrapped(u * inc - delta));
    }
    up_.push_back(std::numeric_limits<double>::infinity()), down_.push_back(up_.back());
    // Buckets of diamond angle [0, 4) narrower than a column (a column spans at least inc/2 of it): per bucket
    // the last u whose threshold lies below the bucket's start, so that a search steps over a column or two.
    buckets_ = static_cast<int>(std::min(65536.0, std::ceil(8.0 / inc)));
    scale_ = buckets_ / 4.0;
    up_at_.resize(static_cast<std::size_t>(buckets_)), down_at_.resize(up_at_.size());
    for (int b = 0, a = -1, c = -1; b < buckets_; ++b) {
      const double start = b / scale_;
      while (up_[static_cast<std::size_t>(a + 2)] <= start) ++a;
      while (down_[static_cast<std::size_t>(c + 2)] < start) ++c;
      up_at_[static_cast<std::size_t>(b)] = a, down_at_[static_cast<std::size_t>(b)] = c;
    }
  }

  //! The columns of a box whose corners' diamond angles span [dmin, dmax] (dmin in [0, 4), dmax − dmin < 2: the
  //! box does not meet the axis) into fp.rects with rows [v0, v1]; fp.inside_grid is kept only when the columns
  //! needed no clamping, and fp.unclamped set when they need none and lie in one piece or go all round, as
  //! azimuth_rects tells.
  void rects(double dmin, double dmax, int v0, int v1, Footprint& fp) const {
    const int a = floor_column(dmin), b = ceil_column(dmax);
    const bool columns_inside = full_turn_ || (a >= 0 && b <= count_ - 1);
    fp.inside_grid = fp.inside_grid && columns_inside;
    fp.rects[0] = Rect{std::max(a, 0), std::min(b, count_ - 1), v0, v1};
    fp.rects[1] = Rect{0, -1, v0, v1};
    if (dmax - 4.0 > down_[0]) {  // reaches past a full turn: the first columns, one turn on
      const int b2 = ceil_column(dmax - 4.0);
      if (a < 0) {
        fp.rects[0] = Rect{0, count_ - 1, v0, v1};
      } else if (b2 >= 0) {
        fp.rects[1] = Rect{0, std::min(b2, count_ - 1), v0, v1};
      }
    } else if (a < 0) {  // starts before the first column: the last columns, one turn on
      fp.rects[1] = Rect{std::max(floor_column(dmin + 4.0), 0), count_ - 1, v0, v1};
    }
    fp.unclamped = columns_inside && (full_turn_ || fp.rects[1].empty());
  }
  //! Whether the columns go all round: every box's columns then need no clamping, and are never empty.
  bool full_turn() const { return full_turn_; }
  //! The nearest column below `d` (the ray of the box's centre's diamond angle may be it or the next).
  int nearest_below(double d) const { return std::clamp(floor_column(d), 0, count_ - 1); }

 private:
  int bucket(double d) const { return std::clamp(static_cast<int>(d * scale_), 0, buckets_ - 1); }
  //! The largest u in [−1, count] with diamond(α_u + δ) ≤ d (for d ≥ the first threshold, which is negative).
  int floor_column(double d) const {
    int u = up_at_[static_cast<std::size_t>(bucket(d))];
    while (up_[static_cast<std::size_t>(u + 2)] <= d) ++u;
    while (u >= 0 && !(up_[static_cast<std::size_t>(u + 1)] <= d)) --u;
    return u;
  }
  //! The smallest u in [−1, count + 1] with diamond(α_u − δ) ≥ d (count + 1: none).
  int ceil_column(double d) const {
    int u = down_at_[static_cast<std::size_t>(bucket(d))];  // the last below: the answer is u + 1 or near it
    while (down_[static_cast<std::size_t>(u + 2)] < d) ++u;
    while (u >= 0 && !(down_[static_cast<std::size_t>(u + 1)] < d)) --u;
    return u + 1;
  }
  int count_;
  bool full_turn_;
  int buckets_ = 1;
  double scale_ = 1.0;
  std::vector<double> up_, down_;     //!< diamond(α_u ± δ) at [u + 1], u in [−1, count], then +∞
  std::vector<int> up_at_, down_at_;  //!< per bucket: the last u below its start
};

//! A lidar that is not upright, by blocks of 4³ cells over [lo, hi], then voxel by voxel, without atan2: per box its
//! rows from ElevationRows (its corners' z in the sensor frame, its distance from the spin axis bounded via its centre
//! as scanner_footprint bounds it) and its columns from AzimuthColumns (its corners' diamond angles), so at least
//! scanner_footprint's. A block that no row meets or whose rays settle it whole (settle_node) costs one footprint;
//! the others go voxel by voxel, sharing the block's vertices, deciding as classify_voxel on the table's lanes. The
//! bracket holds every ray that may cross the box, so the sets contain the node hierarchy's (O, R, U, V ⊇; F ⊆;
//! tested). F: where the voxel is surely crossed (Frame::cross_distance), or else where a ray of the bracket, first
//! the one nearest the centre, crosses it shrunk past range_min, as ray_crosses tells (no walk along every ray).
void classify_lidar_voxels(const Frame& frame, const PreparedTable& table, const Vec3i& lo, const Vec3i& hi,
                           const Out& out) {
  constexpr int kBlock = 4, kV = kBlock + 1;  // cells and vertices per block axis
  const auto& lidar = std::get<sensor::Lidar>(frame.sensor.model);
  const Lattice& lattice = frame.lattice;
  const double res = lattice.resolution();
  const int rows = lidar.elevation_count, width = frame.width;
  // The sensor frame turned about its z axis by −azimuth_min: azimuths measured from the grid's first column.
  const Isometry3 T = Eigen::AngleAxisd(-lidar.azimuth_min, Vec3::UnitZ()) * frame.T_sensor_base;
  const Vec3 step_x = T.linear().col(0) * res, step_y = T.linear().col(1) * res, step_z = T.linear().col(2) * res;
  const Vec3 abs_z(std::abs(step_x.z()), std::abs(step_y.z()), std::abs(step_z.z()));  // z extent per cell and axis
  // Per axis and cell (relative to lo): the squared gap from the origin to the cell and to its farthest face (B).
  const Vec3 o = frame.origin_base;
  std::array<std::vector<double>, 3> near2, far2;
  for (int axis = 0; axis < 3; ++axis) {
    for (int c = lo[axis]; c <= hi[axis]; ++c) {
      const double a = c * res - o[axis], b = (c + 1) * res - o[axis];
      const double gap = std::max({0.0, a, -b});
      near2[static_cast<std::size_t>(axis)].push_back(gap * gap);
      far2[static_cast<std::size_t>(axis)].push_back(std::max(a * a, b * b));
    }
  }
  const ElevationRows elevation(lidar);
  const AzimuthColumns columns(lidar);
  const double e_min = lidar.elevation_min, e_inc = lidar.elevation_increment;
  // The footprint of a box of centre c (turned sensor frame) whose corners lie within `half_z` of c in z and within
  // `half_diagonal` of it, at most √rho2_max from the axis, with diamond angles `corner`; false: no row meets it.
  // `a`, `b`: where the row searches start, and their answers.
  // In two parts: rows_of the box's rows (v0 > v1: none; `inside`: unclamped) and its centre's distance from the axis,
  // columns_of its columns into fp (which a voxel decided by its block's lanes may not need).
  struct BoxRows {
    int v0, v1;
    bool inside;
    double rho_c;
  };
  auto rows_of = [&](const Vec3& c, double half_z, double half_diagonal, double rho2_max, int& a, int& b) {
    const double zmin = c.z() - half_z, zmax = c.z() + half_z, rho_max = std::sqrt(rho2_max);
    // (sqrt rather than hypot: within an ulp, far inside ElevationRows' δ and the axis margin below)
    const double rho_c = std::sqrt(c.x() * c.x() + c.y() * c.y());
    const double rho_lo = std::max(0.0, rho_c - half_diagonal);
    int first_row = 0, last_row = 0;
    if (rho_lo > 0.0) {
      a = elevation.floor_row(zmin, zmin <= 0.0 ? rho_lo : rho_max, std::clamp(a, -2, rows));
      b = elevation.ceil_row(zmax, zmax >= 0.0 ? rho_lo : rho_max, std::clamp(b, -1, rows + 1));
      first_row = a, last_row = b;
    } else {  // the box may hold the axis: scanner_footprint's bracket with atan2
      atan2_rows(zmin, zmax, rho_lo, rho_max, e_min, e_inc, first_row, last_row);
    }
    return BoxRows{std::max(first_row, 0), std::min(last_row, rows - 1), first_row >= 0 && last_row <= rows - 1, rho_c};
  };
  auto columns_of = [&](const BoxRows& box_rows, double half_diagonal, const std::array<double, 8>& corner,
                        Footprint& fp) {
    const int v0 = box_rows.v0, v1 = box_rows.v1;
    fp.inside_grid = box_rows.inside;
    // The axis may pass through the box (azimuth_rects' test): all columns.
    if (box_rows.rho_c <= half_diagonal + 2e-9) {
      fp.inside_grid = fp.unclamped = false;
      fp.rects[0] = Rect{0, width - 1, v0, v1};
      return;
    }
    double dmin = corner[0], dmax = corner[0];
    for (int n = 1; n < 8; ++n) dmin = std::min(dmin, corner[n]), dmax = std::max(dmax, corner[n]);
    if (dmax - dmin >= 2.0) {  // across the seam (less than half a turn wide): the corners past it, a turn on
      dmin = std::numeric_limits<double>::infinity(), dmax = -dmin;
      for (const double d : corner) {
        const double unwrapped = d < 2.0 ? d + 4.0 : d;
        dmin = std::min(dmin, unwrapped), dmax = std::max(dmax, unwrapped);
      }
    }
    columns.rects(dmin, dmax, v0, v1, fp);
    fp.unclamped = fp.unclamped && box_rows.inside;
  };
  auto footprint_of = [&](const Vec3& c, double half_z, double half_diagonal, double rho2_max,
                          const std::array<double, 8>& corner, int& a, int& b, Footprint& fp) {
    const BoxRows box_rows = rows_of(c, half_z, half_diagonal, rho2_max, a, b);
    if (box_rows.v0 > box_rows.v1) return false;  // above or below every row
    columns_of(box_rows, half_diagonal, corner, fp);
    return true;
  };
  // The lanes of a footprint (query_footprint) from the row table (PreparedTable::row_table): per rect the windows of
  // 2^k columns that tile it, each window's rows [v0, v1] read in place, two rows per SSE2 min.
  const std::size_t level_size = 4 * static_cast<std::size_t>(width) * rows, column_size = 4 * std::size_t(rows);
  auto lanes_of = [&](const Footprint& fp) {
    alignas(16) std::array<int16_t, 8> m;
    m.fill(kNoRayEntry);
#if defined(__SSE2__)
    __m128i acc = _mm_set1_epi16(kNoRayEntry);
#endif
    for (const Rect& r : fp.rects) {
      if (r.u0 > r.u1) continue;
      const int k =
          std::min(static_cast<int>(std::bit_width(static_cast<unsigned>(r.u1 - r.u0 + 1))) - 1, table.row_levels);
      const int step = 1 << k, pairs = (r.v1 - r.v0 + 1) / 2;
      const int16_t* level = table.row_table.data() + static_cast<std::size_t>(k) * level_size + 4 * std::size_t(r.v0);
      for (int u = r.u0;; u += step) {
        const int16_t* column = level + column_size * static_cast<std::size_t>(std::min(u, r.u1 - step + 1));
#if defined(__SSE2__)
        for (int n = 0; n < pairs; ++n)
          acc = _mm_min_epi16(acc, _mm_loadu_si128(reinterpret_cast<const __m128i*>(column + 8 * n)));
        if ((r.v1 - r.v0 + 1) % 2)
          acc = _mm_min_epi16(acc, _mm_loadl_epi64(reinterpret_cast<const __m128i*>(column + 8 * pairs)));
#else
        for (int n = 0; n < 4 * (r.v1 - r.v0 + 1); ++n) m[n % 4] = std::min(m[n % 4], column[n]);
#endif
        if (u + step > r.u1) break;
      }
    }
#if defined(__SSE2__)
    acc = _mm_min_epi16(acc, _mm_unpackhi_epi64(acc, acc));  // the two rows' halves together
    _mm_store_si128(reinterpret_cast<__m128i*>(m.data()), acc);
#endif
    Lanes lanes;
    lanes.take_min(m.data());
    return lanes;
  };
  // The rays' directions in B and their inverses, as ray_crosses makes them (Lidar::ray from per-column and per-row
  // sines and cosines), made when a voxel first needs them.
  std::vector<Vec3> dirs, inv_dirs;
  auto make_dirs = [&] {
    std::vector<double> cos_a(static_cast<std::size_t>(width)), sin_a(cos_a.size());
    for (int u = 0; u < width; ++u) {
      const double a = lidar.azimuth_min + u * lidar.azimuth_increment;
      cos_a[static_cast<std::size_t>(u)] = std::cos(a), sin_a[static_cast<std::size_t>(u)] = std::sin(a);
    }
    const Eigen::Matrix3d& R = frame.T_base_sensor.linear();
    dirs.resize(static_cast<std::size_t>(width) * rows), inv_dirs.resize(dirs.size());
    for (int v = 0; v < rows; ++v) {
      const double e = e_min + v * e_inc, ce = std::cos(e), se = std::sin(e);
      for (int u = 0; u < width; ++u) {
        const std::size_t at = static_cast<std::size_t>(v) * width + u;
        dirs[at] = R * Vec3(ce * cos_a[static_cast<std::size_t>(u)], ce * sin_a[static_cast<std::size_t>(u)], se);
        inv_dirs[at] = dirs[at].cwiseInverse();
      }
    }
  };
  // ray_crosses for ray (u, v) and the cell [c0, c1] (B, shrunk), via the inverse direction (within an ulp or two
  // of the quotient, far inside the shrink).
  const double past = frame.range_min + kCrossShrink;
  auto crosses = [&](int u, int v, const Vec3& c0, const Vec3& c1) {
    const std::size_t at = static_cast<std::size_t>(v) * width + u;
    const Vec3& d = dirs[at];
    double t0 = 0.0, t1 = std::numeric_limits<double>::infinity();
    for (int axis = 0; axis < 3; ++axis) {
      if (d[axis] == 0.0) {
        if (o[axis] < c0[axis] || o[axis] > c1[axis]) return false;
        continue;
      }
      double ta = (c0[axis] - o[axis]) * inv_dirs[at][axis], tb = (c1[axis] - o[axis]) * inv_dirs[at][axis];
      if (ta > tb) std::swap(ta, tb);
      t0 = std::max(t0, ta), t1 = std::min(t1, tb);
    }
    return t1 > t0 && t1 > past;
  };
  const Members& members = frame.restriction.members;
  const bool strict = frame.config.free_space == FreeSpace::strict;
  const Vec3i first = lattice.min_cell();
  const double voxel_half_z = 0.5 * abs_z.sum(), voxel_half_diagonal = 0.5 * std::sqrt(3.0) * res;
  const bool full_turn = columns.full_turn();
  std::array<double, kV * kV * kV> vertex_angle, vertex_rho2;  // a block's vertices
  for (int bz = lo.z(); bz <= hi.z(); bz += kBlock)
    for (int by = lo.y(); by <= hi.y(); by += kBlock)
      for (int bx = lo.x(); bx <= hi.x(); bx += kBlock) {
        const Vec3i a(bx, by, bz), b = (a + Vec3i::Constant(kBlock - 1)).cwiseMin(hi);
        if (!frame.restriction.may_hold(lattice, a - first, b - first)) continue;
        const Vec3i e = b - a + Vec3i::Ones(), r = a - lo;  // cells per axis; relative to lo
        // The block's footprint from its 8 corners.
        std::array<double, 8> corner;
        double rho2_max = 0.0;
        for (int c = 0; c < 8; ++c) {
          const Vec3 p =
              T * (Vec3(c & 1 ? b.x() + 1 : a.x(), (c >> 1) & 1 ? b.y() + 1 : a.y(), c >> 2 ? b.z() + 1 : a.z()) * res);
          corner[static_cast<std::size_t>(c)] = diamond(p.x(), p.y());
          rho2_max = std::max(rho2_max, p.x() * p.x() + p.y() * p.y());
        }
        const Vec3 centre = T * (0.5 * (a + b + Vec3i::Ones()).cast<double>() * res);
        Footprint fp;
        int row_a = -2, row_b = rows + 1;
        if (!footprint_of(centre, 0.5 * abs_z.dot(e.cast<double>()), 0.5 * res * e.cast<double>().norm(), rho2_max,
                          corner, row_a, row_b, fp))
          continue;
        const Lanes block_lanes = lanes_of(fp);
        if (!block_lanes.any_ray()) continue;
        double block_near2 = 0.0, block_far2 = 0.0;
        for (int axis = 0; axis < 3; ++axis) {
          const auto& n2 = near2[static_cast<std::size_t>(axis)];
          const auto& f2 = far2[static_cast<std::size_t>(axis)];
          const auto from = static_cast<std::size_t>(r[axis]), to = static_cast<std::size_t>(r[axis] + e[axis] - 1);
          block_near2 += std::min(n2[from], n2[to]);  // the gap is monotone along the axis: least at an end
          block_far2 += std::max(f2[from], f2[to]);
        }
        fp.near = std::sqrt(block_near2), fp.far = std::sqrt(block_far2);
        if (frame.settle && settle_node(frame, fp, block_lanes, a, b, cells_box(lattice, a, b), out)) continue;
        const int block_kinds =
            int(block_lanes.v[0] != kNoRay) + int(block_lanes.v[1] != kNoRay) + int(block_lanes.v[2] != kNoRay);
        // Voxel by voxel: the block's vertices' diamond angles and squared distances from the axis.
        const Vec3 p0 = T * (a.cast<double>() * res);
        for (int k = 0; k <= e.z(); ++k)
          for (int j = 0; j <= e.y(); ++j)
            for (int i = 0; i <= e.x(); ++i) {
              const Vec3 p = p0 + i * step_x + j * step_y + k * step_z;
              const std::size_t at = static_cast<std::size_t>((k * kV + j) * kV + i);
              vertex_angle[at] = diamond(p.x(), p.y()), vertex_rho2[at] = p.x() * p.x() + p.y() * p.y();
            }
        const Vec3 c0_block = T * ((a.cast<double>() + Vec3::Constant(0.5)) * res);
        for (int k = 0; k < e.z(); ++k)
          for (int j = 0; j < e.y(); ++j) {
            const int y = a.y() + j, z = a.z() + k;
            const std::size_t row_index = lattice.index(Vec3i(a.x(), y, z));
            const double n2_yz =
                near2[1][static_cast<std::size_t>(r.y() + j)] + near2[2][static_cast<std::size_t>(r.z() + k)];
            const double f2_yz =
                far2[1][static_cast<std::size_t>(r.y() + j)] + far2[2][static_cast<std::size_t>(r.z() + k)];
            int va = row_a, vb = row_b;  // the block's rows, then the last voxel's: where the searches start
            for (int i = 0; i < e.x(); ++i) {
              const std::size_t index = row_index + static_cast<std::size_t>(i);
              if (!members(index)) continue;
              const Vec3 c = c0_block + i * step_x + j * step_y + k * step_z;
              std::array<double, 8> vc;
              double r2 = 0.0;
              for (int n = 0; n < 8; ++n) {
                const std::size_t at =
                    static_cast<std::size_t>(((k + (n >> 2)) * kV + j + ((n >> 1) & 1)) * kV + i + (n & 1));
                vc[static_cast<std::size_t>(n)] = vertex_angle[at], r2 = std::max(r2, vertex_rho2[at]);
              }
              const BoxRows vr = rows_of(c, voxel_half_z, voxel_half_diagonal, r2, va, vb);
              if (vr.v0 > vr.v1) continue;  // above or below every row
              const auto sx = static_cast<std::size_t>(r.x() + i);
              const double far = std::sqrt(far2[0][sx] + f2_yz), near = std::sqrt(near2[0][sx] + n2_yz);
              const double far_mm = (far + kFarPad) * 1000.0;
              // The block's lanes decide as the voxel's own would when every ray of the block passes beyond the voxel,
              // or they are of one kind and all end before the voxel's far side (bound_decides: the voxel's rays are
              // among the block's, and in a full turn a voxel with rows has rays); its columns then only if F needs
              // them.
              Footprint vf;
              bool have_columns = false;
              Lanes q = block_lanes;
              if (!(frame.settle && full_turn &&
                    (block_lanes.min_all() > far_mm ||
                     (block_kinds == 1 && block_lanes.max_all() <= far_mm && far_mm < kNoRay)))) {
                columns_of(vr, voxel_half_diagonal, vc, vf);
                have_columns = true;
                q = lanes_of(vf);
                if (!q.any_ray()) continue;
              }
              // classify_voxel on these lanes and distances.
              const bool hid_o = q.v[0] <= far_mm, hid_r = q.v[1] <= far_mm, hid_u = q.v[2] <= far_mm;
              const bool in_view = far >= frame.range_min - kFarPad && near <= frame.range_max + kFarPad;
              put_bit(out.O, index, hid_o);
              if (out.R) put_bit(out.R, index, hid_r), put_bit(out.U, index, hid_u), put_bit(out.V, index, in_view);
              if (hid_o || hid_r || hid_u || !in_view) continue;
              // (columns_of's inside_grid without the columns: a full turn's need no clamping)
              const bool inside_grid =
                  have_columns ? vf.inside_grid : vr.inside && vr.rho_c > voxel_half_diagonal + 2e-9;
              if (strict && (!inside_grid || near < frame.range_min || far > frame.range_max)) continue;
              if (inside_grid && frame.cross_distance > 0.0 && near >= frame.range_min && far < frame.cross_distance) {
                put_bit(out.F, index, true);  // surely crossed (surely_crossed)
                continue;
              }
              if (!have_columns) columns_of(vr, voxel_half_diagonal, vc, vf);
              if (dirs.empty()) make_dirs();
              const int x = a.x() + i;
              const Vec3 c0 = Vec3(x, y, z) * res + Vec3::Constant(kCrossShrink);
              const Vec3 c1 = Vec3(x + 1, y + 1, z + 1) * res - Vec3::Constant(kCrossShrink);
              // First the ray nearest the centre's diamond angle and the middle row (a guess: any ray may do).
              bool crossed = false;
              if (vf.rects[0].u1 - vf.rects[0].u0 + 1 < width) {
                const int uc = columns.nearest_below(diamond(c.x(), c.y())), vm = (vf.rects[0].v0 + vf.rects[0].v1) / 2;
                crossed = crosses(uc, vm, c0, c1) || crosses(std::min(uc + 1, width - 1), vm, c0, c1);
              }
              int checks = 0;
              for (const Rect& rect : vf.rects)
                for (int v = rect.v0; v <= rect.v1 && !crossed && checks < kMaxCrossingChecks; ++v)
                  for (int u = rect.u0; u <= rect.u1 && !crossed && checks < kMaxCrossingChecks; ++u, ++checks)
                    crossed = crosses(u, v, c0, c1);
              if (crossed) put_bit(out.F, index, true);
            }
          }
      }
}

}  // namespace closerange::classify::projection_parts
