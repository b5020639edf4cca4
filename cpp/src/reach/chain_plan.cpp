//! The chain planner of (h) (docs/reachability.md): which exact stages towards the root run as one
//! chain on a tick grid (sweep_ticks.cpp), and how large that grid is.
#include "stage_plan.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <utility>

namespace closerange::reach::detail {

// From a motion swept aligned_exact, up through every parent that is swept aligned_exact too and has
// the previous one as its only child motion (so every input of the chain is there at its first
// stage); the chain's set goes to the parent above its last stage, or into the lattice at the root.
// Only motions from which every motion down to the root is swept aligned_exact: the times a chain
// floors then meet only the min and max of (e) (C(t) stays that of the float stages, times floored;
// a sampled stage would choose its boundary cells (c) by them).
TickChains plan_tick_chains(const std::vector<int>& parent, const std::vector<SweepKind>& kind,
                            const ReachabilityGrid::Config& config) {
  const std::size_t n_motions = parent.size();
  TickChains out;
  out.chain_of.assign(n_motions, -1);
  const double steps = config.time_step > 0.0 ? config.horizon / config.time_step : 1e9;  // ticks up to 254
  if (config.aligned_chain != AlignedChain::ticks || config.aligned_balls != AlignedBalls::cells || !(steps < 253.0)) {
    return out;
  }
  std::vector<int> children(n_motions, 0);
  for (std::size_t j = 0; j < n_motions; ++j) {
    if (parent[j] >= 0) ++children[parent[j]];
  }
  std::vector<uint8_t> exact_to_root(n_motions, 0);  // this motion and every one above it aligned_exact
  for (std::size_t j = n_motions; j-- > 0;) {
    exact_to_root[j] = kind[j] == SweepKind::aligned_exact && (parent[j] < 0 || exact_to_root[parent[j]]);
  }
  for (std::size_t j = 0; j < n_motions; ++j) {
    if (out.chain_of[j] >= 0 || !exact_to_root[j]) continue;
    std::vector<int> path{static_cast<int>(j)};
    for (int k = parent[j]; k >= 0 && children[k] == 1; k = parent[k]) path.push_back(k);
    for (int k : path) out.chain_of[k] = static_cast<int>(out.chains.size());
    out.chains.push_back(std::move(path));
  }
  return out;
}

// The chain's grid holds its input and every stage's own balls swept through the stages above: a
// box, and after a turn about a vertical axis the disc about it (a turn keeps every distance to the
// axis; the polar table reaches at most (1 + √2)·h beyond the farthest input cell; a shift along an
// axis at most h beyond its travel; an own ball's cells at most h beyond the ball).
std::optional<GridBox> chain_box(const Stages& stages, const std::vector<int>& chain, const std::vector<Entry>& cells,
                                 std::size_t max_cells) {
  const double h = stages.h;
  const Points3& points = stages.shapes.points;
  const std::vector<double>& radius_of_point = stages.shapes.radius;
  Bounds box = input_bounds(cells, stages.shapes, {}, h);
  bool disc = false;
  double cx = 0.0, cy = 0.0, radius = 0.0;
  const double cell_diag = std::sqrt(2.0) * h;
  for (std::size_t s = 0; s < chain.size(); ++s) {
    const int k = chain[s];
    const Sweep& sw = stages.sweeps[k];
    const std::vector<int>& own = stages.points_of[k];
    Bounds balls = input_bounds({}, stages.shapes, own, h);
    balls.grow(h);
    box.add(balls);
    if (box.empty()) continue;
    // The farthest distance in xy from (ox, oy) of the box's corners.
    auto box_reach = [&](double ox, double oy) {
      const double fx = std::max(std::abs(box.lo.x() - ox), std::abs(box.hi.x() - ox));
      const double fy = std::max(std::abs(box.lo.y() - oy), std::abs(box.hi.y() - oy));
      return std::sqrt(fx * fx + fy * fy);
    };
    if (disc) {
      for (int i : own) {
        radius = std::max(radius, std::hypot(points(i, 0) - cx, points(i, 1) - cy) + radius_of_point[i] + cell_diag);
      }
    }
    if (!sw.prismatic) {  // about z (aligned_exact)
      const double ox = sw.origin.x(), oy = sw.origin.y();
      double rho = box_reach(ox, oy);
      if (disc) rho = std::min(rho, std::hypot(ox - cx, oy - cy) + radius);
      if (s == 0) {  // the input itself: each cell's farthest corner, each ball's cells
        double r2 = 0.0;
        for (const Entry& e : cells) {
          const double x0 = e.cell.x() * h - ox, y0 = e.cell.y() * h - oy;
          const double fx = std::max(std::abs(x0), std::abs(x0 + h)), fy = std::max(std::abs(y0), std::abs(y0 + h));
          r2 = std::max(r2, fx * fx + fy * fy);
        }
        double exact = std::sqrt(r2);
        for (int i : own) {
          exact = std::max(exact, std::hypot(points(i, 0) - ox, points(i, 1) - oy) + radius_of_point[i] + cell_diag);
        }
        rho = std::min(rho, exact);
      }
      disc = true;
      cx = ox, cy = oy, radius = rho + 3.0 * h + kEps;
      box.lo.x() = cx - radius, box.hi.x() = cx + radius;
      box.lo.y() = cy - radius, box.hi.y() = cy + radius;
    } else {
      box = swept_bounds(box, sw);
      box.lo[sw.aligned] -= 2.0 * h;
      box.hi[sw.aligned] += 2.0 * h;
      if (sw.aligned != 2) disc = false;  // a shift along z keeps the disc
    }
  }
  if (box.empty()) return std::nullopt;
  return grid_box(box, h, h, max_cells);
}

}  // namespace closerange::reach::detail
