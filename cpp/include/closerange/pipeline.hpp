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
//! thread-safe: one caller at a time; `threads` > 1 processes the sensors of one update in parallel;
//! with `background_sweep` the next sweep of C(t) runs on a thread of its own between updates (it
//! reads only the robot model, the lattice and the grid, never written after construction).
//!
//! Motion since capture (SPEC §1.10): with odometry (`FrameMotion::sensors`), sensor i's frame is
//! self-filtered in B(t_i) and classified at T_B(t)←B(t_i) · T_B(t_i)←sensor; its sets are kept only
//! for the transform they were classified with (a transform that differs by more than
//! kMotionTolerance is classified anew; one within it is kept and its deviation added to the
//! margin). `min_distance_now` = max(0, min_distance_bound − max_i m_i) over the sensors that are
//! not stale, m_i = human_speed·a_i + the platform margin (without odometry and with a platform:
//! v_xy·a_i + ψ̇·a_i·ρ; with odometry: what FrameMotion gives for the odometry gaps).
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
#include <future>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace closerange {

template <class T>
class BackgroundWorker;  // cpp/src/background_worker.hpp

struct PipelineConfig {
  robot::RobotModelConfig robot;                                 //!< URDF, base frame, platform, velocity overrides
  double padding = 0.03;                                         //!< [m] self-filter inflation (robot.padding)
  double sample_spacing = 0.05;                                  //!< [m] robot surface sample points for the distance
  double horizon = 0.5;                                          //!< [s] close-range time horizon T
  double resolution = 0.10;                                      //!< [m] leaf size r
  Box bounds;                                                    //!< the map box in B; widened to whole cells
  std::vector<sensor::Sensor> sensors;                           //!< mounted sensors
  std::optional<filter::Floor> floor;                            //!< the floor plane, not an obstacle
  classify::FreeSpace free_space = classify::FreeSpace::strict;  //!< strict: rays must cover a voxel
  classify::Method method = classify::Method::projection;        //!< projection: the fast path
  dist::SeparationConfig separation;                             //!< ISO/TS 15066 speed and separation monitoring
  int threads = 1;                                               //!< sensors processed in parallel when > 1
  //! [s] C(t) is swept with the horizon T + reach_slack and reused, advanced by the transfer time
  //! τ (reach::advanced), for every later joint state the robot can move to from the swept one
  //! within τ ≤ reach_slack; a state farther away is swept anew. Conservative by construction;
  //! C(t) grows by about reach_slack of motion. 0 = sweep at every frame with the horizon T.
  double reach_slack = 0.05;
  //! The next sweep of C(t) runs on a thread of its own (true) or on the caller's (false); the
  //! results are the same either way. Its joint state is fixed when τ first reaches
  //! kBackgroundTrigger · reach_slack (the frame then starts it on the thread), and it becomes
  //! current at the first frame where the kept sweep can no longer serve (τ > reach_slack), if it
  //! can (its own τ ≤ reach_slack); that frame waits only for what is left of it (FrameResult::
  //! reach_waited). Else, and at the first frame, the frame sweeps at its own joint state.
  bool background_sweep = true;
  //! The fraction of reach_slack of motion after which the next sweep is started (see background_sweep):
  //! it has (1 − kBackgroundTrigger) · reach_slack of the robot's motion to finish in.
  static constexpr double kBackgroundTrigger = 0.5;
  //! [s] a joint state older than this at a fused frame makes the frame report it and sets the
  //! speed factor to 0 (SPEC §3.1 robot.joint_state_timeout)
  double joint_state_timeout = 0.1;
  //! Which distance drives the speed factor (SPEC §1.8 separation.unseen): `ignore` (the paper's):
  //! min_distance_now, to O(t); `obstacle`: the unseen bound, to O(t) ∪ unknown, corrected the same way.
  enum class Unseen { ignore, obstacle } unseen = Unseen::ignore;
  //! Classify every set of SPEC §1.5 (classify::Outputs::all) instead of P, O and F only, and hand each
  //! sensor's sets to the frame (SensorView::sets): what `closerange coverage` reads (R_i for the space
  //! hidden by the robot; sensors_in_reach). The fused sets are the same either way; off, R, U, V are
  //! not computed (half the memory and writes of a sensor's sets).
  bool all_sensor_sets = false;
  //! false: no obstacle octree, minimum distance or separation — for a caller that reads only the sets
  //! (`closerange coverage`). FrameResult::octree is then null, distance, min_distance_now and
  //! min_distance_unseen_bound stay empty, the speed factor is 0 and those stages' timings 0; the sets, C(t),
  //! the margins and the sensors' views are the same either way.
  bool octree_and_distance = true;
};

