#pragma once
#include <closerange/core/lattice.hpp>
#include <closerange/core/types.hpp>
#include <closerange/robot/robot_model.hpp>

#include <cstddef>
#include <vector>

namespace closerange::reach {

//! The reachable set C(t) on a lattice (SPEC §1.2): per cell the minimum time [s] in which some
//! point of the robot can be there, and the binary set.
struct ReachableSet {
  std::vector<float> min_time;  //!< Lattice::index order (x fastest) [s]; +inf = not reachable within the horizon
  VoxelMask reachable;          //!< nonzero where min_time is finite
  Vec3i dims = Vec3i::Zero();   //!< the lattice's cells per axis (x, y, z)
  double sweep_cell = 0.0;      //!< edge of the internal sweep cell that was used [m]
  std::size_t count() const;    //!< members of `reachable`
};

struct CompactReachableSet;  // below: C(t) with byte least times (reach::compact)

//! How a joint whose axis is lattice-aligned is swept (prismatic along x, y or z; revolute about z):
//! `exact` by grid operations (a 1D min–max sweep per grid line, or per ring of a polar table),
//! `sampled` by the general sampled sweep (the slower reference).
enum class AlignedSweep { exact, sampled };
//! How a revolute joint not swept by AlignedSweep::exact (the arm) is swept: `polar` by grid
//! operations on a polar table built for the joint (docs/reachability.md (f)), `sampled` by the general
//! sampled sweep (the slower, for single points tighter, reference).
enum class RevoluteSweep { polar, sampled };

//! How a stage swept by AlignedSweep::exact takes the balls of its own points (the platform's base,
//! the points of a link turned about a vertical axis): `cells` enters the cells each ball meets
//! into the exact grid sweep at time 0 (docs/reachability.md (e); faster), `sampled` sweeps each
//! ball by the general sampled sweep (the reference).
enum class AlignedBalls { cells, sampled };

//! How chains of AlignedSweep::exact stages with only such stages below them down to the root (the
//! platform's yaw, y and x, a vertical first arm joint or a lift above it) are swept when times are
//! floored (time_step > 0, horizon / time_step below 253) and aligned_balls is `cells`: `ticks`
//! on one grid of byte time steps in z rows per chain, stage to stage, the root's chain written
//! straight into the lattice (docs/reachability.md (h)); `floats` stage by stage on float working
//! grids and cell lists (the reference). Both give the same set; `ticks` floors min_time to whole
//! time steps there (a lower bound still).
enum class AlignedChain { ticks, floats };

//! Which input cubes the sampled sweep (the arm's joints) moves, and through which part of the
//! reachable interval: `front` a cube only through the side of δ = 0 (δ ≥ 0, δ ≤ 0 or both) in
//! which the motion can carry a point of it out through a face towards a neighbour of larger time
//! (docs/reachability.md (c'); faster); `boundary` every cube with a face neighbour of larger time
//! through the whole interval (the reference). `front` marks a subset of what `boundary` marks.
enum class SampledCubes { front, boundary };

//! Computes the reachability grid C(t) of SPEC §1.2 (paper §4.1, after Anderson-Sprecher &
//! Simmons, ICRA 2012): from the leaves to the root, each joint sweeps the accumulated set of its
//! subtree about (or along) its axis through its reachable interval
//! [max(lower_delta, −v·T), min(upper_delta, v·T)], keeping per cell the least time to reach; the
//! platform's joints come last. Leaf subtrees whose points move at most `leaf_collapse` under their
//! own joints (a hand's fingers) are swept as grown balls by the joint above them, so the cost does
//! not grow with small leaf joints. How each kind of joint is swept, and why that is conservative:
//! docs/reachability.md.
//!
//! Invariant (conservative by construction): every cell that a point of the collision geometry can
//! touch under an admissible motion within the horizon is in C(t), and min_time never exceeds the
//! true least time, provided the input points cover the geometry within `point_radius`. It
//! over-approximates by about one sweep cell per swept joint at the boundary; bench_reach reports
//! |C| over the cells of sampled motions per resolution and robot.
//!
//! Hard limits: each stage's working grid covers a conservative bounding box of its set and that
//! set swept, and holds at most `max_cells` cells (default 40 M, 8 bytes each; at most 2^32;
//! std::runtime_error beyond); a prismatic joint with an unbounded reachable interval (no velocity
//! and no limit) is rejected; the exact chains on time ticks run only when horizon / time_step is
//! below 253 (else the float stages).
//!
//! Thread safety: compute() is const; its scratch buffers are thread_local (reused across calls on
//! one thread), so concurrent calls from different threads are safe.
class ReachabilityGrid {
 public:
  struct Config {
    double horizon = 0.5;        //!< time horizon T [s]; the paper's 0.5 s
    double point_radius = 0.05;  //!< [m] every point of the collision geometry is within this of an input
                                 //!< point; 0.05 covers RobotModel's default sample spacing (0.05 m)
    double sweep_cell = 0.0;     //!< [m] target edge h of the internal sweep grid, 0 = the lattice resolution (measured
                                 //!< by bench_reach at 0.10 m: 4× faster than 0.05 for 1.8× the over-approximation);
                                 //!< the actual h is the lattice resolution times or divided by the nearest whole
                                 //!< number (aligned cells). Finer = less over-approximation, cost ~ h^-3
    double step_fraction = 1.0;  //!< largest chord of a swept centre between sweep samples, in h (1.0: measured by
                                 //!< bench_reach, 1.3× faster than 0.5 for 2–4 % more cells)
    double time_step = 0.05;     //!< [s] times are floored to multiples of this (0 = exact); coarser steps
                                 //!< leave more cells with equal-time neighbours, which need no sweep
    AlignedSweep aligned_sweep = AlignedSweep::exact;  //!< lattice-aligned joints (the platform): exact grid operations
    RevoluteSweep revolute_sweep =
        RevoluteSweep::sampled;  //!< the other revolute joints (the arm); polar: docs/reachability.md (f)
    AlignedBalls aligned_balls = AlignedBalls::cells;  //!< own points of an AlignedSweep::exact stage
    AlignedChain aligned_chain = AlignedChain::ticks;  //!< the exact stages towards the root (the platform)
    SampledCubes sampled_cubes = SampledCubes::front;  //!< which cubes the sampled sweep moves, and how far
    std::size_t max_cells = 40'000'000;                //!< cap on the internal working grid (4 bytes each, two copies)
    double leaf_collapse = 0.3;  //!< [m] a leaf subtree whose every point (with point_radius) moves at most this far
                                 //!< under the subtree's own joints is swept as grown balls by the joint above it
                                 //!< (docs/reachability.md (g)); 0 = off. 0.3 takes the LWR's wrist and TIAGo's hand:
                                 //!< measured (bench_reach) faster and tighter than sweeping them joint by joint
  };

