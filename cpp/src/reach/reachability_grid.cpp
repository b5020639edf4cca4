#include <closerange/reach/reachability_grid.hpp>

#include "stage_plan.hpp"
#include "sweep.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <optional>
#include <stdexcept>
#include <string>
#include <utility>

namespace closerange::reach {
using namespace detail;
namespace {

constexpr double kAlignedTol = 1e-12;  // an axis whose other components are below this is lattice-aligned
thread_local Scratch t_scratch;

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

//! members[i] = whether times[i] is finite, over the whole lattice (through restrict pointers: a loop
//! the compiler vectorises; through the vectors it reloads their bounds at every byte), for AVX2 and
//! the baseline (chosen at load time: 8 cells a compare instead of 4).
__attribute__((target_clones("avx2", "default"))) void mark_members(const float* __restrict times,
                                                                    uint8_t* __restrict members, std::size_t n) {
  for (std::size_t i = 0; i < n; ++i) members[i] = times[i] < kInf;
}

//! Collapse into the lattice: a lattice cell takes the least time of the internal cells (edge h,
//! aligned with it) meeting it.
void collapse_into_lattice(const std::vector<Entry>& roots, const Lattice& lattice, double h,
                           const LatticeTimes& into) {
  const double r = lattice.resolution();
  const int sub = static_cast<int>(std::lround(r / h));    // internal cells per lattice cell (h <= r)
  const int super = static_cast<int>(std::lround(h / r));  // lattice cells per internal cell (h >= r)
  for (const Entry& e : roots) {
    if (h <= r) {
      Vec3i cell;
      for (int a = 0; a < 3; ++a) {
        cell[a] = e.cell[a] >= 0 ? e.cell[a] / sub : -((-e.cell[a] + sub - 1) / sub);
      }
      if (lattice.contains(cell)) into.lower(lattice.index(cell), e.time);
    } else {
      const Vec3i first = e.cell * super;
      for (int z = 0; z < super; ++z) {
        for (int y = 0; y < super; ++y) {
          for (int x = 0; x < super; ++x) {
            const Vec3i cell = first + Vec3i(x, y, z);
            if (lattice.contains(cell)) into.lower(lattice.index(cell), e.time);
          }
        }
      }
    }
  }
}

//! Checks the points against their links.
void check_points(const Points3& points_base, const std::vector<int>& link_of_point) {
  const std::size_t n_points = static_cast<std::size_t>(points_base.rows());
  if (link_of_point.size() != n_points) {
    throw std::invalid_argument("link_of_point: length " + std::to_string(link_of_point.size()) +
                                " differs from the number of points " + std::to_string(n_points));
  }
  if (!points_base.allFinite()) throw std::invalid_argument("points_base: must be finite");
}

//! A working grid over `box` on this thread's scratch buffers.
WorkGrid work_grid(const Stages& stages, const GridBox& box) { return WorkGrid(stages.h, box.lo, box.dims, t_scratch); }

//! The stage of motion j (docs/reachability.md (b)–(f)): its subtree's `cells` (released here) and its
//! own balls swept by the motion's algorithm, appended to `out`.
void run_stage(const Stages& stages, const ReachabilityGrid::Config& config, std::size_t j, std::vector<Entry>& cells,
               std::vector<Entry>& out) {
  const Sweep& sw = stages.sweeps[j];
  const std::vector<int>& own = stages.points_of[j];
  const Points3& points = stages.shapes.points;
  const std::vector<double>& radius_of_point = stages.shapes.radius;
  WorkGrid grid = work_grid(stages, stage_box(stages, cells, own, &sw, config));
  for (const Entry& e : cells) grid.add_input(e);
  std::vector<Entry>().swap(cells);
  switch (stages.kind[j]) {
    case SweepKind::aligned_exact:
      if (config.aligned_balls == AlignedBalls::cells) {
        // The own balls as the cells they meet, at time 0, swept with the rest (docs (e)).
        for (int i : own) grid.add_ball_input(points.row(i).transpose(), radius_of_point[i], 0.0f);
      }
      if (sw.prismatic) {
        sweep_prismatic_exact(grid, sw);
      } else {
        sweep_revolute_z_exact(grid, sw);
      }
      if (config.aligned_balls == AlignedBalls::sampled) {
        sweep_balls(grid, sw, points, radius_of_point, own, stages.step, config.time_step);
      }
      break;
    case SweepKind::polar:
      for (uint32_t index : grid.input_list()) grid.mark_output(index, grid.input_time(index));  // δ = 0
      sweep_revolute_polar(grid, sw, points, own, radius_of_point, config.time_step);
      break;
    case SweepKind::sampled:
      // (own balls first: at time 0 they let more of the cubes' balls be skipped as already marked)
      grid.use_blocks();
      sweep_balls(grid, sw, points, radius_of_point, own, stages.step, config.time_step);
      sweep_cells_sampled(grid, sw, stages.step, config.time_step, config.sampled_cubes == SampledCubes::front);
      break;
  }
  grid.clear_input();
  if (grid.clipped()) throw std::runtime_error("reach: a sweep left its working grid (internal bounds error)");
  grid.take_output(out);
}

//! A chain of (h) on its tick grid: `cells` in, its set appended to `out` or, when `out` is null (the
//! chain at the root), min-assigned into `into` on `lattice`.
void run_chain(const Stages& stages, const ReachabilityGrid::Config& config, const std::vector<int>& chain,
               const std::vector<Entry>& cells, std::vector<Entry>* out, const Lattice& lattice,
               const LatticeTimes& into) {
  const std::optional<GridBox> box = chain_box(stages, chain, cells, config.max_cells);
  if (!box) return;
  std::vector<ChainStage> chain_stages;
  for (int k : chain) chain_stages.push_back(ChainStage{&stages.sweeps[k], &stages.points_of[k]});
  sweep_chain_ticks(cells, chain_stages, stages.shapes.points, stages.shapes.radius, stages.h, box->lo, box->dims,
                    tick_levels(config.time_step, config.horizon), lattice, into, out);
}

//! The balls that no motion moves, each as the cells it meets at time 0, appended to `out`.
void run_fixed(const Stages& stages, const ReachabilityGrid::Config& config, std::vector<Entry>& out) {
  WorkGrid grid = work_grid(stages, stage_box(stages, {}, stages.fixed_points, nullptr, config));
  for (int i : stages.fixed_points) {
    const double radius = stages.shapes.radius[i];
    grid.mark(stages.shapes.points.row(i).transpose(), Vec3::Constant(radius), radius, Vec3i(-1, -1, -1), 0.0f);
  }
  if (grid.clipped()) throw std::runtime_error("reach: a point left its working grid (internal bounds error)");
  grid.take_output(out);
}

//! Every stage from the leaves to the root, each handing its set to its parent's: the root's cells
//! (a chain at the root min-assigns its set into `into` on `lattice` itself).
std::vector<Entry> run_stages(const Stages& stages, const ReachabilityGrid::Config& config, const Lattice& lattice,
                              const LatticeTimes& into) {
  const std::size_t n_motions = stages.sweeps.size();
  std::vector<std::vector<Entry>> pending(n_motions);
  std::vector<Entry> roots;
  if (t_scratch.dirty) {  // an earlier call ended in an exception part-way
    std::fill(t_scratch.in.begin(), t_scratch.in.end(), kInf);
    std::fill(t_scratch.out.begin(), t_scratch.out.end(), kInf);
    std::fill(t_scratch.blocks.begin(), t_scratch.blocks.end(), kInf);
    std::fill(t_scratch.stale.begin(), t_scratch.stale.end(), uint8_t{1});
    t_scratch.in_list.clear();
    t_scratch.out_list.clear();
  }
  t_scratch.dirty = true;  // until the stages below leave every grid cell +inf again
  for (std::size_t j = 0; j < n_motions; ++j) {
    const int chain = stages.chains.chain_of[j];
    if (chain >= 0) {
      const std::vector<int>& motions = stages.chains.chains[chain];
      if (static_cast<int>(j) == motions.front()) {
        const int above = stages.parent[motions.back()];
        run_chain(stages, config, motions, pending[j], above >= 0 ? &pending[above] : nullptr, lattice, into);
      }
      std::vector<Entry>().swap(pending[j]);
      continue;
    }
    if (pending[j].empty() && stages.points_of[j].empty()) continue;
    const int parent = stages.parent[j];
    run_stage(stages, config, j, pending[j], parent >= 0 ? pending[parent] : roots);
  }
  if (!stages.fixed_points.empty()) run_fixed(stages, config, roots);
  t_scratch.dirty = false;
  return roots;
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

namespace {

//! C(t) of compute() min-assigned into `into` on `lattice` (every cell of it the unreached value at
//! first); returns the internal cell edge.
double sweep_into(const ReachabilityGrid::Config& config, const Lattice& lattice, const robot::RobotState& state,
                  const Points3& points_base, const std::vector<int>& link_of_point, const LatticeTimes& into) {
  check_points(points_base, link_of_point);
  const std::vector<int> motion_of_point = motions_of_points(state, link_of_point);
  std::vector<int> parent_of_motion;
  std::vector<Sweep> sweeps = prepare_all(state, config.horizon, parent_of_motion);
  // Small leaf subtrees (a hand's fingers) become grown balls on the joint above them (docs (g)).
  SweptShapes shapes = collapse_leaf_subtrees(parent_of_motion, sweeps, points_base, motion_of_point,
                                              config.point_radius, config.leaf_collapse);
  // Each motion's algorithm and own balls, the tick chains, the internal cell edge.
  const Stages stages =
      plan_stages(config, lattice.resolution(), std::move(sweeps), std::move(parent_of_motion), std::move(shapes));
  const std::vector<Entry> roots = run_stages(stages, config, lattice, into);
  collapse_into_lattice(roots, lattice, stages.h, into);
  return stages.h;
}

}  // namespace

ReachableSet ReachabilityGrid::compute(const Lattice& lattice, const robot::RobotState& state,
                                       const Points3& points_base, const std::vector<int>& link_of_point) const {
  ReachableSet result;
  result.dims = lattice.dims();
  result.min_time.assign(lattice.size(), kInf);
  result.sweep_cell =
      sweep_into(config_, lattice, state, points_base, link_of_point, LatticeTimes{result.min_time.data()});
  result.reachable.resize(lattice.size());
  mark_members(result.min_time.data(), result.reachable.data(), result.min_time.size());
  return result;
}

CompactReachableSet ReachabilityGrid::compute_compact(const Lattice& lattice, const robot::RobotState& state,
                                                      const Points3& points_base,
                                                      const std::vector<int>& link_of_point) const {
  CompactReachableSet result;
  result.dims = lattice.dims();
  result.tick = compact_tick_edge(config_.horizon);
  result.ticks.assign(lattice.size(), CompactReachableSet::kUnreachable);
  result.sweep_cell = sweep_into(config_, lattice, state, points_base, link_of_point,
                                 LatticeTimes{nullptr, result.ticks.data(), result.tick});
  return result;
}

}  // namespace closerange::reach