//! Where one sensor's newest frame lies at an update (SPEC §1.10), from odometry.
struct SensorMotion {
  Isometry3 T_now_capture = Isometry3::Identity();  //!< T_B(t)←B(t_i) = T_odom←B(t)⁻¹ · T_odom←B(t_i)
  //! [m] the platform's possible motion in the odometry gaps of t and t_i (a stamp beyond the newest or
  //! before the oldest odometry message): v_xy·g + ψ̇·g·ρ summed over both stamps; ≥ 0, +inf where
  //! nothing bounds the base's motion (odometry without a platform)
  double platform_margin = 0.0;
};

//! What one update knows of the inputs' age besides the sensor frames' stamps.
struct FrameMotion {
  double joint_state_age = 0.0;  //!< [s] the frame's stamp − the newest joint state's; > timeout: speed factor 0
  //! With odometry: one per sensor (config order). Empty: no odometry, so a platform's possible motion
  //! in a_i (v_xy·a_i + ψ̇·a_i·ρ) is added to each margin and frames are used in B(t_i) as captured.
  std::vector<SensorMotion> sensors;
};

//! Wall-clock time per stage of one fused frame [ms] (SPEC §3.2 timings_ms).
struct FrameTimings {
  double reachability = 0, self_filter = 0, sensor_sets = 0, fusion = 0, octree = 0, distance = 0, total = 0;
  //! The part of `reachability` spent waiting for the background sweep that became current (or for
  //! the worker thread to be free); 0 when the frame did not wait.
  double reach_wait = 0;
};

//! One sensor's part of a fused frame, for pictures and recordings.
struct SensorView {
  std::string name;
  Isometry3 T_base_sensor = Isometry3::Identity();
  std::optional<double> stamp;  //!< capture time of the frame used; none when the sensor has no frame
  std::optional<double> age;    //!< a_i = t − t_i [s]; none when the sensor has no frame
  double margin = 0.0;          //!< m_i [m]: how far anything its frame saw may have moved relative to the robot
  bool stale = false;
  std::shared_ptr<const filter::LabelledRays> rays;  //!< null when the sensor has no frame
  //! With PipelineConfig::all_sensor_sets: the sets as classified, fusion having read their P, O, F (P, O, R, U, F, V
  //! within the swept set, a superset of C(t)); null when the sensor is stale or has no frame, and without that option.
  std::shared_ptr<const classify::SensorSets> sets;
};

//! Everything one fused frame produced. Sets are bit sets on `Pipeline::lattice()` (0.86 MB each at
//! 0.02 m): a caller that keeps frames keeps a few MB per frame.
struct FrameResult {
  double stamp = 0.0;
  //! C(t). Its least times to reach are not kept (a float per cell, 27.6 MB at 0.02 m, that no later
  //! stage reads): min_time() builds them on request.
  fuse::CellBits reachable;
  //! A new sweep of C(t) became current at this frame: swept now at its joint state, or (reach_background)
  //! the background sweep, made at an earlier one (else C(t) is advanced from the kept sweep)
  bool reach_swept = false;
  bool reach_background = false;  //!< the new sweep is the background one (swept at an earlier joint state)
  bool reach_waited = false;      //!< the frame waited for a sweep still running (timings.reach_wait)
  //! The sweep C(t) was advanced from, by reach_tau [s], to the horizon reach_horizon [s].
  std::shared_ptr<const reach::CompactReachableSet> reach_source;
  double reach_tau = 0.0, reach_horizon = 0.0;
  //! Least time to reach per cell (Lattice::index order) [s], +inf outside C(t): reach::advanced.
  std::vector<float> min_time() const;
  fuse::FusedBits fusion;         //!< O(t), M(t), F(t), counts, stale sensors
  dist::DistanceResult distance;  //!< to O(t); empty when O(t) is
  //! max(0, min_distance_bound − max_i m_i) over the sensors that are not stale (SPEC §1.10) [m];
  //! none exactly when min_distance_bound is none, never above it
  std::optional<double> min_distance_now;
  double age_margin = 0.0;  //!< max_i m_i over the sensors that are not stale [m]
  //! The guaranteed lower bound from the robot's collision geometry to the boxes of O(t) ∪ unknown(t)
  //! = C(t) \ F(t) (SPEC §1.8) [m]; none when that set is empty
  std::optional<double> min_distance_unseen_bound;
  double joint_state_age = 0.0;       //!< [s] as given in FrameMotion
  bool joint_state_stale = false;     //!< joint_state_age > joint_state_timeout: speed factor 0
  dist::SeparationResult separation;  //!< protective distance and speed factor (from min_distance_now,
                                      //!< or with unseen = obstacle the corrected unseen bound)
  double robot_speed = 0.0;           //!< [m/s] fastest robot surface point at the current joint velocities
  std::shared_ptr<const map::ObstacleOctree> octree;  //!< occupied = O(t), free = F(t)
  bool obstacles_reused = false;                      //!< O(t) equal to the last frame's: its distance index was reused
  std::vector<SensorView> sensors;
  robot::RobotState robot_state;  //!< at the frame's joint state
  FrameTimings timings;
};

