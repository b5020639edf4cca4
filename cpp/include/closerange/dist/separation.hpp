#pragma once
//! Speed and separation monitoring after ISO/TS 15066:2016 §5.5.4 (SPEC §1.8).
//!
//! Protective separation distance at a fraction f ∈ [0, 1] of the robot's current speed v_r:
//!
//!   S_p(f) = S_h + S_r(f) + S_s(f) + C + Z_d + Z_r
//!
//!   S_h  = v_h · (T_r + T_s)   the human's approach while the robot reacts and stops;
//!                               v_h = 1.6 m/s (ISO 13855 walking speed), T_s at full speed
//!                               (stopping at a lower speed takes no longer: conservative)
//!   S_r  = f · v_r · T_r        the robot's travel during its reaction time
//!   S_s  = f · S_s(v_r)         the robot's stopping distance. S_s(v_r) is `stopping_distance` when
//!                               configured, else v_r² / (2·a) from `robot_deceleration`, else the
//!                               ISO/TS 15066 worst case v_r · T_s (no deceleration during T_s).
//!                               Scaling it linearly in f over-estimates a real stopping distance,
//!                               which shrinks with the square of the speed: conservative.
//!   C    = intrusion_distance   how far a body part can reach in before it is detected (ISO 13855)
//!   Z_d  = sensor_uncertainty + voxel error   position uncertainty of the human. The voxel error is
//!                               (√3/2)·r when the distance is the paper's centre distance (paper
//!                               eq. 5) and 0 for min_distance_bound, which already measures to the
//!                               voxels' boxes (the obstacle lies inside them).
//!   Z_r  = robot_uncertainty    position uncertainty of the robot (encoders, model)
//!
//! S_p(f) = A + f·B with A = S_h + C + Z_d + Z_r and B = v_r·T_r + S_s(v_r). The speed factor is
//! the largest f with S_p(f) ≤ d: 1 when d ≥ A + B, 0 (stop) when d < A or, with
//! `min_speed_factor`, when f falls below it; else (d − A) / B. No obstacle (d none): 1.
//! The factor is non-decreasing in d.
#include <optional>

namespace closerange::dist {

struct SeparationConfig {
  double human_speed = 1.6;                  //!< v_h [m/s], ISO 13855 walking speed
  double reaction_time = 0.1;                //!< T_r [s], sensing + processing + robot controller reaction
  double stopping_time = 0.3;                //!< T_s [s], robot stopping time from full speed
  std::optional<double> stopping_distance;   //!< S_s(v_r) [m] at the current full speed, if measured
  std::optional<double> robot_deceleration;  //!< a [m/s²] for S_s = v_r² / (2a), if no stopping_distance
  double intrusion_distance = 0.0;           //!< C [m], ISO 13855 intrusion distance (0: detection covers the body)
  double sensor_uncertainty = 0.0;           //!< Z_d sensor part [m], e.g. k·σ of the range noise
  double robot_uncertainty = 0.0;            //!< Z_r [m]
  double min_speed_factor = 0.0;             //!< factors below this are 0 (stop); 0 disables
};

//! Which distance the monitoring is fed with.
enum class DistanceKind {
  bound,    //!< min_distance_bound: to the voxels' boxes, no voxel error added
  centres,  //!< min_distance (paper): to voxel centres, Z_d gains (√3/2)·r
};

struct SeparationInput {
  std::optional<double> distance;  //!< [m]; none when O(t) is empty
  DistanceKind kind = DistanceKind::bound;
  double resolution = 0.10;  //!< r [m] of the lattice, for the voxel error
  double robot_speed = 0.0;  //!< v_r [m/s], the robot's current maximum Cartesian speed
};

//! Every term, for results.jsonl. Lengths [m], speeds [m/s].
struct SeparationResult {
  double protective_distance = 0.0;  //!< S_p at the robot's current full speed (f = 1)
  double human_term = 0.0;           //!< S_h
  double reaction_term = 0.0;        //!< S_r at f = 1
  double stopping_term = 0.0;        //!< S_s at f = 1
  double intrusion_distance = 0.0;   //!< C
  double human_uncertainty = 0.0;    //!< Z_d (sensor + voxel error)
  double robot_uncertainty = 0.0;    //!< Z_r
  double minimum_distance = 0.0;     //!< A = S_p(0): below it the robot must stop
  std::optional<double> distance;    //!< the input distance
  std::optional<double> margin;      //!< distance − protective_distance
  double speed_factor = 1.0;         //!< in [0, 1]
  double allowed_speed = 0.0;        //!< speed_factor · v_r
};

//! Throws std::invalid_argument naming the field for a negative or non-finite value.
SeparationResult separation(const SeparationConfig& config, const SeparationInput& input);

}  // namespace closerange::dist
