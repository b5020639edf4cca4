//! The polar-table sweep about an arbitrary revolute axis (docs/reachability.md (f)).
#include "sweep.hpp"

namespace closerange::reach::detail {

namespace {

//! Scratch of the polar sweep, reused per thread (see ReachabilityGrid's thread-safety note).
struct PolarScratch {
  struct Foot {
    double z_lo, z_hi, rho_lo, rho_hi, phi, half_angle;  // half_angle < 0: every angle
    float time;
  };
  std::vector<Foot> feet;
  std::vector<float> polar, swept;
  std::vector<uint8_t> row_used;
  std::vector<int> ring_bins, ring_offset, near_left, near_right;
  std::vector<double> dir_cos, dir_sin;
  std::vector<float> tau;
};
thread_local PolarScratch t_polar;

//! out[i] = min(out[i], min over k in [−k_pos, k_neg]... ) as line_sweep (cyclic), skipping the bins
//! farther than the window from every finite one: near_left / near_right are scratch of n ints.
void cyclic_sweep_sparse(const float* in, int n, int k_pos, int k_neg, const float* tau, int* near_left,
                         int* near_right, float* out) {
  const int big = n + 1;
  // Distance to the nearest finite bin at or before (after) each bin, cyclically.
  int d = big;
  for (int pass = 0; pass < 2; ++pass) {
    for (int i = 0; i < n; ++i) {
      d = in[i] < kInf ? 0 : std::min(big, d + 1);
      near_left[i] = d;
    }
  }
  d = big;
  for (int pass = 0; pass < 2; ++pass) {
    for (int i = n - 1; i >= 0; --i) {
      d = in[i] < kInf ? 0 : std::min(big, d + 1);
      near_right[i] = d;
    }
  }
  const int k_all = std::max(k_pos, k_neg);
  for (int i = 0; i < n; ++i) {
    // A source i − m (m ≤ k_pos) moves forward onto i; a source i + m (m ≤ k_neg) backward.
    const int m0 = std::min(near_left[i] <= k_pos ? near_left[i] : big, near_right[i] <= k_neg ? near_right[i] : big);
    if (m0 >= big) continue;
    float best = in[i];
    for (int m = std::max(1, m0); m <= k_all; ++m) {
      const float t = tau[m];
      if (t >= best) break;
      if (m <= k_pos) {
        int src = i - m;
        if (src < 0) src += n;
        best = std::min(best, std::max(in[src], t));
      }
      if (m <= k_neg) {
        int src = i + m;
        if (src >= n) src -= n;
        best = std::min(best, std::max(in[src], t));
      }
    }
    out[i] = std::min(out[i], best);
  }
}

}  // namespace

//! Exact sweep about an arbitrary revolute axis via a polar table (docs/reachability.md (f)): the input
//! cubes and the stage's own points (balls of `point_radius`) enter every polar cell their
//! conservative footprint meets, each (ring, z') row is swept along the angle, and every occupied
//! polar cell marks every grid cell meeting its circumscribed ball.
void sweep_revolute_polar(WorkGrid& grid, const Sweep& j, const Points3& points, const std::vector<int>& ids,
                          const std::vector<double>& radius_of_point, double time_step) {
  PolarScratch& s = t_polar;
  const double h = grid.h();
  const Vec3& u = j.axis;
  // An orthonormal frame (e1, e2, u).
  const Vec3 e1 = (std::abs(u.x()) < 0.9 ? Vec3::UnitX() : Vec3::UnitY()).cross(u).normalized();
  const Vec3 e2 = u.cross(e1);
  // Half-extent of a cube along u and its radius about its centre's axis line.
  const double hz = 0.5 * h * (std::abs(u.x()) + std::abs(u.y()) + std::abs(u.z()));
  double min_us2 = 3.0;
  for (int c = 0; c < 8; ++c) {
    const double us = ((c & 1) ? 1 : -1) * u.x() + ((c & 2) ? 1 : -1) * u.y() + ((c & 4) ? 1 : -1) * u.z();
    min_us2 = std::min(min_us2, us * us);
  }
  const double r_perp = 0.5 * h * std::sqrt(std::max(0.0, 3.0 - min_us2)) + kEps;
  s.feet.clear();
  double z_min = std::numeric_limits<double>::infinity(), z_max = -z_min, rho_top = 0.0;
  auto add_foot = [&](const Vec3& p, double ext_z, double ext_r, float time) {
    const Vec3 w = p - j.origin;
    const double zc = w.dot(u), x = w.dot(e1), y = w.dot(e2);
    const double rho = std::sqrt(x * x + y * y);
    PolarScratch::Foot f;
    f.z_lo = zc - ext_z - kEps;
    f.z_hi = zc + ext_z + kEps;
    f.rho_lo = std::max(0.0, rho - ext_r);
    f.rho_hi = rho + ext_r;
    f.phi = std::atan2(y, x);
    f.half_angle = rho > ext_r ? std::asin(std::min(1.0, ext_r / rho)) + 1e-9 : -1.0;
    f.time = time;
    z_min = std::min(z_min, f.z_lo), z_max = std::max(z_max, f.z_hi), rho_top = std::max(rho_top, f.rho_hi);
    s.feet.push_back(f);
  };
  for (uint32_t index : grid.input_list()) add_foot(grid.centre(grid.cell(index)), hz, r_perp, grid.input_time(index));
  for (int i : ids) add_foot(points.row(i).transpose(), radius_of_point[i], radius_of_point[i] + kEps, 0.0f);
  if (s.feet.empty()) return;
  // Rings of width h (ring i has max(8, ⌈2π(i + 1)⌉) bins, ≤ h long at its outer radius), z' bins of h.
  const int n_rings = static_cast<int>(std::floor(rho_top / h)) + 1;
  const int z0 = static_cast<int>(std::floor(z_min / h)), n_z = static_cast<int>(std::floor(z_max / h)) - z0 + 1;
  s.ring_bins.resize(n_rings);
  s.ring_offset.assign(n_rings + 1, 0);
  for (int i = 0; i < n_rings; ++i) {
    s.ring_bins[i] = std::max(8, static_cast<int>(std::ceil(2.0 * kPi * (i + 1))));
    s.ring_offset[i + 1] = s.ring_offset[i] + s.ring_bins[i];
  }
  const std::size_t layer = static_cast<std::size_t>(s.ring_offset[n_rings]);
  const std::size_t table = layer * n_z;
  s.polar.assign(table, kInf);
  s.swept.assign(table, kInf);
  s.row_used.assign(static_cast<std::size_t>(n_rings) * n_z, 0);
  // Cartesian -> polar.
  for (const PolarScratch::Foot& f : s.feet) {
    const int zb0 = static_cast<int>(std::floor(f.z_lo / h)) - z0, zb1 = static_cast<int>(std::floor(f.z_hi / h)) - z0;
    const int r0 = static_cast<int>(std::floor(f.rho_lo / h)),
              r1 = std::min(n_rings - 1, static_cast<int>(std::floor(f.rho_hi / h)));
    for (int r = r0; r <= r1; ++r) {
      const int nb = s.ring_bins[r];
      int first = 0, count = nb;
      if (f.half_angle >= 0.0) {
        const double da = 2.0 * kPi / nb;
        const int b0 = static_cast<int>(std::floor((f.phi - f.half_angle + kPi) / da));
        const int b1 = static_cast<int>(std::floor((f.phi + f.half_angle + kPi) / da));
        first = ((b0 % nb) + nb) % nb;
        count = std::min(nb, b1 - b0 + 1);
      }
      for (int zb = zb0; zb <= zb1; ++zb) {
        s.row_used[zb * n_rings + r] = 1;
        float* ring = s.polar.data() + zb * layer + s.ring_offset[r];
        for (int b = first, k = 0; k < count; ++k, b = (b + 1 == nb ? 0 : b + 1)) ring[b] = std::min(ring[b], f.time);
      }
    }
  }
  // Bin centre directions.
  s.dir_cos.resize(layer);
  s.dir_sin.resize(layer);
  for (int r = 0; r < n_rings; ++r) {
    const int nb = s.ring_bins[r];
    for (int b = 0; b < nb; ++b) {
      const double a = -kPi + (b + 0.5) * 2.0 * kPi / nb;
      s.dir_cos[s.ring_offset[r] + b] = std::cos(a);
      s.dir_sin[s.ring_offset[r] + b] = std::sin(a);
    }
  }
  auto level = [time_step](double t) { return time_step > 0.0 ? std::floor(t / time_step) * time_step : t; };
  const double sign = 1.0;  // the frame (e1, e2, u) is right-handed: δ turns φ by +δ
  const double a_pos = sign * j.upper, a_neg = -sign * j.lower;
  s.near_left.resize(s.ring_bins.back());
  s.near_right.resize(s.ring_bins.back());
  for (int r = 0; r < n_rings; ++r) {
    const int nb = s.ring_bins[r];
    const double da = 2.0 * kPi / nb;
    const int k_pos = std::min(max_shift(a_pos, da), nb), k_neg = std::min(max_shift(a_neg, da), nb);
    const int k_all = std::max(k_pos, k_neg);
    s.tau.resize(k_all + 1);
    for (int k = 0; k <= k_all; ++k) s.tau[k] = time_down(level(std::max(0, k - 1) * da * j.inv_velocity));
    // Circumscribed ball of a polar cell about (ρ_mid, bin centre, z'_mid).
    const double rho0 = r * h, rho1 = (r + 1) * h, rho_mid = 0.5 * (rho0 + rho1), cd = std::cos(0.5 * da);
    const double d0 = rho0 * rho0 + rho_mid * rho_mid - 2.0 * rho0 * rho_mid * cd;
    const double d1 = rho1 * rho1 + rho_mid * rho_mid - 2.0 * rho1 * rho_mid * cd;
    const double radius = std::sqrt(std::max(d0, d1) + 0.25 * h * h) + kEps;
    const Vec3 extent = Vec3::Constant(radius);
    for (int zb = 0; zb < n_z; ++zb) {
      if (!s.row_used[zb * n_rings + r]) continue;
      const std::size_t off = zb * layer + s.ring_offset[r];
      float* out = s.swept.data() + off;
      cyclic_sweep_sparse(s.polar.data() + off, nb, k_pos, k_neg, s.tau.data(), s.near_left.data(), s.near_right.data(),
                          out);
      // Polar -> cartesian.
      const Vec3 axis_point = j.origin + ((z0 + zb + 0.5) * h) * u;
      for (int b = 0; b < nb; ++b) {
        if (!(out[b] < kInf)) continue;
        const Vec3 centre =
            axis_point + rho_mid * (s.dir_cos[s.ring_offset[r] + b] * e1 + s.dir_sin[s.ring_offset[r] + b] * e2);
        grid.mark(centre, extent, radius, Vec3i(-1, -1, -1), out[b]);
      }
    }
  }
}

}  // namespace closerange::reach::detail
