//! The general sampled sweep of a shape about or along any joint (docs/reachability.md (b)–(d)).
#include "sweep.hpp"

#include <algorithm>
#include <cmath>

namespace closerange::reach::detail {

namespace {

//! The lower bound of |δ| / v over the samples' window [δ_{k−1}, δ_{k+1}] within [lower, upper].
double window_time(const Sweep& j, int k, int n, double piece) {
  const double lo = j.lower + std::max(0, k - 1) * piece, hi = j.lower + std::min(n, k + 1) * piece;
  return piece_time(lo, hi, j.inv_velocity);
}

//! Times floored to whole multiples of time_step (> 0; else unchanged): still lower bounds.
double level_of(double t, double time_step) { return time_step > 0.0 ? std::floor(t / time_step) * time_step : t; }

//! The samples k_first..k_last whose balls cover the pieces [δ_k, δ_{k+1}] (δ_k = lower + k·piece,
//! k = 0..n) that meet δ ≥ 0 (kPositive) or δ ≤ 0 (kNegative): a piece is covered by the balls at
//! both its ends (docs (b)). Rounding widens the range.
void sample_range(const Sweep& j, int n, double piece, int sides, int& k_first, int& k_last) {
  k_first = 0;
  k_last = n;
  if (sides == kBothSides || !(piece > 0.0)) return;
  const double zero = -j.lower / piece;  // δ = 0 at sample coordinate `zero`
  // Piece k meets δ ≥ 0 when (k + 1)·piece ≥ −lower; it meets δ ≤ 0 when k·piece ≤ −lower.
  if (!(sides & kNegative)) k_first = std::clamp(static_cast<int>(std::ceil(zero - 1.0 - 1e-9)), 0, n);
  if (!(sides & kPositive)) k_last = std::clamp(static_cast<int>(std::floor(zero + 1e-9)) + 1, 0, n);
}

//! What every shape swept by a joint whose interval is cut into n pieces shares, per sample
//! δ_k = lower + k·Δ (k = 0..n): the floored lower bound of |δ| / v over its window (window_time), and
//! about a revolute axis cos δ_k, sin δ_k and the half extents of the bounding box of a cube (half
//! edge `half`) turned by δ_k.
struct SampleTable {
  std::vector<double> window_level, cos, sin;
  std::vector<Vec3> cube_extent;
};
//! The tables of the joint swept last on this thread, by n.
struct SampleTables {
  Sweep joint;
  double half = 0.0, time_step = 0.0;
  std::vector<SampleTable> by_n;
};
thread_local SampleTables t_samples;

const SampleTable& sample_table(const Sweep& j, int n, double piece, double half, double time_step) {
  SampleTables& tables = t_samples;
  const Sweep& t = tables.joint;
  if (t.prismatic != j.prismatic || t.lower != j.lower || t.upper != j.upper || t.inv_velocity != j.inv_velocity ||
      t.axis != j.axis || tables.half != half || tables.time_step != time_step) {
    tables.joint = j;
    tables.half = half;
    tables.time_step = time_step;
    tables.by_n.clear();
  }
  if (tables.by_n.size() <= static_cast<std::size_t>(n)) tables.by_n.resize(static_cast<std::size_t>(n) + 1);
  SampleTable& a = tables.by_n[static_cast<std::size_t>(n)];
  if (!a.window_level.empty()) return a;
  const double ux = j.axis.x(), uy = j.axis.y(), uz = j.axis.z();
  for (int k = 0; k <= n; ++k) {
    a.window_level.push_back(level_of(window_time(j, k, n, piece), time_step));
    if (j.prismatic) continue;
    const double delta = j.lower + k * piece, c = std::cos(delta), s = std::sin(delta);
    a.cos.push_back(c);
    a.sin.push_back(s);
    // The cube turned by δ_k: R = c·I + s·[u]× + (1 − c)·u·uᵀ, row sums of |R| times h/2.
    const double oc = 1.0 - c;
    a.cube_extent.emplace_back(
        (std::abs(c + oc * ux * ux) + std::abs(oc * ux * uy - s * uz) + std::abs(oc * ux * uz + s * uy)) * half,
        (std::abs(oc * uy * ux + s * uz) + std::abs(c + oc * uy * uy) + std::abs(oc * uy * uz - s * ux)) * half,
        (std::abs(oc * uz * ux - s * uy) + std::abs(oc * uz * uy + s * ux) + std::abs(c + oc * uz * uz)) * half);
  }
  return a;
}

}  // namespace

//! Sweeps a shape through the joint's interval into the output grid (docs/reachability.md (b)): the
//! shape's centre at the samples δ_k = lower + k·Δ, k = 0..n, each marked as a ball of radius
//! √((radius + sag)² + (d/2)²) (d the chord between neighbouring samples, sag the arc's distance from
//! it) within the shape's bounding box at δ_k grown by its motion over one piece, timed by the
//! least |δ| over [δ_{k−1}, δ_{k+1}].
void sweep_shape(WorkGrid& grid, const Sweep& j, const Shape& shape, float time, double step, double time_step,
                 int sides) {
  // Times are floored to whole time steps (still lower bounds): equal neighbours need no sweep. The
  // float time of sample k: the floor of max(time, window_time) — the larger of the two floors (the
  // floor is monotone) — rounded down once per distinct level (consecutive samples share it), and
  // never below the shape's own time (a lower bound too): an inherited time stored just below its
  // level (time_down) would otherwise floor a whole step down (docs (d)).
  const double time_level = level_of(static_cast<double>(time), time_step);
  const SampleTable* table = nullptr;  // (set below, once n is known)
  double last_level = -1.0;
  float last_time = 0.0f;
  auto sample_time = [&](int k) {
    const double l = std::max(time_level, table->window_level[static_cast<std::size_t>(k)]);
    if (l != last_level) {
      last_level = l;
      last_time = std::max(time, time_down(l));
    }
    return last_time;
  };
  const double len = j.upper - j.lower;
  const double half = grid.half();
  Vec3i fixed(-1, -1, -1);
  if (j.prismatic) {
    if (shape.cube && j.aligned >= 0) {
      for (int a = 0; a < 3; ++a) {
        if (a != j.aligned) fixed[a] = shape.cell[a];
      }
    }
    const int n = std::max(1, static_cast<int>(std::ceil(len / step)));
    const double piece = len / n;
    int k_first = 0, k_last = n;
    sample_range(j, n, piece, sides, k_first, k_last);
    const Vec3 abs_axis = j.axis.cwiseAbs();
    const Vec3 e = (shape.cube ? Vec3::Constant(half) : Vec3::Constant(shape.radius)) + abs_axis * piece;
    const double radius = std::sqrt(shape.radius * shape.radius + 0.25 * piece * piece);
    table = &sample_table(j, n, piece, half, time_step);
    for (int k = k_first; k <= k_last; ++k) {
      grid.mark(shape.centre + (j.lower + k * piece) * j.axis, e, radius, fixed, sample_time(k));
    }
    return;
  }
  // Revolute.
  if (shape.cube && j.aligned >= 0) fixed[j.aligned] = shape.cell[j.aligned];
  const Vec3 w = shape.centre - j.origin;
  const double along = w.dot(j.axis);
  const Vec3 radial = w - along * j.axis;
  const Vec3 perp = j.axis.cross(radial);
  const Vec3 foot = j.origin + along * j.axis;
  const double rho = radial.norm();
  // A point of the shape is at most this far from the axis.
  const double rho_shape = rho + (shape.cube ? shape.radius : 0.0);
  // Chords of at most `step`, and pieces of at most a quarter turn (the sag bound needs Δ ≤ π).
  const int n =
      std::max({1, static_cast<int>(std::ceil(len * rho / step)), static_cast<int>(std::ceil(len / (0.5 * kPi)))});
  const double piece = len / n;
  const double disp = piece * rho_shape;  // largest displacement of a shape point over one piece
  const Vec3 disp_axis = (Vec3::Ones() - j.axis.cwiseAbs2()).cwiseMax(0.0).cwiseSqrt() * disp;
  const double chord = 2.0 * rho * std::sin(0.5 * piece), sag = rho * (1.0 - std::cos(0.5 * piece));
  const double radius = std::sqrt((shape.radius + sag) * (shape.radius + sag) + 0.25 * chord * chord);
  int k_first = 0, k_last = n;
  sample_range(j, n, piece, sides, k_first, k_last);
  // The shape's bounding box at every sample from k_first − 1 to k_last + 1 (within 0..n): a point
  // swept during a piece lies, on each axis a, between its coordinates at the piece's two ends or
  // beyond them by at most its arc's sag along a, ρ_p·(1 − cos(Δ/2))·√(1 − u_a²) (docs (b)).
  const int k0 = std::max(0, k_first - 1), k1 = std::min(n, k_last + 1);
  table = &sample_table(j, n, piece, half, time_step);
  const SampleTable& angles = *table;
  // The centre and the half extents of the shape's bounding box at the next sample; advances.
  int next_k = k0;
  auto next_box = [&](Vec3& centre, Vec3& e) {
    centre = foot + angles.cos[next_k] * radial + angles.sin[next_k] * perp;
    e = shape.cube ? angles.cube_extent[next_k] : Vec3::Constant(shape.radius);
    ++next_k;
  };
  // (a ball's points stay within its radius of the centre: the centre's sag)
  const Vec3 sag_axis = (Vec3::Ones() - j.axis.cwiseAbs2()).cwiseMax(0.0).cwiseSqrt() *
                        ((shape.cube ? rho_shape : rho) * (1.0 - std::cos(0.5 * piece)));
  Vec3 centre, e, next_centre = Vec3::Zero(), next_e = Vec3::Zero();
  next_box(centre, e);
  Vec3 prev_lo = centre - e, prev_hi = centre + e;  // (the box at k − 1 when k > k0)
  if (k0 < k_first) {
    next_box(centre, e);
  }
  for (int k = k_first; k <= k_last; ++k) {
    const Vec3 lo_k = centre - e, hi_k = centre + e;
    // Within the box at δ_k grown by one piece's motion (disp_axis), and within the hull of the boxes
    // at δ_{k−1}, δ_k, δ_{k+1} grown by the sag: both hold what is swept over the two pieces.
    Vec3 lo = k > k0 ? lo_k.cwiseMin(prev_lo) : lo_k, hi = k > k0 ? hi_k.cwiseMax(prev_hi) : hi_k;
    if (k < k1) {
      next_box(next_centre, next_e);
      lo = lo.cwiseMin(next_centre - next_e);
      hi = hi.cwiseMax(next_centre + next_e);
    }
    lo = (lo - sag_axis).cwiseMax(lo_k - disp_axis);
    hi = (hi + sag_axis).cwiseMin(hi_k + disp_axis);
    grid.mark_in_box(centre, lo, hi, radius, fixed, sample_time(k));
    prev_lo = lo_k;
    prev_hi = hi_k;
    centre = next_centre;
    e = next_e;
  }
}

int front_sides(const WorkGrid& grid, const Sweep& j, const Vec3i& c, float t, const bool axes[3]) {
  int sides = 0;
  const double half = grid.half();
  const Vec3 w0 = grid.centre(c) - j.origin;
  const Vec3& u = j.axis;
  for (int a = 0; a < 3; ++a) {
    if (!axes[a]) continue;
    const int b = (a + 1) % 3, e = (a + 2) % 3;
    for (int side = -1; side <= 1; side += 2) {
      if (!(grid.neighbour_time(c, a, side) > t)) continue;
      // The velocity's component along the face's outward normal n = side·e_a, over the face:
      // revolute (u × (q − o))·n, linear in q, so its extremes are g ± spread; prismatic u·n.
      double g = side * u[a], spread = 0.0;
      if (!j.prismatic) {
        Vec3 w = w0;
        w[a] += side * half;
        g = side * (u[b] * w[e] - u[e] * w[b]);
        spread = half * (std::abs(u[b]) + std::abs(u[e]));
      }
      if (g + spread >= -kEps) sides |= kPositive;
      if (g - spread <= kEps) sides |= kNegative;
      if (sides == kBothSides) return sides;
    }
  }
  return sides;
}

namespace {

//! The input cells in order of their time, when they have at most 64 distinct times (times floored to
//! time steps); else in the list's order.
std::vector<uint32_t> by_time(const WorkGrid& grid) {
  const std::vector<uint32_t>& list = grid.input_list();
  std::vector<float> times;
  for (uint32_t index : list) {
    const float t = grid.input_time(index);
    if (std::find(times.begin(), times.end(), t) != times.end()) continue;
    if (times.size() == 64) return list;
    times.push_back(t);
  }
  std::sort(times.begin(), times.end());
  std::vector<std::size_t> start(times.size() + 1, 0);
  std::vector<uint8_t> level(list.size());
  for (std::size_t i = 0; i < list.size(); ++i) {
    const float t = grid.input_time(list[i]);
    level[i] = static_cast<uint8_t>(std::lower_bound(times.begin(), times.end(), t) - times.begin());
    ++start[level[i] + 1];
  }
  for (std::size_t l = 1; l < start.size(); ++l) start[l] += start[l - 1];
  std::vector<uint32_t> order(list.size());
  for (std::size_t i = 0; i < list.size(); ++i) order[start[level[i]]++] = list[i];
  return order;
}

}  // namespace

void sweep_cells_sampled(WorkGrid& grid, const Sweep& j, double step, double time_step, bool front) {
  bool axes[3] = {true, true, true};
  if (j.aligned >= 0) {
    for (int a = 0; a < 3; ++a) axes[a] = j.prismatic ? (a == j.aligned) : (a != j.aligned);
  }
  // Every cell at δ = 0 first, then the cubes from the earliest time: the more output cells already
  // hold their least time, the more balls WorkGrid::use_blocks skips (the result does not depend on
  // the order: each cell keeps the least time marked).
  for (uint32_t index : grid.input_list()) grid.mark_output(index, grid.input_time(index));
  for (uint32_t index : by_time(grid)) {
    const float t = grid.input_time(index);
    const Vec3i c = grid.cell(index);
    // docs/reachability.md (c) and (c')
    const int sides = front ? front_sides(grid, j, c, t, axes) : (grid.on_boundary(c, t, axes) ? kBothSides : 0);
    if (sides == 0) continue;
    sweep_shape(grid, j, Shape{grid.centre(c), true, grid.half_diag(), c}, t, step, time_step, sides);
  }
}

void sweep_balls(WorkGrid& grid, const Sweep& j, const Points3& centres, const std::vector<double>& radius,
                 const std::vector<int>& ids, double step, double time_step) {
  for (int i : ids) {
    sweep_shape(grid, j, Shape{centres.row(i).transpose(), false, radius[i], Vec3i::Zero()}, 0.0f, step, time_step);
  }
}

}  // namespace closerange::reach::detail
