#include <closerange/reach/reachability_grid.hpp>

#include "sweep.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <sstream>
#include <stdexcept>
#include <string>

namespace closerange::reach {
using namespace detail;
namespace {

constexpr double kAlignedTol = 1e-12;  // an axis whose other components are below this is lattice-aligned
thread_local Scratch t_scratch;

//! Conservative bounds of the set `b` swept by joint j (a full turn for a revolute joint).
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

std::string joint_label(const robot::JointMotion& m, std::size_t j) {
  return "motion " + std::to_string(j) + (m.name.empty() ? std::string() : " (" + m.name + ")");
}

Sweep prepare(const robot::JointMotion& m, std::size_t j, double horizon) {
  const std::string label = joint_label(m, j);
  if (!m.axis_base.allFinite() || m.axis_base.norm() < 1e-9) {
    throw std::invalid_argument("state.motions: " + label + ": axis_base must be a finite non-zero vector");
  }
  if (!m.origin_base.allFinite())
    throw std::invalid_argument("state.motions: " + label + ": origin_base must be finite");
  if (!(m.max_velocity > 0.0)) {
    throw std::invalid_argument("state.motions: " + label + ": max_velocity must be positive");
  }
  if (std::isnan(m.lower_delta) || std::isnan(m.upper_delta)) {
    throw std::invalid_argument("state.motions: " + label + ": lower_delta / upper_delta must not be NaN");
  }
  Sweep s;
  s.prismatic = m.prismatic;
  s.axis = m.axis_base.normalized();
  for (int a = 0; a < 3; ++a) {
    if (std::abs(s.axis[(a + 1) % 3]) < kAlignedTol && std::abs(s.axis[(a + 2) % 3]) < kAlignedTol) {
      s.aligned = a;
      const double sign = s.axis[a] < 0 ? -1.0 : 1.0;
      s.axis = Vec3::Zero();
      s.axis[a] = sign;
    }
  }
  s.origin = m.origin_base;
  const double reach = m.max_velocity * horizon;  // +inf for an infinite velocity
  s.lower = std::min(0.0, std::max(m.lower_delta, -reach));
  s.upper = std::max(0.0, std::min(m.upper_delta, reach));
  s.inv_velocity = std::isinf(m.max_velocity) ? 0.0 : 1.0 / m.max_velocity;
  if (!s.prismatic && s.lower <= -kPi && s.upper >= kPi) {
    // A full turn: every angle θ in [−π, π] is reached first with |δ| = |θ|.
    s.lower = -kPi;
    s.upper = kPi;
  }
  if (!std::isfinite(s.lower) || !std::isfinite(s.upper)) {
    throw std::invalid_argument("state.motions: " + label +
                                ": unbounded reachable interval (no finite velocity and no limit)");
  }
  return s;
}

//! Which motion moves each point (−1: none), checked against the state.
std::vector<int> motions_of_points(const robot::RobotState& state, const std::vector<int>& link_of_point) {
  const std::size_t n_points = link_of_point.size(), n_motions = state.motions.size();
  std::vector<int> motion_of_point(n_points, -1);
  for (std::size_t i = 0; i < n_points; ++i) {
    const int link = link_of_point[i];
    if (link < 0 || static_cast<std::size_t>(link) >= state.link_motion.size()) {
      throw std::invalid_argument("link_of_point: link " + std::to_string(link) + " of point " + std::to_string(i) +
                                  " outside state.link_motion (" + std::to_string(state.link_motion.size()) +
                                  " links)");
    }
    const int motion = state.link_motion[link];
    if (motion < -1 || motion >= static_cast<int>(n_motions)) {
      throw std::invalid_argument("state.link_motion: link " + std::to_string(link) + " names motion " +
                                  std::to_string(motion) + " of " + std::to_string(n_motions));
    }
    motion_of_point[i] = motion;
  }
  return motion_of_point;
}

//! Every motion prepared for sweeping, checked; parent_of_motion[j] its parent_joint.
std::vector<Sweep> prepare_all(const robot::RobotState& state, double horizon, std::vector<int>& parent_of_motion) {
  const std::size_t n_motions = state.motions.size();
  std::vector<Sweep> sweeps;
  parent_of_motion.assign(n_motions, -1);
  sweeps.reserve(n_motions);
  for (std::size_t j = 0; j < n_motions; ++j) {
    const int parent = state.motions[j].parent_joint;
    if (parent != -1 && (parent <= static_cast<int>(j) || parent >= static_cast<int>(n_motions))) {
      throw std::invalid_argument("state.motions: " + joint_label(state.motions[j], j) + ": parent_joint " +
                                  std::to_string(parent) + " must come later (leaves to root) or be -1");
    }
    parent_of_motion[j] = parent;
    sweeps.push_back(prepare(state.motions[j], j, horizon));
  }
  return sweeps;
}

//! Collapse into the lattice: a lattice cell takes the least time of the internal cells (edge h,
//! aligned with it) meeting it.
void collapse_into_lattice(const std::vector<Entry>& roots, const Lattice& lattice, double h, ReachableSet& result) {
  const double r = lattice.resolution();
  const int sub = static_cast<int>(std::lround(r / h));    // internal cells per lattice cell (h <= r)
  const int super = static_cast<int>(std::lround(h / r));  // lattice cells per internal cell (h >= r)
  for (const Entry& e : roots) {
    if (h <= r) {
      Vec3i cell;
      for (int a = 0; a < 3; ++a) {
        cell[a] = e.cell[a] >= 0 ? e.cell[a] / sub : -((-e.cell[a] + sub - 1) / sub);
      }
      if (!lattice.contains(cell)) continue;
      float& m = result.min_time[lattice.index(cell)];
      m = std::min(m, e.time);
    } else {
      const Vec3i first = e.cell * super;
      for (int z = 0; z < super; ++z) {
        for (int y = 0; y < super; ++y) {
          for (int x = 0; x < super; ++x) {
            const Vec3i cell = first + Vec3i(x, y, z);
            if (!lattice.contains(cell)) continue;
            float& m = result.min_time[lattice.index(cell)];
            m = std::min(m, e.time);
          }
        }
      }
    }
  }
}

//! Which algorithm sweeps joint j's accumulated cells.
enum class SweepKind { aligned_exact, polar, sampled };
SweepKind kind_of(const Sweep& sw, const ReachabilityGrid::Config& config) {
  if (config.aligned_sweep == AlignedSweep::exact && sw.aligned >= 0 && (sw.prismatic || sw.aligned == 2)) {
    return SweepKind::aligned_exact;
  }
  if (!sw.prismatic && config.revolute_sweep == RevoluteSweep::polar) return SweepKind::polar;
  return SweepKind::sampled;
}

}  // namespace

std::size_t ReachableSet::count() const { return closerange::count(reachable); }

ReachabilityGrid::ReachabilityGrid(const Config& config) : config_(config) {
  auto bad = [](const char* field, const char* what) {
    throw std::invalid_argument(std::string("ReachabilityGrid.Config.") + field + ": " + what);
  };
  if (!(config.horizon > 0.0) || !std::isfinite(config.horizon)) bad("horizon", "must be positive and finite (s)");
  if (!(config.point_radius >= 0.0) || !std::isfinite(config.point_radius)) {
    bad("point_radius", "must be non-negative and finite (m)");
  }
  if (!(config.sweep_cell >= 0.0) || !std::isfinite(config.sweep_cell)) {
    bad("sweep_cell", "must be non-negative (m; 0 = the lattice resolution)");
  }
  if (!(config.step_fraction > 0.0) || !(config.step_fraction <= 4.0)) bad("step_fraction", "must be in (0, 4]");
  if (!(config.time_step >= 0.0) || !std::isfinite(config.time_step)) bad("time_step", "must be non-negative (s)");
  if (!(config.leaf_collapse >= 0.0) || !std::isfinite(config.leaf_collapse)) {
    bad("leaf_collapse", "must be non-negative and finite (m; 0 = sweep every joint)");
  }
  if (config.max_cells == 0 || config.max_cells > (std::size_t{1} << 32)) bad("max_cells", "must be in [1, 2^32]");
}

ReachableSet ReachabilityGrid::compute(const Lattice& lattice, const robot::RobotState& state,
                                       const Points3& points_base, const std::vector<int>& link_of_point) const {
  const std::size_t n_points = static_cast<std::size_t>(points_base.rows());
  if (link_of_point.size() != n_points) {
    throw std::invalid_argument("link_of_point: length " + std::to_string(link_of_point.size()) +
                                " differs from the number of points " + std::to_string(n_points));
  }
  if (!points_base.allFinite()) throw std::invalid_argument("points_base: must be finite");
  const std::size_t n_motions = state.motions.size();
  const std::vector<int> motion_of_point = motions_of_points(state, link_of_point);
  std::vector<int> parent_of_motion;
  const std::vector<Sweep> sweeps = prepare_all(state, config_.horizon, parent_of_motion);
  // Small leaf subtrees (a hand's fingers) become grown balls on the joint above them.
  const SweptShapes shapes = collapse_leaf_subtrees(parent_of_motion, sweeps, points_base, motion_of_point,
                                                    config_.point_radius, config_.leaf_collapse);
  const Points3& points = shapes.points;
  const std::vector<double>& radius_of_point = shapes.radius;
  std::vector<std::vector<int>> points_of(n_motions);
  std::vector<int> fixed_points;
  for (std::size_t i = 0; i < shapes.motion.size(); ++i) {
    (shapes.motion[i] < 0 ? fixed_points : points_of[shapes.motion[i]]).push_back(static_cast<int>(i));
  }

  // Internal cell edge h, aligned with the lattice.
  const double r = lattice.resolution();
  double h = r;
  // The whole factor nearest to the target, ties towards the finer cell.
  const double target = config_.sweep_cell > 0.0 ? config_.sweep_cell : r;  // 0: the lattice's own cell
  if (target < r) {
    h = r / std::max(1.0, std::ceil(r / target - 0.5));
  } else {
    h = r * std::max(1.0, std::floor(target / r + 0.5 - 1e-9));
  }
  const double step = config_.step_fraction * h;

  ReachableSet result;
  result.sweep_cell = h;
  result.dims = lattice.dims();
  result.min_time.assign(lattice.size(), kInf);
  result.reachable.assign(lattice.size(), 0);

  // The cells [lo, lo + dims) at edge h holding `swept`, grown by `margin`; throws beyond max_cells.
  auto grid_box = [&](Bounds swept, double margin, Vec3i& lo, Vec3i& dims) {
    swept.grow(margin);
    double cells_total = 1.0;
    for (int a = 0; a < 3; ++a) {
      lo[a] = static_cast<int>(std::floor(swept.lo[a] / h)) - 1;
      const int hi = static_cast<int>(std::floor(swept.hi[a] / h)) + 1;
      dims[a] = hi - lo[a] + 1;
      cells_total *= dims[a];
    }
    if (cells_total > static_cast<double>(config_.max_cells)) {
      std::ostringstream msg;
      msg << "reach: working grid of " << cells_total << " cells of " << h << " m exceeds max_cells "
          << config_.max_cells << " (a set and its sweep span " << (swept.hi - swept.lo).transpose() << " m)";
      throw std::runtime_error(msg.str());
    }
  };
  // Bounds of a stage's input: its cells and its own balls.
  auto input_bounds = [&](const std::vector<Entry>& cells, const std::vector<int>& ids) {
    Bounds input;
    for (const Entry& e : cells) {
      input.add(e.cell.cast<double>() * h);
      input.add((e.cell + Vec3i::Ones()).cast<double>() * h);
    }
    for (int i : ids) {
      Bounds b;
      b.add(points.row(i).transpose());
      b.grow(radius_of_point[i]);
      input.add(b);
    }
    return input;
  };
  // Each stage gets its own working grid: conservative bounds of its input and of that input swept
  // through a full turn (or the whole travel), plus a margin for the marking's dilation.
  auto stage_grid = [&](const std::vector<Entry>& cells, const std::vector<int>& ids, const Sweep* sweep) {
    // The polar sweep marks up to ~3 h beyond its footprint, the others ~h + step.
    const bool polar = sweep && !sweep->prismatic && config_.revolute_sweep == RevoluteSweep::polar;
    const double margin = (polar ? 4.0 : 2.0) * h + step + kEps;
    const Bounds input = input_bounds(cells, ids);
    Vec3i lo, dims;
    grid_box(sweep ? swept_bounds(input, *sweep) : input, margin, lo, dims);
    return WorkGrid(h, lo, dims, t_scratch);
  };

  // Chains of exact stages on one tick grid each (docs (h)): from a motion swept aligned_exact, up
  // through every parent that is swept aligned_exact too and has the previous one as its only child
  // motion (so every input of the chain is there at its first stage); the chain's set goes to the
  // parent above its last stage, or into the lattice at the root. Only motions from which every
  // motion down to the root is swept aligned_exact: the times a chain floors then meet only the min
  // and max of (e) (C(t) stays that of the float stages, times floored; a sampled stage would choose
  // its boundary cells (c) by them).
  std::vector<std::vector<int>> chains;
  std::vector<int> chain_of(n_motions, -1);
  const double steps = config_.time_step > 0.0 ? config_.horizon / config_.time_step : 1e9;  // ticks up to 254
  if (config_.aligned_chain == AlignedChain::ticks && config_.aligned_balls == AlignedBalls::cells && steps < 253.0) {
    std::vector<int> children(n_motions, 0);
    for (std::size_t j = 0; j < n_motions; ++j) {
      if (parent_of_motion[j] >= 0) ++children[parent_of_motion[j]];
    }
    std::vector<uint8_t> exact_to_root(n_motions, 0);  // this motion and every one above it aligned_exact
    for (std::size_t j = n_motions; j-- > 0;) {
      const int parent = parent_of_motion[j];
      exact_to_root[j] =
          kind_of(sweeps[j], config_) == SweepKind::aligned_exact && (parent < 0 || exact_to_root[parent]);
    }
    for (std::size_t j = 0; j < n_motions; ++j) {
      if (chain_of[j] >= 0 || !exact_to_root[j]) continue;
      std::vector<int> path{static_cast<int>(j)};
      for (int k = parent_of_motion[j]; k >= 0 && children[k] == 1; k = parent_of_motion[k]) {
        path.push_back(k);
      }
      for (int k : path) chain_of[k] = static_cast<int>(chains.size());
      chains.push_back(std::move(path));
    }
  }
  // The chain's grid holds its input and every stage's own balls swept through the stages above:
  // a box, and after a turn about a vertical axis the disc about it (a turn keeps every distance to
  // the axis; the polar table reaches at most (1 + √2)·h beyond the farthest input cell; a shift
  // along an axis at most h beyond its travel; an own ball's cells at most h beyond the ball).
  auto run_chain = [&](const std::vector<int>& chain, const std::vector<Entry>& cells, std::vector<Entry>* out) {
    Bounds box = input_bounds(cells, {});
    bool disc = false;
    double cx = 0.0, cy = 0.0, radius = 0.0;
    const double cell_diag = std::sqrt(2.0) * h;
    std::vector<ChainStage> stages;
    for (std::size_t s = 0; s < chain.size(); ++s) {
      const int k = chain[s];
      const Sweep& sw = sweeps[k];
      stages.push_back(ChainStage{&sw, &points_of[k]});
      Bounds balls = input_bounds({}, points_of[k]);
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
        for (int i : points_of[k]) {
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
          for (int i : points_of[k]) {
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
    if (box.empty()) return;
    Vec3i lo, dims;
    grid_box(box, h, lo, dims);
    sweep_chain_ticks(cells, stages, points, radius_of_point, h, lo, dims,
                      tick_levels(config_.time_step, config_.horizon), lattice, result.min_time, out);
  };

  std::vector<std::vector<Entry>> pending(n_motions);
  std::vector<Entry> roots;
  if (t_scratch.dirty) {  // an earlier call ended in an exception part-way
    std::fill(t_scratch.in.begin(), t_scratch.in.end(), kInf);
    std::fill(t_scratch.out.begin(), t_scratch.out.end(), kInf);
    t_scratch.in_list.clear();
    t_scratch.out_list.clear();
  }
  t_scratch.dirty = true;  // until the stages below leave every grid cell +inf again
  for (std::size_t j = 0; j < n_motions; ++j) {
    const Sweep& sw = sweeps[j];
    if (chain_of[j] >= 0) {
      const std::vector<int>& chain = chains[chain_of[j]];
      if (static_cast<int>(j) == chain.front()) {
        const int above = parent_of_motion[chain.back()];
        run_chain(chain, pending[j], above >= 0 ? &pending[above] : nullptr);
      }
      std::vector<Entry>().swap(pending[j]);
      continue;
    }
    if (pending[j].empty() && points_of[j].empty()) continue;
    WorkGrid grid = stage_grid(pending[j], points_of[j], &sw);
    for (const Entry& e : pending[j]) grid.add_input(e);
    std::vector<Entry>().swap(pending[j]);
    switch (kind_of(sw, config_)) {
      case SweepKind::aligned_exact:
        if (config_.aligned_balls == AlignedBalls::cells) {
          // The own balls as the cells they meet, at time 0, swept with the rest (docs (e)).
          for (int i : points_of[j]) grid.add_ball_input(points.row(i).transpose(), radius_of_point[i], 0.0f);
        }
        if (sw.prismatic) {
          sweep_prismatic_exact(grid, sw);
        } else {
          sweep_revolute_z_exact(grid, sw);
        }
        if (config_.aligned_balls == AlignedBalls::sampled) {
          sweep_balls(grid, sw, points, radius_of_point, points_of[j], step, config_.time_step);
        }
        break;
      case SweepKind::polar:
        for (uint32_t index : grid.input_list()) grid.mark_output(index, grid.input_time(index));  // δ = 0
        sweep_revolute_polar(grid, sw, points, points_of[j], radius_of_point, config_.time_step);
        break;
      case SweepKind::sampled:
        sweep_cells_sampled(grid, sw, step, config_.time_step, config_.sampled_cubes == SampledCubes::front);
        sweep_balls(grid, sw, points, radius_of_point, points_of[j], step, config_.time_step);
        break;
    }
    grid.clear_input();
    if (grid.clipped()) throw std::runtime_error("reach: a sweep left its working grid (internal bounds error)");
    const int parent = state.motions[j].parent_joint;
    grid.take_output(parent >= 0 ? pending[parent] : roots);
  }
  if (!fixed_points.empty()) {
    WorkGrid grid = stage_grid({}, fixed_points, nullptr);
    for (int i : fixed_points) {
      grid.mark(points.row(i).transpose(), Vec3::Constant(radius_of_point[i]), radius_of_point[i], Vec3i(-1, -1, -1),
                0.0f);
    }
    if (grid.clipped()) throw std::runtime_error("reach: a point left its working grid (internal bounds error)");
    grid.take_output(roots);
  }
  t_scratch.dirty = false;

  collapse_into_lattice(roots, lattice, h, result);
  // (through restrict pointers: a loop the compiler vectorises; through the vectors it reloads their
  // bounds at every byte)
  const float* __restrict times = result.min_time.data();
  uint8_t* __restrict members = result.reachable.data();
  for (std::size_t i = 0, n = result.min_time.size(); i < n; ++i) members[i] = times[i] < kInf;
  return result;
}

}  // namespace closerange::reach
