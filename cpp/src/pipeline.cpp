#include <closerange/pipeline.hpp>

#include <chrono>
#include <cmath>
#include <limits>
#include <future>
#include <sstream>
#include <stdexcept>

namespace closerange {
namespace {

using Clock = std::chrono::steady_clock;

double ms_since(Clock::time_point start) {
  return std::chrono::duration<double, std::milli>(Clock::now() - start).count();
}

//! Points of the robot geometry for the reachability sweep: a spacing no coarser than half a
//! voxel, so the sweep's point radius stays small against the lattice.
double reach_spacing(const PipelineConfig& config) { return std::min(config.sample_spacing, config.resolution / 2.0); }

reach::ReachabilityGrid::Config reach_config(const PipelineConfig& config) {
  // Checked here, before the grid's own checks of the sum run (the member initialiser).
  if (!(config.reach_slack >= 0.0 && std::isfinite(config.reach_slack)))
    throw std::invalid_argument("reach_slack: must be finite and >= 0");
  reach::ReachabilityGrid::Config out;
  out.horizon = config.horizon + config.reach_slack;
  // Dense surface samples lie up to 1.16× the spacing from the nearest sample point (measured
  // by the reach tests on the built-in robot): 1.25× covers the whole collision surface.
  out.point_radius = 1.25 * reach_spacing(config);
  out.sweep_cell = std::min(out.sweep_cell, config.resolution);
  // The pipeline needs C(t) itself; min-time lower bounds floored to T/5 steps give the same
  // C(t) with fewer sweep pieces (measured: 56 -> 38 ms CPU at 0.10 m, identical cell count).
  out.time_step = config.horizon / 5.0;
  return out;
}

std::vector<TriangleMesh> link_meshes_link(const robot::RobotModel& robot) {
  std::vector<TriangleMesh> meshes;
  for (std::size_t link = 0; link < robot.link_names().size(); ++link) meshes.push_back(robot.collision_mesh(static_cast<int>(link)));
  return meshes;
}

std::pair<int, int> model_size(const sensor::SensorModel& model) {
  return std::visit([](const auto& m) { return std::pair<int, int>(m.width_rays(), m.height_rays()); }, model);
}

}  // namespace

std::vector<float> FrameResult::min_time() const {
  if (!reach_source) return {};
  return reach::advanced(*reach_source, reach_tau, reach_horizon).min_time;
}

Pipeline::Pipeline(PipelineConfig config)
    : config_(std::move(config)),
      robot_(config_.robot),
      lattice_(config_.resolution, config_.bounds),
      reach_(reach_config(config_)),
      self_filter_(filter::SelfFilter::Config{config_.padding}, link_meshes_link(robot_)) {
  if (!(config_.horizon > 0.0)) throw std::invalid_argument("close_range.horizon: must be positive");
  if (!(config_.sample_spacing > 0.0)) throw std::invalid_argument("robot.sample_spacing: must be positive");
  for (const auto& s : config_.sensors) {
    const int link = robot_.link_index(s.frame);
    if (link < 0) {
      throw std::invalid_argument("sensors[" + s.name + "].frame: unknown link '" + s.frame + "' in the robot model");
    }
    sensor_link_.push_back(link);
  }
  slots_.resize(config_.sensors.size());
}

int Pipeline::sensor_index(const std::string& name) const {
  for (std::size_t i = 0; i < config_.sensors.size(); ++i) {
    if (config_.sensors[i].name == name) return static_cast<int>(i);
  }
  return -1;
}

void Pipeline::set_sensor_frame(int sensor, double stamp, sensor::RangeImage range, const Eigen::VectorXd& q_capture) {
  if (sensor < 0 || sensor >= static_cast<int>(slots_.size())) throw std::invalid_argument("sensor index out of range");
  const auto [width, height] = model_size(config_.sensors[sensor].model);
  if (range.width != width || range.height != height ||
      range.value.size() != static_cast<std::size_t>(width) * height) {
    std::ostringstream msg;
    msg << config_.sensors[sensor].name << ": range image is " << range.width << "x" << range.height
        << ", the sensor model is " << width << "x" << height;
    throw std::invalid_argument(msg.str());
  }
  robot_.state(q_capture);  // validates the joint state now, naming a bad joint
  SensorSlot& slot = slots_[sensor];
  slot.stamp = stamp;
  slot.range = std::move(range);
  slot.q_capture = q_capture;
  slot.rays.reset();
  slot.prepared.reset();
  slot.sets.reset();
}

void Pipeline::set_camera_model(int sensor, const sensor::DepthCamera& camera) {
  if (sensor < 0 || sensor >= static_cast<int>(slots_.size())) throw std::invalid_argument("sensor index out of range");
  auto* current = std::get_if<sensor::DepthCamera>(&config_.sensors[sensor].model);
  if (!current) throw std::invalid_argument(config_.sensors[sensor].name + ": not a depth camera");
  if (camera.width != current->width || camera.height != current->height) {
    throw std::invalid_argument(config_.sensors[sensor].name + ": camera info size differs from the setup");
  }
  if (!(camera.fx > 0) || !(camera.fy > 0)) throw std::invalid_argument(config_.sensors[sensor].name + ": camera info fx, fy must be positive");
  const bool changed = camera.fx != current->fx || camera.fy != current->fy || camera.cx != current->cx ||
                       camera.cy != current->cy;
  const double range_min = current->range_min, range_max = current->range_max;
  *current = camera;
  current->range_min = range_min;
  current->range_max = range_max;
  if (changed) {
    // The kept frame's rays, their preparation and its sets came from the old intrinsics: all of
    // them are made again at the next update, as a pipeline built with the new ones makes them.
    SensorSlot& slot = slots_[sensor];
    slot.rays.reset();
    slot.prepared.reset();
    slot.sets.reset();
  }
}

double Pipeline::robot_speed(const robot::RobotState& state, const Eigen::VectorXd& q,
                             const Eigen::VectorXd& q_dot) const {
  if (q_dot.size() != q.size() || !q_dot.allFinite() || q_dot.isZero()) return 0.0;
  // The fastest sample point under a small step along q_dot (a finite-difference Jacobian).
  constexpr double kDt = 1e-3;
  const Points3 now = robot_.sample_points_base(state, config_.sample_spacing);
  const Points3 next = robot_.sample_points_base(robot_.state(q + kDt * q_dot), config_.sample_spacing);
  return (next - now).rowwise().norm().maxCoeff() / kDt;
}

FrameResult Pipeline::update(double stamp, const Eigen::VectorXd& q, const Eigen::VectorXd& q_dot) {
  const auto start = Clock::now();
  FrameResult result;
  result.stamp = stamp;

  // C(t): the robot's reachable space within the horizon at the current joint state.
  auto t = Clock::now();
  // Swept anew only when the robot cannot get here from the last swept state within the slack.
  result.robot_state = robot_.state(q);
  double tau = swept_ ? robot_.transfer_time(swept_q_, q) : std::numeric_limits<double>::infinity();
  if (!(tau <= config_.reach_slack)) {
    std::vector<int> link_of_reach_point;
    const Points3 reach_points = robot_.sample_points_base(result.robot_state, reach_spacing(config_), &link_of_reach_point);
    swept_ = std::make_shared<const reach::CompactReachableSet>(reach::compact(
        reach_.compute(lattice_, result.robot_state, reach_points, link_of_reach_point), reach_.config().horizon));
    ++sweeps_;
    swept_q_ = q;
    tau = 0.0;
    result.reach_swept = true;
  }
  result.reach.reachable = reach::advanced_members(*swept_, tau, config_.horizon);
  result.reach.dims = swept_->dims;
  result.reach.sweep_cell = swept_->sweep_cell;
  result.reach_source = swept_;
  result.reach_tau = tau;
  result.reach_horizon = config_.horizon;
  result.timings.reachability = ms_since(t);

  // Per sensor: self filter (once per new frame, at its capture time), then its sets within the
  // swept set (once per frame and sweep: each cell is classified on its own, so restricting to a
  // superset of C(t) changes nothing inside C(t), and fusion reads only C(t)).
  const std::size_t n = config_.sensors.size();
  std::vector<std::shared_ptr<const classify::SensorSets>> sets(n);
  std::vector<double> filter_ms(n, 0.0), sets_ms(n, 0.0);
  std::vector<uint8_t> stale(n, 1);  // not vector<bool>: written from the sensor threads
  classify::Config classify_config;
  classify_config.free_space = config_.free_space;
  classify_config.method = config_.method;
  // A slot's kept sets hold for this frame while they come from the current sweep.
  auto sets_current = [&](const SensorSlot& slot) { return slot.sets && slot.sets_sweep == sweeps_; };
  VoxelMask swept_members;  // the swept set as a mask, built only when some sensor classifies anew
  for (const SensorSlot& slot : slots_) {
    if (slot.stamp && !sets_current(slot) && swept_members.empty()) swept_members = swept_->members();
  }
  classify_config.restrict_to = swept_members;
  auto process = [&](std::size_t i) {
    SensorSlot& slot = slots_[i];
    const sensor::Sensor& s = config_.sensors[i];
    stale[i] = !slot.stamp || stamp - *slot.stamp > s.timeout ? 1 : 0;
    if (!slot.stamp) return;
    if (!slot.rays) {
      const auto t0 = Clock::now();
      const robot::RobotState capture_state = robot_.state(slot.q_capture);
      slot.T_base_sensor = capture_state.T_base_link[sensor_link_[i]] * s.T_frame_sensor;
      slot.rays = std::make_shared<const filter::LabelledRays>(self_filter_.apply(
          capture_state.T_base_link, s.model, slot.T_base_sensor, slot.range, config_.floor));
      filter_ms[i] = ms_since(t0);
    }
    if (stale[i]) return;
    const auto t1 = Clock::now();
    if (sets_current(slot)) {
      sets[i] = slot.sets;
      sets_ms[i] = ms_since(t1);
      return;
    }
    classify::SensorSets computed;
    if (config_.method == classify::Method::projection) {
      // The rays' part (min tables, obstacle cells) once per sensor frame; the classification once per sweep.
      if (!slot.prepared) {
        slot.prepared = std::make_shared<const classify::PreparedRays>(
            classify::prepare_rays(lattice_, s, slot.T_base_sensor, *slot.rays, classify_config));
      }
      computed = classify::compute_sensor_sets(*slot.prepared, classify_config);
    } else {
      computed = classify::compute_sensor_sets(lattice_, s, slot.T_base_sensor, *slot.rays, classify_config);
    }
    // Fusion reads P, O and F only (eq. 2 already took R and U out of F): release the rest now,
    // which keeps peak memory at fine resolutions down (6.9 MB per set and sensor at 0.02 m).
    for (VoxelMask* unused : {&computed.R, &computed.U, &computed.V}) VoxelMask().swap(*unused);
    slot.sets = std::make_shared<const classify::SensorSets>(std::move(computed));
    slot.sets_sweep = sweeps_;
    sets[i] = slot.sets;
    sets_ms[i] = ms_since(t1);
  };
  if (config_.threads > 1 && n > 1) {
    std::vector<std::future<void>> jobs;
    for (std::size_t i = 0; i < n; ++i) jobs.push_back(std::async(std::launch::async, process, i));
    for (auto& job : jobs) job.get();
  } else {
    for (std::size_t i = 0; i < n; ++i) process(i);
  }
  for (std::size_t i = 0; i < n; ++i) {
    result.timings.self_filter += filter_ms[i];
    result.timings.sensor_sets += sets_ms[i];
  }

  // Fusion (eq. 3–4) within the swept set, again only when a sensor's sets or staleness changed or
  // C(t) was swept anew; per frame its intersection with C(t) (each formula is C ∩ something).
  t = Clock::now();
  std::vector<std::shared_ptr<const classify::SensorSets>> used(n);
  for (std::size_t i = 0; i < n; ++i) {
    if (!stale[i] && sets[i] && !sets[i]->P.empty()) used[i] = sets[i];
  }
  if (!fused_wide_ || fused_sweep_ != sweeps_ || fused_sets_ != used || fused_stale_ != stale) {
    std::vector<fuse::SensorSetsView> views;
    const VoxelMask empty(lattice_.size(), 0);
    for (std::size_t i = 0; i < n; ++i) {
      const classify::SensorSets* s = used[i].get();
      views.push_back(fuse::SensorSetsView{config_.sensors[i].name, s ? &s->P : &empty, s ? &s->O : &empty,
                                           s ? &s->F : &empty, stale[i] != 0});
    }
    if (swept_members.empty()) swept_members = swept_->members();
    fused_wide_.reset();  // its memory back before the new one is built
    fused_wide_ = std::make_shared<const fuse::FusionResult>(fuse::fuse(lattice_, swept_members, views));
    fused_sweep_ = sweeps_;
    fused_sets_ = std::move(used);
    fused_stale_ = stale;
  }
  result.fusion = fuse::restricted(*fused_wide_, result.reach.reachable);
  result.timings.fusion = ms_since(t);

  // Obstacle octree: occupied = O(t), free = F(t).
  t = Clock::now();
  result.octree = std::make_shared<const map::ObstacleOctree>(
      lattice_, map::OctreeCells{&result.fusion.obstacle, &result.fusion.free});
  result.timings.octree = ms_since(t);

  // Minimum distance and speed and separation monitoring.
  t = Clock::now();
  dist::RobotGeometry geometry;
  geometry.sample_points_base = robot_.sample_points_base(result.robot_state, config_.sample_spacing, &geometry.link_of_point);
  geometry.link_meshes_base = robot_.collision_meshes_base(result.robot_state);
  geometry.link_names = robot_.link_names();
  const dist::ObstacleIndex obstacles(lattice_, result.fusion.obstacle);
  result.distance = dist::min_distance(geometry, obstacles);
  result.robot_speed = robot_speed(result.robot_state, q, q_dot);
  result.separation = dist::separation(
      config_.separation, dist::SeparationInput{result.distance.min_distance_bound, dist::DistanceKind::bound,
                                                config_.resolution, result.robot_speed});
  result.timings.distance = ms_since(t);

  for (std::size_t i = 0; i < n; ++i) {
    result.sensors.push_back(SensorView{config_.sensors[i].name, slots_[i].T_base_sensor, slots_[i].stamp,
                                        static_cast<bool>(stale[i]), slots_[i].rays});
  }
  result.timings.total = ms_since(start);
  return result;
}

}  // namespace closerange
