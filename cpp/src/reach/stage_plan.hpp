#pragma once
//! The stages of one sweep of C(t) (ReachabilityGrid::compute): which algorithm sweeps each motion,
//! which motions run as one chain on a tick grid (docs/reachability.md (h)), and how large each
//! stage's working grid is. Private to cpp/src/reach.
#include <closerange/reach/reachability_grid.hpp>

#include "sweep.hpp"

#include <cstddef>
#include <optional>
#include <vector>

namespace closerange::reach::detail {

//! Which algorithm sweeps a motion's accumulated cells.
enum class SweepKind { aligned_exact, polar, sampled };

//! The cells [lo, lo + dims) at edge h of a working grid.
struct GridBox {
  Vec3i lo, dims;
};

//! Chains of AlignedSweep::exact stages, each swept on one tick grid (docs (h)).
struct TickChains {
  std::vector<std::vector<int>> chains;  //!< the motions of each chain, leaf-most first
  std::vector<int> chain_of;             //!< per motion its chain, −1 for none
};

//! The plan of one sweep: the prepared motions, the balls each sweeps, and how.
struct Stages {
  std::vector<Sweep> sweeps;                //!< per motion, leaves to root
  std::vector<int> parent;                  //!< per motion its parent_joint, −1 at the root
  SweptShapes shapes;                       //!< the balls, after collapse_leaf_subtrees
  std::vector<std::vector<int>> points_of;  //!< per motion its own balls (indices into shapes)
  std::vector<int> fixed_points;            //!< the balls that no motion moves
  std::vector<SweepKind> kind;              //!< per motion its algorithm
  TickChains chains;                        //!< the motions swept on tick grids
  double h = 0.0;                           //!< [m] internal cell edge, aligned with the lattice
  double step = 0.0;                        //!< [m] largest chord of a swept centre between samples
};

//! The stages of `sweeps` (parent[j] the parent_joint of motion j) sweeping `shapes` on a lattice
//! of resolution r [m] under `config`.
Stages plan_stages(const ReachabilityGrid::Config& config, double r, std::vector<Sweep> sweeps, std::vector<int> parent,
                   SweptShapes shapes);

//! The internal cell edge for lattice resolution r and a target edge (0: r): r times or divided by
//! the whole number nearest to target / r, ties towards the finer cell.
double sweep_cell_edge(double r, double target);

//! The chains of (h) when `config` takes them (AlignedChain::ticks, AlignedBalls::cells, horizon /
//! time_step below 253), else none; kind[j] is motion j's algorithm.
TickChains plan_tick_chains(const std::vector<int>& parent, const std::vector<SweepKind>& kind,
                            const ReachabilityGrid::Config& config);

//! Conservative bounds of the set `b` swept by joint j (a full turn for a revolute joint).
Bounds swept_bounds(const Bounds& b, const Sweep& j);
//! Conservative bounds of the set `b` swept by joint j through its interval [lower, upper] only (a
//! revolute joint: the arcs of the box's corners, less than a full turn's bounds; prismatic: swept_bounds).
Bounds arc_bounds(const Bounds& b, const Sweep& j);
//! Bounds of `cells` (edge h) and of the balls `ids` of `shapes`.
Bounds input_bounds(const std::vector<Entry>& cells, const SweptShapes& shapes, const std::vector<int>& ids, double h);
//! The cells at edge h holding `swept` grown by `margin` [m]; std::runtime_error beyond max_cells.
GridBox grid_box(Bounds swept, double margin, double h, std::size_t max_cells);

//! The working grid of a stage: `cells` and the balls `ids` swept by `sweep` (null: not swept),
//! plus the margin that marking dilates by.
GridBox stage_box(const Stages& stages, const std::vector<Entry>& cells, const std::vector<int>& ids,
                  const Sweep* sweep, const ReachabilityGrid::Config& config);
//! The tick grid of `chain` taking `cells` (docs (h)), or nothing when the chain has nothing to sweep.
std::optional<GridBox> chain_box(const Stages& stages, const std::vector<int>& chain, const std::vector<Entry>& cells,
                                 std::size_t max_cells);

}  // namespace closerange::reach::detail
