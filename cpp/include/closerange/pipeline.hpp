#pragma once
//! The pipeline of SPEC.md §1, one fused frame at a time:
//!
//!   joint state q(t) ──► robot model (FK) ──► reachability grid C(t)
//!   sensor i data ──► range image ──► self filter ──► per-sensor sets P_i O_i R_i U_i F_i
//!                     fusion O(t) = C(t) ∩ ∪_i (P_i ∪ Õ_i) ──► obstacle octree ──► minimum distance
//!
//! Sensors run at their own rates: `set_sensor_frame` stores a sensor's newest frame with the
//! joint state at its capture time; `update` fuses one frame at a stamp from every sensor's
//! newest frame. A sensor whose newest frame is older than its timeout contributes nothing
//! (its space becomes unknown) and is reported stale (SPEC §1.9).
//!
//! State: the newest frame per sensor and its self-filtered rays (the self filter runs once per
//! new sensor frame); the last sweep of C(t) (horizon T + reach_slack), reused while the robot
//! can move from its joint state to the current one within the slack; per sensor its sets within
//! that sweep, and their fusion, until a sensor's frame or staleness changes or C(t) is swept
//! anew. Every frame's output equals classifying and fusing within that frame's own C(t). Not
//! thread-safe: one caller at a time; `threads` > 1 processes the sensors of one update in parallel.
#include <closerange/classify/sensor_sets.hpp>
#include <closerange/core/lattice.hpp>
#include <closerange/dist/min_distance.hpp>
#include <closerange/dist/separation.hpp>
#include <closerange/filter/self_filter.hpp>
#include <closerange/fuse/fusion.hpp>
#include <closerange/map/obstacle_octree.hpp>
#include <closerange/reach/reachability_grid.hpp>
#include <closerange/robot/robot_model.hpp>
#include <closerange/sensor/sensor.hpp>

#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace closerange {

struct PipelineConfig {
  robot::RobotModelConfig robot;                 //!< URDF, base frame, platform, velocity overrides
  double padding = 0.03;                         //!< [m] self-filter inflation (robot.padding)
  double sample_spacing = 0.05;                  //!< [m] robot surface sample points for the distance
  double horizon = 0.5;                          //!< [s] close-range time horizon T
  double resolution = 0.10;                      //!< [m] leaf size r
  Box bounds;                                    //!< the map box in B; widened to whole cells
  std::vector<sensor::Sensor> sensors;           //!< mounted sensors
  std::optional<filter::Floor> floor;            //!< the floor plane, not an obstacle
  classify::FreeSpace free_space = classify::FreeSpace::strict;  //!< strict: rays must cover a voxel
  classify::Method method = classify::Method::projection;        //!< projection: the fast path
  dist::SeparationConfig separation;             //!< ISO/TS 15066 speed and separation monitoring
  int threads = 1;                               //!< sensors processed in parallel when > 1
  //! [s] C(t) is swept with the horizon T + reach_slack and reused, advanced by the transfer time
  //! τ (reach::advanced), for every later joint state the robot can move to from the swept one
  //! within τ ≤ reach_slack; a state farther away is swept anew. Conservative by construction;
  //! C(t) grows by about reach_slack of motion. 0 = sweep at every frame with the horizon T.
  double reach_slack = 0.05;
};

//! Wall-clock time per stage of one fused frame [ms] (SPEC §3.2 timings_ms).
struct FrameTimings {
  double reachability = 0, self_filter = 0, sensor_sets = 0, fusion = 0, octree = 0, distance = 0, total = 0;
};

//! One sensor's part of a fused frame, for pictures and recordings.
struct SensorView {
  std::string name;
  Isometry3 T_base_sensor = Isometry3::Identity();
  std::optional<double> stamp;  //!< capture time of the frame used; none when the sensor has no frame
  bool stale = false;
  std::shared_ptr<const filter::LabelledRays> rays;  //!< null when the sensor has no frame
};

//! Everything one fused frame produced. Masks are on `Pipeline::lattice()`.
struct FrameResult {
  double stamp = 0.0;
  //! C(t): reachable, dims, sweep_cell. Its min_time is left empty (a float per cell, 27.6 MB at
  //! 0.02 m, that no later stage reads): min_time() builds it on request.
  reach::ReachableSet reach;
  bool reach_swept = false;            //!< C(t) swept anew at this frame (else advanced from the last sweep)
  //! The sweep C(t) was advanced from, by reach_tau [s], to the horizon reach_horizon [s].
  std::shared_ptr<const reach::CompactReachableSet> reach_source;
  double reach_tau = 0.0, reach_horizon = 0.0;
  //! Least time to reach per cell (Lattice::index order) [s], +inf outside C(t): reach::advanced.
  std::vector<float> min_time() const;
  fuse::FusionResult fusion;           //!< O(t), M(t), F(t), counts, stale sensors
  dist::DistanceResult distance;       //!< to O(t); empty when O(t) is
  dist::SeparationResult separation;   //!< protective distance and speed factor
  double robot_speed = 0.0;            //!< [m/s] fastest robot surface point at the current joint velocities
  std::shared_ptr<const map::ObstacleOctree> octree;  //!< occupied = O(t), free = F(t)
  std::vector<SensorView> sensors;
  robot::RobotState robot_state;       //!< at the frame's joint state
  FrameTimings timings;
};

