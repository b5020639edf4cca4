//! The stages of one sweep and the working grid of each (the plan of ReachabilityGrid::compute).
#include "stage_plan.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>
#include <utility>

namespace closerange::reach::detail {
namespace {

SweepKind kind_of(const Sweep& sw, const ReachabilityGrid::Config& config) {
  if (config.aligned_sweep == AlignedSweep::exact && sw.aligned >= 0 && (sw.prismatic || sw.aligned == 2)) {
    return SweepKind::aligned_exact;
  }
  if (!sw.prismatic && config.revolute_sweep == RevoluteSweep::polar) return SweepKind::polar;
  return SweepKind::sampled;
}

}  // namespace

double sweep_cell_edge(double r, double target) {
  if (!(target > 0.0)) target = r;  // 0: the lattice's own cell
  // The whole factor nearest to the target, ties towards the finer cell.
  if (target < r) return r / std::max(1.0, std::ceil(r / target - 0.5));
  return r * std::max(1.0, std::floor(target / r + 0.5 - 1e-9));
}

Stages plan_stages(const ReachabilityGrid::Config& config, double r, std::vector<Sweep> sweeps, std::vector<int> parent,
                   SweptShapes shapes) {
  Stages s;
  s.sweeps = std::move(sweeps);
  s.parent = std::move(parent);
  s.shapes = std::move(shapes);
  const std::size_t n_motions = s.sweeps.size();
  s.points_of.resize(n_motions);
  for (std::size_t i = 0; i < s.shapes.motion.size(); ++i) {
    (s.shapes.motion[i] < 0 ? s.fixed_points : s.points_of[s.shapes.motion[i]]).push_back(static_cast<int>(i));
  }
  s.kind.reserve(n_motions);
  for (const Sweep& sw : s.sweeps) s.kind.push_back(kind_of(sw, config));
  s.chains = plan_tick_chains(s.parent, s.kind, config);
  s.h = sweep_cell_edge(r, config.sweep_cell);
  s.step = config.step_fraction * s.h;
  return s;
}

Bounds swept_bounds(const Bounds& b, const Sweep& j) {
  Bounds out = b;
  if (b.empty()) return out;
  if (j.prismatic) {
    Bounds moved = b;
    moved.lo += (j.lower * j.axis).cwiseMin(j.upper * j.axis);
    moved.hi += (j.lower * j.axis).cwiseMax(j.upper * j.axis);
    out.add(moved);
    return out;
  }
  double rho_max = 0.0;
  Bounds foot;
  for (int corner = 0; corner < 8; ++corner) {
    const Vec3 p((corner & 1) ? b.hi.x() : b.lo.x(), (corner & 2) ? b.hi.y() : b.lo.y(),
                 (corner & 4) ? b.hi.z() : b.lo.z());
    const Vec3 w = p - j.origin;
    const double along = w.dot(j.axis);
    rho_max = std::max(rho_max, (w - along * j.axis).norm());
    foot.add(j.origin + along * j.axis);
  }
  const Vec3 ext = (Vec3::Ones() - j.axis.cwiseAbs2()).cwiseMax(0.0).cwiseSqrt() * rho_max;
  foot.lo -= ext;
  foot.hi += ext;
  out.add(foot);
  return out;
}

Bounds arc_bounds(const Bounds& b, const Sweep& j) {
  if (b.empty() || j.prismatic) return swept_bounds(b, j);
  // A turn by δ maps the box onto the hull of its turned corners, so the box turned through the interval
  // lies in the bounds of its corners' arcs. Corner p at δ: foot + cos δ·a + sin δ·(u × a), on each axis
  // k a sinusoid c_k + A_k·cos(δ − φ_k), at its ends or at an extremum δ = φ_k (+ π) inside the interval.
  auto inside = [&](double angle) {  // some angle + 2πm within [lower, upper]
    const double m = std::ceil((j.lower - angle) / (2.0 * kPi));
    return angle + 2.0 * kPi * m <= j.upper;
  };
  Bounds out = b;
  for (int corner = 0; corner < 8; ++corner) {
    const Vec3 p((corner & 1) ? b.hi.x() : b.lo.x(), (corner & 2) ? b.hi.y() : b.lo.y(),
                 (corner & 4) ? b.hi.z() : b.lo.z());
    const Vec3 w = p - j.origin;
    const Vec3 foot = j.origin + w.dot(j.axis) * j.axis;
    const Vec3 a = p - foot, perp = j.axis.cross(a);
    out.add(foot + std::cos(j.lower) * a + std::sin(j.lower) * perp);
    out.add(foot + std::cos(j.upper) * a + std::sin(j.upper) * perp);
    for (int k = 0; k < 3; ++k) {
      const double amplitude = std::hypot(a[k], perp[k]);
      if (!(amplitude > 0.0)) continue;
      const double peak = std::atan2(perp[k], a[k]);  // the largest coordinate at peak, the least at peak + π
      if (inside(peak)) out.hi[k] = std::max(out.hi[k], foot[k] + amplitude);
      if (inside(peak + kPi)) out.lo[k] = std::min(out.lo[k], foot[k] - amplitude);
    }
  }
  out.grow(kEps);  // (rounding of the turned corners)
  return out;
}

Bounds input_bounds(const std::vector<Entry>& cells, const SweptShapes& shapes, const std::vector<int>& ids, double h) {
  Bounds input;
  if (!cells.empty()) {
    // The least and greatest cell in whole numbers, scaled once: c ↦ c·h rounds monotonically, so
    // the same bounds as every cell's corners scaled (the largest part of this at fine lattices).
    Vec3i lo = cells.front().cell, hi = lo;
    for (const Entry& e : cells) {
      lo = lo.cwiseMin(e.cell);
      hi = hi.cwiseMax(e.cell);
    }
    input.add(lo.cast<double>() * h);
    input.add((hi + Vec3i::Ones()).cast<double>() * h);
  }
  for (int i : ids) {
    Bounds b;
    b.add(shapes.points.row(i).transpose());
    b.grow(shapes.radius[i]);
    input.add(b);
  }
  return input;
}

GridBox grid_box(Bounds swept, double margin, double h, std::size_t max_cells) {
  swept.grow(margin);
  GridBox box;
  double cells_total = 1.0;
  for (int a = 0; a < 3; ++a) {
    box.lo[a] = static_cast<int>(std::floor(swept.lo[a] / h)) - 1;
    const int hi = static_cast<int>(std::floor(swept.hi[a] / h)) + 1;
    box.dims[a] = hi - box.lo[a] + 1;
    cells_total *= box.dims[a];
  }
  if (cells_total > static_cast<double>(max_cells)) {
    std::ostringstream msg;
    msg << "reach: working grid of " << cells_total << " cells of " << h << " m exceeds max_cells " << max_cells
        << " (a set and its sweep span " << (swept.hi - swept.lo).transpose() << " m)";
    throw std::runtime_error(msg.str());
  }
  return box;
}

GridBox stage_box(const Stages& stages, const std::vector<Entry>& cells, const std::vector<int>& ids,
                  const Sweep* sweep, const ReachabilityGrid::Config& config) {
  // Conservative bounds of the input and of that input swept through a full turn (or the whole
  // travel), plus a margin for the marking's dilation: the polar sweep marks up to ~3 h beyond its
  // footprint, the others ~h + step.
  // A sampled stage marks balls about its samples' centres, all within its interval: the input's
  // bounds turned through the interval alone hold them (arc_bounds; a full turn for the others).
  const bool polar = sweep && !sweep->prismatic && config.revolute_sweep == RevoluteSweep::polar;
  const double margin = (polar ? 4.0 : 2.0) * stages.h + stages.step + kEps;
  const Bounds input = input_bounds(cells, stages.shapes, ids, stages.h);
  if (!sweep) return grid_box(input, margin, stages.h, config.max_cells);
  const bool sampled = kind_of(*sweep, config) == SweepKind::sampled;
  return grid_box(sampled ? arc_bounds(input, *sweep) : swept_bounds(input, *sweep), margin, stages.h,
                  config.max_cells);
}

}  // namespace closerange::reach::detail