  //! Throws std::invalid_argument naming the field when a value is impossible.
  explicit ReachabilityGrid(const Config& config);
  ReachabilityGrid() : ReachabilityGrid(Config{}) {}

  const Config& config() const { return config_; }

  //! C(t) on `lattice` for the robot at `state` (motions leaves to root, see robot::RobotState).
  //! points_base : (N, 3) float64 [m] collision-geometry sample points in B.
  //! link_of_point : (N,) link index of each point (RobotModel::link_names() order), indexing
  //!                 state.link_motion; a link with link_motion −1 does not move.
  //! Throws std::invalid_argument naming the argument or the joint for bad input.
  ReachableSet compute(const Lattice& lattice, const robot::RobotState& state, const Points3& points_base,
                       const std::vector<int>& link_of_point) const;

  //! compact(compute(...), config().horizon) without the float least times (4 bytes a lattice cell,
  //! 27.5 MB at 0.02 m on the default box): each time is rounded down to its tick where it is stored.
  //! The rounding is monotone, so the least of the ticks is the tick of the least time: the same bytes.
  CompactReachableSet compute_compact(const Lattice& lattice, const robot::RobotState& state,
                                      const Points3& points_base, const std::vector<int>& link_of_point) const;

 private:
  Config config_;
};

//! A ReachableSet kept to be advanced later (reach::advanced): least times rounded down to whole
//! ticks, one byte per cell — a quarter of min_time's memory (6.9 MB at 0.02 m on the default box).
struct CompactReachableSet {
  static constexpr uint8_t kUnreachable = 255;
  std::vector<uint8_t> ticks;  //!< Lattice::index order; floor(min_time / tick), kUnreachable = not in C
  double tick = 0.0;           //!< [s] horizon / 254: every finite time up to the horizon has a tick
  Vec3i dims = Vec3i::Zero();
  double sweep_cell = 0.0;
  VoxelMask members() const;  //!< nonzero where reachable
};

//! The compact form of `set`, whose finite least times are at most `horizon` [s] (the horizon it
//! was computed with). Throws std::invalid_argument for a non-positive horizon.
CompactReachableSet compact(const ReachableSet& set, double horizon);

//! C(t) of a state that the robot can reach within `tau` [s] from the state `wider` was computed
//! for, when `wider` was computed with a horizon of at least `horizon` + `tau`: any motion from the
//! new state within `horizon`, preceded by the move to it, is an admissible motion from the old
//! state within `horizon` + `tau`, so the new set lies inside the old one and the old least times
//! less `tau` are lower bounds on the new ones (an over-approximation, as SPEC §1.2 allows).
//! Returns min_time = max(0, tick·ticks − tau) (rounded down) where that is ≤ horizon, else +inf.
//! Throws std::invalid_argument for a negative or non-finite tau or a non-positive horizon.
ReachableSet advanced(const CompactReachableSet& wider, double tau, double horizon);

//! The members of advanced(wider, tau, horizon) are the cells whose tick is below this bound
//! (kUnreachable at most: every member of `wider` when tau lets every tick in). Throws as advanced.
uint8_t advanced_threshold(const CompactReachableSet& wider, double tau, double horizon);

//! advanced(wider, tau, horizon).reachable alone (a quarter of the memory traffic).
VoxelMask advanced_members(const CompactReachableSet& wider, double tau, double horizon);

}  // namespace closerange::reach