class Pipeline {
 public:
  //! Loads the robot and validates the sensors' frames; throws std::invalid_argument /
  //! std::runtime_error with one line naming what is wrong.
  explicit Pipeline(PipelineConfig config);

  const PipelineConfig& config() const { return config_; }
  const robot::RobotModel& robot() const { return robot_; }
  const Lattice& lattice() const { return lattice_; }
  int sensor_index(const std::string& name) const;  //!< −1 when absent

  //! Stores sensor `sensor`'s newest frame, captured at `stamp` with joint state `q_capture`
  //! (RobotModel::joint_names() order). Throws std::invalid_argument when the range image's
  //! size differs from the sensor model.
  void set_sensor_frame(int sensor, double stamp, sensor::RangeImage range, const Eigen::VectorXd& q_capture);

  //! Replaces a depth camera's intrinsics with a CameraInfo's (the calibration that counts, SPEC §1.3).
  //! When they differ from the current ones, the sensor's kept frame is self-filtered, prepared and
  //! classified again at the next update. Throws std::invalid_argument when sensor `sensor` is not a
  //! depth camera or the size differs.
  void set_camera_model(int sensor, const sensor::DepthCamera& camera);

  //! Fuses one frame at `stamp` with the current joint state `q` and joint velocities `q_dot`
  //! (zero when unknown; used for the robot speed of the separation monitoring).
  FrameResult update(double stamp, const Eigen::VectorXd& q, const Eigen::VectorXd& q_dot);

 private:
  //! The last sweep of C(t), with the horizon T + reach_slack, and the joint state it was swept at.
  //! C(t) at a later state is that sweep advanced by the transfer time τ while τ ≤ reach_slack
  //! (conservative by construction, see PipelineConfig::reach_slack); farther away it is swept anew.
  class KeptSweep {
   public:
    //! C(t) at `state` (joint positions `q`) into `out` (reach, reach_source, reach_tau,
    //! reach_horizon, reach_swept), sweeping anew only when the kept sweep cannot serve.
    void reach_at(const Pipeline& pipeline, const robot::RobotState& state, const Eigen::VectorXd& q, FrameResult& out);
    const reach::CompactReachableSet& sweep() const { return *swept_; }
    std::uint64_t id() const { return sweeps_; }  //!< sweeps so far: names the current one

   private:
    std::shared_ptr<const reach::CompactReachableSet> swept_;
    Eigen::VectorXd swept_q_;
    std::uint64_t sweeps_ = 0;
  };

  //! One sensor's newest frame and what is derived from it, each made once: its self-filtered rays
  //! (per frame), the projection's prepared rays (per frame) and its sets within a sweep (per frame
  //! and sweep). A new frame or new intrinsics invalidate all three.
  struct SensorSlot {
    std::optional<double> stamp;
    sensor::RangeImage range;
    Eigen::VectorXd q_capture;
    Isometry3 T_base_sensor = Isometry3::Identity();
    std::shared_ptr<const filter::LabelledRays> rays;  //!< self filter output, computed once per frame
    //! projection method: the rays' min tables and obstacle cells, prepared once per frame (null until then)
    std::shared_ptr<const classify::PreparedRays> prepared;
    //! P, O and F of this frame within the swept set (a superset of every C(t) advanced from it;
    //! fusion intersects with C(t)): valid while the frame and the sweep `sets_sweep` are current.
    std::shared_ptr<const classify::SensorSets> sets;
    std::uint64_t sets_sweep = 0;

    void invalidate();  //!< drops the rays, their preparation and the sets
    bool sets_current(std::uint64_t sweep) const { return sets && sets_sweep == sweep; }
  };

  //! What one sensor contributed to an update.
  struct SensorStep {
    std::shared_ptr<const classify::SensorSets> sets;  //!< null when stale or without a frame
    bool stale = true;
    double filter_ms = 0.0, sets_ms = 0.0;
  };

  //! The sensors' sets fused within the last swept set, and what they were fused from (the sweep,
  //! each sensor's sets — held, so a new set is never mistaken for a freed one — and staleness).
  class KeptFusion {
   public:
    //! The fusion of `steps` within the sweep `sweep_id` (members: `sweep_members()`), fused again
    //! only when the sweep, a sensor's sets or a staleness changed since the last call.
    const fuse::FusionResult& fused(const Pipeline& pipeline, std::uint64_t sweep_id,
                                    const std::function<const VoxelMask&()>& sweep_members,
                                    const std::vector<SensorStep>& steps);

   private:
    std::shared_ptr<const fuse::FusionResult> fused_;
    std::uint64_t sweep_ = 0;
    std::vector<std::shared_ptr<const classify::SensorSets>> sets_;
    std::vector<uint8_t> stale_;
  };

  //! Sensor `i` at an update at `stamp`: staleness, self filter, sets within the kept sweep.
  SensorStep refresh_sensor(std::size_t i, double stamp, const classify::Config& classify_config);
  double robot_speed(const robot::RobotState& state, const Eigen::VectorXd& q, const Eigen::VectorXd& q_dot) const;

  PipelineConfig config_;
  robot::RobotModel robot_;
  Lattice lattice_;
  reach::ReachabilityGrid reach_;  //!< horizon T + reach_slack
  KeptSweep sweep_;
  KeptFusion fusion_;
  filter::SelfFilter self_filter_;
  std::vector<int> sensor_link_;
  std::vector<SensorSlot> slots_;
};

}  // namespace closerange