//! Each sensor's observed and robot-hidden cells within C(t), for sensor placement evaluation (SPEC §3.3).
struct SensorsInReach {
  std::size_t cells = 0;  //!< |C(t)|: the members of FrameResult::reachable, in increasing Lattice::index order
  //! One per sensor (config order): whether the frame holds its sets (not stale, a frame)
  std::vector<uint8_t> present;
  //! sensors × cells, row-major: 1 where the cell is in P_i ∪ O_i ∪ F_i (0 rows for absent sensors)
  std::vector<uint8_t> observed;
  std::vector<uint8_t> robot;  //!< cells: 1 where the cell is in R_i of some present sensor
};

//! The sensors' sets of `result` (SensorView::sets) restricted to C(t) (FrameResult::reachable), without copying a
//! mask. A frame of a pipeline built without PipelineConfig::all_sensor_sets holds no sets: every sensor is absent.
//! Throws std::invalid_argument when a present sensor's P, O, R or F is not on the lattice.
SensorsInReach sensors_in_reach(const FrameResult& result);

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
  //! The same, with the joint state's age and, with odometry, each sensor frame's motion since capture.
  //! Throws std::invalid_argument when `motion.sensors` is neither empty nor one per sensor, or holds a
  //! non-finite transform or a negative margin.
  FrameResult update(double stamp, const Eigen::VectorXd& q, const Eigen::VectorXd& q_dot, const FrameMotion& motion);

  //! Transforms closer than this to the one a sensor's sets were classified with keep the sets: a
  //! translation and a rotation angle times the box's farthest point from B's origin [m].
  static constexpr double kMotionTolerance = 1e-6;
  //! [m] how far around the robot's bounding box min_distance_unseen_bound is searched first (then
  //! everywhere): a bound within this distance there is the bound over the whole set.
  static constexpr double kUnseenNear = 0.15;
  //! min_distance_unseen_bound (SPEC §1.8): the bound from `geometry` to C(t) \ F(t) on `lattice`, whose
  //! members all lie in `within`; searched first within kUnseenNear of the robot's bounding box. None when
  //! empty. `scratch` holds C(t) \ F(t) (every word written; kept by the caller: no new pages per frame).
  static std::optional<double> unseen_bound(const Lattice& lattice, const dist::RobotGeometry& geometry,
                                            const fuse::CellBits& reachable, const fuse::CellBits& free,
                                            const fuse::CellWindow& within, fuse::CellBits& scratch);

 private:
  //! The last sweep of C(t), with the horizon T + reach_slack, and the joint state it was swept at.
  //! C(t) at a later state is that sweep advanced by the transfer time τ while τ ≤ reach_slack
  //! (conservative by construction, see PipelineConfig::reach_slack); then the next sweep, started
  //! at the first frame with τ ≥ kBackgroundTrigger · reach_slack (PipelineConfig::background_sweep),
  //! takes over when it can serve; else the frame sweeps anew. Every decision depends on the joint
  //! states alone, never on how long a sweep took: the results are the same with and without the
  //! thread. Destruction waits for a sweep in flight (one sweep's time at most).
  class KeptSweep {
   public:
    KeptSweep();
    KeptSweep(const KeptSweep&) = delete;
    KeptSweep& operator=(const KeptSweep&) = delete;
    ~KeptSweep();  //!< waits for a sweep in flight
    //! C(t) at the joint positions `q` into `out` (reach_source,
    //! reach_tau, reach_horizon, reach_swept, reach_background, reach_waited, timings.reach_wait), sweeping
    //! anew only when neither the kept sweep nor the next one can serve.
    void reach_at(const Pipeline& pipeline, const Eigen::VectorXd& q, FrameResult& out);
    const reach::CompactReachableSet& sweep() const { return *swept_; }
    std::uint64_t id() const { return sweeps_; }  //!< sweeps so far: names the current one

   private:
    using Sweep = std::shared_ptr<const reach::CompactReachableSet>;
    //! The sweep at `q` (horizon T + reach_slack): reads only the pipeline's const robot_, reach_,
    //! lattice_ and config_, so it may run on the worker.
    static Sweep sweep_at(const Pipeline& pipeline, const Eigen::VectorXd& q);
    //! The sweep at `q` handed to the worker (every sweep runs there when there is one: its scratch
    //! memory is then the only one); a wait for the worker to be free is reported in `out`
    //! (reach_waited, timings.reach_wait).
    std::future<Sweep> submit(const Pipeline& pipeline, const Eigen::VectorXd& q, FrameResult& out);

    Sweep swept_;
    Eigen::VectorXd swept_q_;
    std::uint64_t sweeps_ = 0;
    //! The next sweep's joint state once started, and with background_sweep its result to come.
    std::optional<Eigen::VectorXd> next_q_;
    std::future<Sweep> next_;
    //! Last member: destroyed first, so its thread is joined before the sweep state it fills goes.
    std::unique_ptr<BackgroundWorker<Sweep>> worker_;
  };

  //! One sensor's sets as fusion reads them: P, O and F as bit sets (2.6 MB at 0.02 m, against 20.6 MB
  //! as byte masks), and with PipelineConfig::all_sensor_sets every set as classified (SensorView::sets).
  struct KeptSets {
    fuse::CellBits P, O, F;
    std::shared_ptr<const classify::SensorSets> all;  //!< null without all_sensor_sets
    //! The words compute_sensor_bits_into wrote into P, O, F (classify::SensorBits::written_begin, written_end), every
    //! word of sets packed from masks: what it clears when these bits are recycled for a later frame, and the only
    //! words of them that the fusion reads (SensorBitsView::words_begin, words_end).
    std::size_t written_begin = 0, written_end = 0;
    //! Names this computation of the sets (SensorSlot::sets_made at it; 0: none): what the fusion compares, so
    //! that recycled storage holding a later computation is never mistaken for the sets it fused.
    std::uint64_t id = 0;
  };

  //! The current sweep's members as bits and their bounding window: what each frame's C(t) is packed
  //! within and fusion runs on; made once per sweep.
  struct SweepCells {
    bool valid = false;
    std::uint64_t sweep = 0;
    fuse::CellWindow window;  //!< holds every member of the sweep and of every C(t) advanced from it
    fuse::CellBits members;
  };

  //! One sensor's newest frame and what is derived from it, each made once: its self-filtered rays
  //! (per frame), the projection's prepared rays (per frame) and its sets within a sweep (per frame
  //! and sweep). A new frame or new intrinsics invalidate all three.
  struct SensorSlot {
    std::optional<double> stamp;
    sensor::RangeImage range;
    Eigen::VectorXd q_capture;
    Isometry3 T_capture_sensor = Isometry3::Identity();  //!< the sensor in B(t_i), at its capture joint state
    //! T_B(t)←B(t_i) the preparation and sets were made with; T_base_sensor = T_now_capture · T_capture_sensor
    Isometry3 T_now_capture = Isometry3::Identity();
    Isometry3 T_base_sensor = Isometry3::Identity();
    std::shared_ptr<const filter::LabelledRays> rays;  //!< self filter output, computed once per frame
    //! a retired frame's rays that nothing else held (or, before the first frame, rays reserved at the sensor's
    //! size) whose storage the next frame's self filter writes into: no allocation, no page faults (≈ 0.7 ms on a
    //! 640 × 480 camera's first frame)
    std::shared_ptr<filter::LabelledRays> spare_rays;
    //! projection method: the rays' min tables and obstacle cells, prepared once per frame (null until then);
    //! when the frame moved, placed anew at T_base_sensor (the tables kept, the obstacle cells binned again)
    std::shared_ptr<const classify::PreparedRays> prepared;
    //! a retired frame's (or, before the first frame, a reserved) min table whose storage the next preparation
    //! reuses (classify::prepare_rays' `recycled`)
    std::shared_ptr<const classify::PreparedTable> spare_table;
    //! P, O and F of this frame within the swept set (a superset of every C(t) advanced from it;
    //! fusion intersects with C(t)): valid while the frame and the sweep `sets_sweep` are current.
    std::shared_ptr<KeptSets> sets;
    std::uint64_t sets_sweep = 0;
    //! Sets computed into this slot so far: names its current sets (KeptSets::id) for the fusion.
    std::uint64_t sets_made = 0;
    //! Retired sets (at most kSpareSets, newest last) whose bits a later frame's sets are computed into once
    //! nothing else holds them (use_count 1). The fusion names sets by id and holds none, so the sets just retired
    //! are free at once: one spare per slot (three were resident with the fusion holding them: 5.2 MB more per
    //! sensor at 0.02 m).
    std::vector<std::shared_ptr<KeptSets>> spare_sets;
    static constexpr std::size_t kSpareSets = 1;

    void invalidate();   //!< drops the rays, their preparation and the sets
    void moved();        //!< drops the sets (the rays stay: they are in B(t_i); the preparation is placed anew)
    void retire_sets();  //!< drops the sets, keeping them as a spare
    //! A spare that nothing else holds (its bits as its last computation left them), else fresh sets.
    std::shared_ptr<KeptSets> recycled_sets();
    bool sets_current(std::uint64_t sweep) const { return sets && sets_sweep == sweep; }
  };

  //! What one sensor contributed to an update.
  struct SensorStep {
    std::shared_ptr<const KeptSets> sets;  //!< null when stale or without a frame
    bool stale = true;
    double filter_ms = 0.0, sets_ms = 0.0;
  };

  //! The sensors' sets fused within the last swept set, and what they were fused from (the sweep,
  //! each sensor's sets by id — not held, so that their storage is free for the next frame's sets —
  //! and staleness).
  class KeptFusion {
   public:
    //! The fusion of `steps` within the sweep `sweep` (its members as bits), fused again only when the
    //! sweep, a sensor's sets or a staleness changed since the last call.
    const fuse::FusedBits& fused(const Pipeline& pipeline, const SweepCells& sweep,
                                 const std::vector<SensorStep>& steps);

   private:
    fuse::FusedBits fused_;  //!< its buffers reused by every fusion
    bool valid_ = false;
    std::uint64_t sweep_ = 0;
    std::vector<std::uint64_t> sets_;  //!< per sensor the KeptSets::id fused (0: none)
    std::vector<uint8_t> stale_;
  };

  //! The distance's obstacle index of the last frame and the cells of O(t) it indexes: reused while
  //! O(t) stays the same set (a frame that moves the robot within unchanged obstacles), built anew
  //! when it changed. Same distances either way (the index is a function of O(t) alone).
  class KeptObstacleIndex {
   public:
    //! The index of `obstacle` (O(t), all members within `within`); `reused` tells whether it was the kept one.
    std::shared_ptr<const dist::ObstacleIndex> index(const Lattice& lattice, const fuse::CellBits& obstacle,
                                                     const fuse::CellWindow& within, bool& reused);

   private:
    std::shared_ptr<const dist::ObstacleIndex> index_;
    fuse::CellBits cells_;  //!< the indexed O(t)
  };

  //! Sensor `i` at an update at `stamp`: staleness, self filter, sets within the kept sweep.
  SensorStep refresh_sensor(std::size_t i, double stamp, const classify::Config& classify_config,
                            const fuse::CellWindow& within);
  //! Places sensor `i`'s frame at T_B(t)←B(t_i): keeps its preparation and sets when the transform is
  //! within kMotionTolerance of theirs (returns the deviation [m], added to the margin), else drops them.
  double place_sensor(std::size_t i, const Isometry3& T_now_capture);
  //! The frame's SensorViews (config order), sensor i with margin `margins[i]`.
  void add_sensor_views(FrameResult& result, const std::vector<SensorStep>& steps,
                        const std::vector<double>& margins) const;
  //! m_i of sensor `i` at `stamp` (SPEC §1.10) [m]; 0 without a frame.
  double age_margin(std::size_t i, double stamp, const FrameMotion& motion, double motion_deviation) const;
  //! The fastest robot surface point at q_dot [m/s]; `now`: the sample points at q (the distance's).
  double robot_speed(const Points3& now, const Eigen::VectorXd& q, const Eigen::VectorXd& q_dot) const;

  PipelineConfig config_;
  robot::RobotModel robot_;
  Lattice lattice_;
  reach::ReachabilityGrid reach_;  //!< horizon T + reach_slack
  KeptSweep sweep_;
  SweepCells sweep_cells_;
  KeptFusion fusion_;
  KeptObstacleIndex obstacles_;
  filter::SelfFilter self_filter_;
  std::vector<int> sensor_link_;
  std::vector<SensorSlot> slots_;
  double box_radius_xy_ = 0.0;             //!< ρ: the box's farthest point from B's z axis [m]
  double box_radius_ = 0.0;                //!< the box's farthest point from B's origin [m]
  mutable fuse::CellBits unseen_scratch_;  //!< unseen_bound's C(t) \ F(t), its buffer kept between frames
};

}  // namespace closerange
