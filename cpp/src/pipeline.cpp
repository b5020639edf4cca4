#include <closerange/pipeline.hpp>

#include "background_worker.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <future>
#include <limits>
#include <sstream>
#include <stdexcept>
#include <utility>
#include <variant>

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
  for (std::size_t link = 0; link < robot.link_names().size(); ++link)
    meshes.push_back(robot.collision_mesh(static_cast<int>(link)));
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
    const auto [width, height] = model_size(s.model);
    if (width <= 0 || height <= 0 || static_cast<long>(width) * height > sensor::kMaxRays) {
      throw std::invalid_argument("sensors[" + s.name + "]: " + std::to_string(width) + " x " + std::to_string(height) +
                                  " rays: each must be > 0 and at most " + std::to_string(sensor::kMaxRays) +
                                  " in all");
    }
    // The classifiers bracket azimuths over one turn only (the setup file rejects such beams too).
    if (sensor::beams_wrap(s.model)) {
      throw std::invalid_argument("sensors[" + s.name + "].angle: " + std::to_string(width) +
                                  " beams wrap onto each other (they must span less than a full turn)");
    }
    const int link = robot_.link_index(s.frame);
    if (link < 0) {
      throw std::invalid_argument("sensors[" + s.name + "].frame: unknown link '" + s.frame + "' in the robot model");
    }
    sensor_link_.push_back(link);
  }
  if (!(config_.joint_state_timeout > 0.0)) throw std::invalid_argument("robot.joint_state_timeout: must be positive");
  slots_.resize(config_.sensors.size());
  // Each sensor's rays allocated and touched once now (as the tables), for its first frame to rewrite.
  for (std::size_t i = 0; i < slots_.size(); ++i) {
    const auto [width, height] = model_size(config_.sensors[i].model);
    const auto n = static_cast<std::size_t>(width) * static_cast<std::size_t>(height);
    slots_[i].spare_rays = std::make_shared<filter::LabelledRays>();
    slots_[i].spare_rays->range.value.assign(n, 0.0f);
    slots_[i].spare_rays->label.assign(n, filter::RayLabel::none);
  }
  if (config_.method == classify::Method::projection) {
    // Each camera's min tables allocated and touched once now, sized for its pose at q = 0, so that its first
    // frame costs what the next ones do (the previous frame's table is reused from then on).
    const robot::RobotState zero = robot_.state(Eigen::VectorXd::Zero(robot_.joint_names().size()));
    for (std::size_t i = 0; i < slots_.size(); ++i) {
      const sensor::Sensor& s = config_.sensors[i];
      if (!std::holds_alternative<sensor::DepthCamera>(s.model)) continue;
      slots_[i].spare_table =
          classify::reserve_table(lattice_, s, zero.T_base_link[sensor_link_[i]] * s.T_frame_sensor);
    }
  }
  const Box box = lattice_.bounds();
  for (int corner = 0; corner < 8; ++corner) {
    const Vec3 p((corner & 1) ? box.max.x() : box.min.x(), (corner & 2) ? box.max.y() : box.min.y(),
                 (corner & 4) ? box.max.z() : box.min.z());
    box_radius_xy_ = std::max(box_radius_xy_, std::hypot(p.x(), p.y()));
    box_radius_ = std::max(box_radius_, p.norm());
  }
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
  slot.invalidate();
}

void Pipeline::set_camera_model(int sensor, const sensor::DepthCamera& camera) {
  if (sensor < 0 || sensor >= static_cast<int>(slots_.size())) throw std::invalid_argument("sensor index out of range");
  auto* current = std::get_if<sensor::DepthCamera>(&config_.sensors[sensor].model);
  if (!current) throw std::invalid_argument(config_.sensors[sensor].name + ": not a depth camera");
  if (camera.width != current->width || camera.height != current->height) {
    throw std::invalid_argument(config_.sensors[sensor].name + ": camera info size differs from the setup");
  }
  if (!(camera.fx > 0) || !(camera.fy > 0))
    throw std::invalid_argument(config_.sensors[sensor].name + ": camera info fx, fy must be positive");
  const bool changed =
      camera.fx != current->fx || camera.fy != current->fy || camera.cx != current->cx || camera.cy != current->cy;
  const double range_min = current->range_min, range_max = current->range_max;
  *current = camera;
  current->range_min = range_min;
  current->range_max = range_max;
  if (changed) {
    // The kept frame's rays, their preparation and its sets came from the old intrinsics: all of
    // them are made again at the next update, as a pipeline built with the new ones makes them.
    slots_[sensor].invalidate();
  }
}

double Pipeline::robot_speed(const Points3& now, const Eigen::VectorXd& q, const Eigen::VectorXd& q_dot) const {
  if (q_dot.size() != q.size() || !q_dot.allFinite() || q_dot.isZero()) return 0.0;
  // The fastest sample point under a small step along q_dot (a finite-difference Jacobian).
  constexpr double kDt = 1e-3;
  const Points3 next = robot_.sample_points_base(robot_.state(q + kDt * q_dot), config_.sample_spacing);
  return (next - now).rowwise().norm().maxCoeff() / kDt;
}

void Pipeline::SensorSlot::invalidate() {
  // use_count 1: no one else reads the rays (results hand them out), so the next frame may rewrite them; they were
  // made non-const (refresh_sensor).
  if (rays.use_count() == 1) spare_rays = std::const_pointer_cast<filter::LabelledRays>(rays);
  rays.reset();
  if (prepared) spare_table = prepared->rays;  // its storage, for the next frame's table
  prepared.reset();
  retire_sets();
}

void Pipeline::SensorSlot::moved() { retire_sets(); }

void Pipeline::SensorSlot::retire_sets() {
  if (!sets) return;
  // Only sets of the bits path are worth their storage (the others are packed from masks, `all` goes to frames).
  if (!sets->all) {
    spare_sets.push_back(std::move(sets));
    if (spare_sets.size() > kSpareSets) spare_sets.erase(spare_sets.begin());
  }
  sets.reset();
}

std::shared_ptr<Pipeline::KeptSets> Pipeline::SensorSlot::recycled_sets() {
  // use_count 1: only this slot holds the spare (the fusion names sets by id and holds none), so no one reads it while
  // it is rewritten.
  for (auto it = spare_sets.begin(); it != spare_sets.end(); ++it) {
    if (it->use_count() != 1) continue;
    std::shared_ptr<KeptSets> spare = std::move(*it);
    spare_sets.erase(it);
    return spare;
  }
  return std::make_shared<KeptSets>();
}

Pipeline::KeptSweep::KeptSweep() = default;

// worker_, the last member, goes first: its thread is joined before next_ (the future it fills) goes.
Pipeline::KeptSweep::~KeptSweep() = default;

Pipeline::KeptSweep::Sweep Pipeline::KeptSweep::sweep_at(const Pipeline& pipeline, const Eigen::VectorXd& q) {
  const robot::RobotState state = pipeline.robot_.state(q);
  std::vector<int> link_of_reach_point;
  const Points3 reach_points =
      pipeline.robot_.sample_points_base(state, reach_spacing(pipeline.config_), &link_of_reach_point);
  // (the byte ticks straight from the sweep: compact(compute(...)) without its float times)
  return std::make_shared<const reach::CompactReachableSet>(
      pipeline.reach_.compute_compact(pipeline.lattice_, state, reach_points, link_of_reach_point));
}

std::future<Pipeline::KeptSweep::Sweep> Pipeline::KeptSweep::submit(const Pipeline& pipeline, const Eigen::VectorXd& q,
                                                                    FrameResult& out) {
  const auto t0 = Clock::now();
  const bool busy = worker_->busy();  // a discarded next sweep still running: submit waits for it
  std::future<Sweep> swept = worker_->submit([&pipeline, q] { return sweep_at(pipeline, q); });
  if (busy) {
    out.reach_waited = true;
    out.timings.reach_wait += ms_since(t0);
  }
  return swept;
}

void Pipeline::KeptSweep::reach_at(const Pipeline& pipeline, const Eigen::VectorXd& q, FrameResult& out) {
  const PipelineConfig& config = pipeline.config_;
  const robot::RobotModel& robot = pipeline.robot_;
  const double slack = config.reach_slack;
  if (config.background_sweep && slack > 0.0 && !worker_) worker_ = std::make_unique<BackgroundWorker<Sweep>>();
  double tau = swept_ ? robot.transfer_time(swept_q_, q) : std::numeric_limits<double>::infinity();
  out.reach_swept = !(tau <= slack);
  if (out.reach_swept) {
    // The kept sweep cannot serve: the next one takes over if it can, else a sweep at q. Either
    // way the next one is done with (one in flight and not taken finishes on the worker unread).
    std::optional<Eigen::VectorXd> next_q = std::move(next_q_);
    std::future<Sweep> next = std::move(next_);
    next_q_.reset();
    Sweep fresh;
    if (next_q) {
      const double tau_next = robot.transfer_time(*next_q, q);
      if (tau_next <= slack) {
        if (next.valid()) {
          const auto t0 = Clock::now();
          out.reach_waited = next.wait_for(std::chrono::seconds(0)) != std::future_status::ready;
          fresh = next.get();  // rethrows what the sweep threw on the worker
          if (out.reach_waited) out.timings.reach_wait += ms_since(t0);
        } else {
          fresh = sweep_at(pipeline, *next_q);  // without the thread: the same sweep, here
        }
        out.reach_background = true;
        swept_q_ = std::move(*next_q);
        tau = tau_next;
      }
    }
    if (!fresh) {
      fresh = worker_ ? submit(pipeline, q, out).get() : sweep_at(pipeline, q);
      swept_q_ = q;
      tau = 0.0;
    }
    swept_ = std::move(fresh);
    ++sweeps_;
  }
  // The next sweep starts at the first frame the robot is kBackgroundTrigger of the slack away
  // from the kept one: a function of the joint states alone, as is the frame it takes over at.
  if (slack > 0.0 && !next_q_ && tau >= PipelineConfig::kBackgroundTrigger * slack) {
    next_q_ = q;
    if (worker_) next_ = submit(pipeline, q, out);
  }
  out.reach_source = swept_;
  out.reach_tau = tau;
  out.reach_horizon = config.horizon;
}

double Pipeline::place_sensor(std::size_t i, const Isometry3& T_now_capture) {
  SensorSlot& slot = slots_[i];
  if (!slot.stamp) return 0.0;
  if (!slot.rays) {  // a new frame: placed when its rays are made
    slot.T_now_capture = T_now_capture;
    return 0.0;
  }
  // The kept preparation and sets hold for the transform they were made with. Any point of the box
  // moves by at most |Δt| + angle(ΔR)·(its distance from B's origin) between the two.
  const Isometry3 delta = slot.T_now_capture.inverse() * T_now_capture;
  const double deviation = delta.translation().norm() + Eigen::AngleAxisd(delta.rotation()).angle() * box_radius_;
  if (deviation <= kMotionTolerance) return deviation;
  slot.T_now_capture = T_now_capture;
  slot.T_base_sensor = T_now_capture * slot.T_capture_sensor;
  slot.moved();
  return 0.0;
}

Pipeline::SensorStep Pipeline::refresh_sensor(std::size_t i, double stamp, const classify::Config& classify_config,
                                              const fuse::CellWindow& within) {
  SensorSlot& slot = slots_[i];
  const sensor::Sensor& s = config_.sensors[i];
  SensorStep step;
  step.stale = !slot.stamp || stamp - *slot.stamp > s.timeout;
  if (!slot.stamp) return step;
  if (!slot.rays) {
    // The self filter runs in B(t_i) at the capture joint state: the robot's geometry moves with B.
    const auto t0 = Clock::now();
    const robot::RobotState capture_state = robot_.state(slot.q_capture);
    slot.T_capture_sensor = capture_state.T_base_link[sensor_link_[i]] * s.T_frame_sensor;
    std::shared_ptr<filter::LabelledRays> rays =
        slot.spare_rays ? std::move(slot.spare_rays) : std::make_shared<filter::LabelledRays>();
    self_filter_.apply(capture_state.T_base_link, s.model, slot.T_capture_sensor, slot.range, config_.floor, *rays);
    slot.rays = std::move(rays);
    slot.T_base_sensor = slot.T_now_capture * slot.T_capture_sensor;
    step.filter_ms = ms_since(t0);
  }
  if (step.stale) return step;
  const auto t1 = Clock::now();
  if (!slot.sets_current(sweep_.id())) {
    slot.retire_sets();
    std::shared_ptr<KeptSets> kept;
    // The sets computed as byte masks (all_sensor_sets keeps every one for the frame, SensorView::sets; the
    // traversal makes masks), P, O and F then packed: every member lies in the swept set (restrict_to), so within
    // its window.
    auto keep_packed = [&](std::shared_ptr<classify::SensorSets> computed) {
      kept = std::make_shared<KeptSets>();
      for (const auto& [mask, bits] :
           {std::pair{&computed->P, &kept->P}, {&computed->O, &kept->O}, {&computed->F, &kept->F}})
        if (!mask->empty()) fuse::pack_into(lattice_, *mask, within, *bits);  // an empty mask: the empty set
      kept->written_begin = 0;                                                // members anywhere in the words
      kept->written_end = std::max({kept->P.word_count(), kept->O.word_count(), kept->F.word_count()});
      if (config_.all_sensor_sets) kept->all = std::move(computed);
    };
    if (config_.method == classify::Method::projection) {
      // The rays' part (min tables, obstacle cells) once per sensor frame; the classification once per sweep.
      if (!slot.prepared) {
        slot.prepared = std::make_shared<const classify::PreparedRays>(classify::prepare_rays(
            lattice_, s, slot.T_base_sensor, *slot.rays, classify_config, std::move(slot.spare_table)));
      } else if (slot.prepared->T_base_sensor.matrix() != slot.T_base_sensor.matrix()) {
        // The platform moved the frame (place_sensor): its min tables do not depend on the pose and stay; only
        // the obstacle points are binned anew (bit for bit what prepare_rays makes at the new pose).
        slot.prepared = std::make_shared<const classify::PreparedRays>(
            classify::place_prepared(*slot.prepared, slot.T_base_sensor));
      }
      if (config_.all_sensor_sets) {
        auto computed = std::make_shared<classify::SensorSets>();
        classify::compute_sensor_sets_into(*slot.prepared, classify_config, *computed);
        keep_packed(std::move(computed));
      } else {
        // Straight into bits (no byte masks): P, O and F as they are, restricted to the swept set, computed into a
        // retired frame's bits when there is one free, so that only the words that frame wrote are cleared (measured,
        // a 921-ray laser at 0.02 m: 3.7 -> 1.4 M instructions per frame, sets p50 0.18 -> 0.13 ms).
        kept = slot.recycled_sets();
        classify::SensorBits bits;
        bits.P = std::move(kept->P), bits.O = std::move(kept->O), bits.F = std::move(kept->F);
        bits.written_begin = kept->written_begin, bits.written_end = kept->written_end;
        classify::compute_sensor_bits_into(*slot.prepared, classify_config, bits);
        kept->P = std::move(bits.P), kept->O = std::move(bits.O), kept->F = std::move(bits.F);
        kept->written_begin = bits.written_begin, kept->written_end = bits.written_end;
      }
    } else {
      keep_packed(std::make_shared<classify::SensorSets>(
          classify::compute_sensor_sets(lattice_, s, slot.T_base_sensor, *slot.rays, classify_config)));
    }
    kept->id = ++slot.sets_made;
    slot.sets = std::move(kept);
    slot.sets_sweep = sweep_.id();
  }
  step.sets = slot.sets;
  step.sets_ms = ms_since(t1);
  return step;
}

const fuse::FusedBits& Pipeline::KeptFusion::fused(const Pipeline& pipeline, const SweepCells& sweep,
                                                   const std::vector<SensorStep>& steps) {
  const std::size_t n = steps.size();
  std::vector<const KeptSets*> used(n, nullptr);
  std::vector<std::uint64_t> ids(n, 0);
  std::vector<uint8_t> stale(n);
  for (std::size_t i = 0; i < n; ++i) {
    stale[i] = steps[i].stale ? 1 : 0;
    if (!steps[i].stale && steps[i].sets) used[i] = steps[i].sets.get(), ids[i] = steps[i].sets->id;
  }
  if (valid_ && sweep_ == sweep.sweep && sets_ == ids && stale_ == stale) return fused_;
  std::vector<fuse::SensorBitsView> views;
  for (std::size_t i = 0; i < n; ++i) {
    const KeptSets* s = used[i];  // none: the empty sets (null views)
    auto set = [&](const fuse::CellBits KeptSets::*member) -> const fuse::CellBits* {
      return s != nullptr && (s->*member).size() != 0 ? &(s->*member) : nullptr;
    };
    fuse::SensorBitsView view{pipeline.config_.sensors[i].name, set(&KeptSets::P), set(&KeptSets::O), set(&KeptSets::F),
                              stale[i] != 0};
    if (s != nullptr) view.words_begin = s->written_begin, view.words_end = s->written_end;  // its members' words
    views.push_back(view);
  }
  valid_ = false;                                          // until the fusion below is complete (it may throw)
  fuse::fuse_bits_into(sweep.members, views, {}, fused_);  // in the kept buffers
  valid_ = true;
  sweep_ = sweep.sweep;
  sets_ = std::move(ids);
  stale_ = std::move(stale);
  return fused_;
}

std::shared_ptr<const dist::ObstacleIndex> Pipeline::KeptObstacleIndex::index(const Lattice& lattice,
                                                                              const fuse::CellBits& obstacle,
                                                                              const fuse::CellWindow& within,
                                                                              bool& reused) {
  reused = index_ && cells_ == obstacle;
  if (reused) return index_;
  index_.reset();  // its memory back first
  index_ = std::make_shared<const dist::ObstacleIndex>(lattice, obstacle, within);
  cells_ = obstacle;
  return index_;
}

std::optional<double> Pipeline::unseen_bound(const Lattice& lattice, const dist::RobotGeometry& geometry,
                                             const fuse::CellBits& reachable, const fuse::CellBits& free,
                                             const fuse::CellWindow& within, fuse::CellBits& scratch) {
  // O(t) ∪ unknown(t) = C(t) \ F(t), since O(t) ⊆ C(t) and F(t) ∩ O(t) = ∅; all of it inside `within`.
  fuse::CellBits& unseen = scratch;
  unseen.assign(reachable.size());
  bool any = false;
  for (std::size_t w = 0; w < reachable.word_count(); ++w) {
    unseen.words()[w] = reachable.words()[w] & ~free.words()[w];
    any = any || unseen.words()[w] != 0;
  }
  // A robot surface sample point inside such a cell makes the bound 0 exactly (the geometry touches
  // the cell's box), and 0 is a lower bound in any case: then no index over the set is built.
  for (Eigen::Index k = 0; k < geometry.sample_points_base.rows(); ++k) {
    const Vec3i cell = lattice.cell_of(geometry.sample_points_base.row(k).transpose());
    if (lattice.contains(cell) && unseen.test(lattice.index(cell))) return 0.0;
  }
  if (within.empty() || !any) return std::nullopt;
  // The set's cells near the robot first: the window of the robot's bounding box grown by `grow` cells
  // (one more against the rounding of cell_of). Every cell outside it lies farther than grow·r from the
  // robot's geometry, so a bound within grow·r found inside the window is the bound over the whole set.
  Vec3 lo = Vec3::Constant(std::numeric_limits<double>::infinity()), hi = -lo;
  for (Eigen::Index k = 0; k < geometry.sample_points_base.rows(); ++k) {
    lo = lo.cwiseMin(geometry.sample_points_base.row(k).transpose());
    hi = hi.cwiseMax(geometry.sample_points_base.row(k).transpose());
  }
  for (const TriangleMesh& mesh : geometry.link_meshes_base) {
    if (mesh.vertices.rows() == 0) continue;
    lo = lo.cwiseMin(mesh.vertices.colwise().minCoeff().transpose());
    hi = hi.cwiseMax(mesh.vertices.colwise().maxCoeff().transpose());
  }
  const int grow = std::max(2, static_cast<int>(std::ceil(kUnseenNear / lattice.resolution())));
  auto bound_within = [&](const fuse::CellWindow& w) -> std::optional<double> {
    if (w.empty()) return std::nullopt;
    const dist::ObstacleIndex index(lattice, unseen, w);  // the members within w, its faces the lattice's
    if (index.empty()) return std::nullopt;
    return dist::min_distance(geometry, index).min_distance_bound;
  };
  if (lo.allFinite() && hi.allFinite()) {
    const fuse::CellWindow near = fuse::CellWindow{lattice.cell_of(lo) - lattice.min_cell() - Vec3i::Constant(grow + 1),
                                                   lattice.cell_of(hi) - lattice.min_cell() + Vec3i::Constant(grow + 2)}
                                      .intersect(within);
    const std::optional<double> near_bound = bound_within(near);
    if (near_bound && *near_bound <= grow * lattice.resolution()) return near_bound;
  }
  return bound_within(within);
}

double Pipeline::age_margin(std::size_t i, double stamp, const FrameMotion& motion, double motion_deviation) const {
  if (!slots_[i].stamp) return 0.0;
  const double age = std::max(0.0, stamp - *slots_[i].stamp);
  double margin = config_.separation.human_speed * age + motion_deviation;
  if (!motion.sensors.empty()) {
    margin += motion.sensors[i].platform_margin;
  } else if (const auto& platform = config_.robot.platform) {
    margin += std::hypot(platform->max_velocity_x, platform->max_velocity_y) * age +
              platform->max_velocity_yaw * age * box_radius_xy_;
  }
  return margin;
}

FrameResult Pipeline::update(double stamp, const Eigen::VectorXd& q, const Eigen::VectorXd& q_dot) {
  return update(stamp, q, q_dot, FrameMotion{});
}

FrameResult Pipeline::update(double stamp, const Eigen::VectorXd& q, const Eigen::VectorXd& q_dot,
                             const FrameMotion& motion) {
  const auto start = Clock::now();
  if (!motion.sensors.empty() && motion.sensors.size() != config_.sensors.size()) {
    throw std::invalid_argument("motion: " + std::to_string(motion.sensors.size()) + " sensor motions for " +
                                std::to_string(config_.sensors.size()) + " sensors");
  }
  for (std::size_t i = 0; i < motion.sensors.size(); ++i) {
    const SensorMotion& m = motion.sensors[i];
    // An infinite margin is allowed: a base whose motion nothing bounds (min_distance_now 0).
    if (!m.T_now_capture.matrix().allFinite() || !(m.platform_margin >= 0.0)) {
      throw std::invalid_argument("motion of " + config_.sensors[i].name +
                                  ": the transform must be finite and the margin >= 0 (not NaN)");
    }
  }
  if (!(motion.joint_state_age >= 0.0)) {
    throw std::invalid_argument("joint_state_age: must be >= 0");
  }
  FrameResult result;
  result.stamp = stamp;

  // C(t): the robot's reachable space within the horizon at the current joint state.
  auto t = Clock::now();
  result.robot_state = robot_.state(q);
  sweep_.reach_at(*this, q, result);  // C(t) is the kept sweep's cells of ticks below reach_threshold
  result.timings.reachability = ms_since(t);
  // The swept set as a mask, built only when a sensor classifies or the sweep is new.
  VoxelMask swept_members;
  auto sweep_members = [&]() -> const VoxelMask& {
    if (swept_members.empty()) swept_members = sweep_.sweep().members();
    return swept_members;
  };
  // The sweep's members as bits and their window, once per sweep, in one pass over its ticks
  // (counted in the fusion's time, as packing C(t) is: both are the fusion's input).
  t = Clock::now();
  const reach::CompactReachableSet& kept = sweep_.sweep();
  if (!sweep_cells_.valid || sweep_cells_.sweep != sweep_.id()) {
    sweep_cells_.valid = false;  // until complete (it may throw)
    sweep_cells_.window =
        fuse::pack_below_into(lattice_, kept.ticks, reach::CompactReachableSet::kUnreachable, sweep_cells_.members);
    sweep_cells_.sweep = sweep_.id();
    sweep_cells_.valid = true;
  }
  const fuse::CellWindow& window = sweep_cells_.window;
  // C(t) ⊆ the sweep: within its window, straight from the ticks (reach::advanced_members as bits).
  const uint8_t reach_threshold = reach::advanced_threshold(kept, result.reach_tau, result.reach_horizon);
  if (reach_threshold == reach::CompactReachableSet::kUnreachable) {
    result.reachable = sweep_cells_.members;  // every tick in: C(t) is the sweep
  } else {
    // Only the words holding a member of the sweep (C(t) ⊆ the sweep): about a third of the window's.
    fuse::pack_below_into(kept.ticks, reach_threshold, sweep_cells_.members, result.reachable);
  }
  double fusion_ms = ms_since(t);

  // Per sensor: self filter (once per new frame, at its capture time), then its sets within the
  // swept set (once per frame and sweep: each cell is classified on its own, so restricting to a
  // superset of C(t) changes nothing inside C(t), and fusion reads only C(t)).
  const std::size_t n = config_.sensors.size();
  classify::Config classify_config;
  classify_config.free_space = config_.free_space;
  classify_config.method = config_.method;
  classify_config.outputs = classify::Outputs::fusion_only;  // fusion reads P, O, F (eq. 2 took R, U out of F)
  if (config_.all_sensor_sets) classify_config.outputs = classify::Outputs::all;
  // Each sensor's frame placed in B(t) (SPEC §1.10): a frame that moved is prepared and classified anew.
  std::vector<double> deviation(n, 0.0);
  for (std::size_t i = 0; i < n; ++i) {
    deviation[i] = place_sensor(i, motion.sensors.empty() ? Isometry3::Identity() : motion.sensors[i].T_now_capture);
  }
  for (const SensorSlot& slot : slots_) {
    if (slot.stamp && !slot.sets_current(sweep_.id())) {
      // The projection reads the sweep's members as the bits made above (no mask of the lattice's size per
      // frame); the traversal takes the mask.
      if (config_.method == classify::Method::projection) {
        classify_config.restrict_bits = &sweep_cells_.members;
      } else {
        classify_config.restrict_to = sweep_members();
      }
      break;
    }
  }
  std::vector<SensorStep> steps(n);
  if (config_.threads > 1 && n > 1) {
    std::vector<std::future<SensorStep>> jobs;
    for (std::size_t i = 0; i < n; ++i) {
      jobs.push_back(
          std::async(std::launch::async, [&, i] { return refresh_sensor(i, stamp, classify_config, window); }));
    }
    for (std::size_t i = 0; i < n; ++i) steps[i] = jobs[i].get();
  } else {
    for (std::size_t i = 0; i < n; ++i) steps[i] = refresh_sensor(i, stamp, classify_config, window);
  }
  swept_members = VoxelMask();  // its memory back before the frame's later stages
  for (const SensorStep& step : steps) {
    result.timings.self_filter += step.filter_ms;
    result.timings.sensor_sets += step.sets_ms;
  }

  // Fusion (eq. 3–4) within the swept set, again only when a sensor's sets or staleness changed or
  // C(t) was swept anew; per frame its intersection with C(t) (each formula is C ∩ something).
  t = Clock::now();
  // On bit sets, 64 cells a word; words with no member of the sweep (of C(t)) skipped.
  const fuse::FusedBits& wide = fusion_.fused(*this, sweep_cells_, steps);
  result.fusion = fuse::restricted(wide, result.reachable);
  result.timings.fusion = fusion_ms + ms_since(t);

  // Data age (SPEC §1.10): what O(t) stands for may have moved m_i since sensor i saw it.
  std::vector<double> margins(n, 0.0);
  for (std::size_t i = 0; i < n; ++i) {
    margins[i] = age_margin(i, stamp, motion, deviation[i]);
    if (!steps[i].stale) result.age_margin = std::max(result.age_margin, margins[i]);
  }
  result.joint_state_age = motion.joint_state_age;
  result.joint_state_stale = !(motion.joint_state_age <= config_.joint_state_timeout);

  if (!config_.octree_and_distance) {  // the sets alone: no octree, distance or separation, speed factor 0
    result.separation.speed_factor = 0.0;
    result.separation.allowed_speed = 0.0;
    add_sensor_views(result, steps, margins);
    result.timings.total = ms_since(start);
    return result;
  }

  // Obstacle octree: occupied = O(t), free = F(t); every member within the sweep's window.
  t = Clock::now();
  result.octree = std::make_shared<const map::ObstacleOctree>(
      lattice_, map::OctreeBits{&result.fusion.obstacle, &result.fusion.free, &window});
  result.timings.octree = ms_since(t);

  // Minimum distance and speed and separation monitoring.
  t = Clock::now();
  dist::RobotGeometry geometry;
  geometry.sample_points_base =
      robot_.sample_points_base(result.robot_state, config_.sample_spacing, &geometry.link_of_point);
  geometry.link_meshes_base = robot_.collision_meshes_base(result.robot_state);
  geometry.link_names = robot_.link_names();
  const auto obstacles = obstacles_.index(lattice_, result.fusion.obstacle, window, result.obstacles_reused);
  result.distance = dist::min_distance(geometry, *obstacles);
  // Unseen space (SPEC §1.8): the same bound to O(t) ∪ unknown(t), near the robot first.
  result.min_distance_unseen_bound =
      unseen_bound(lattice_, geometry, result.reachable, result.fusion.free, window, unseen_scratch_);
  // min_distance_now: the bound less the data-age margin (SPEC §1.10), computed above.
  auto now = [&](const std::optional<double>& bound) -> std::optional<double> {
    if (!bound) return std::nullopt;
    return std::min(*bound, std::max(0.0, *bound - result.age_margin));
  };
  result.min_distance_now = now(result.distance.min_distance_bound);
  result.robot_speed = robot_speed(geometry.sample_points_base, q, q_dot);
  const std::optional<double> monitored = config_.unseen == PipelineConfig::Unseen::obstacle
                                              ? now(result.min_distance_unseen_bound)
                                              : result.min_distance_now;
  result.separation = dist::separation(
      config_.separation,
      dist::SeparationInput{monitored, dist::DistanceKind::bound, config_.resolution, result.robot_speed});
  if (result.joint_state_stale) {
    // The robot's pose is not known now: stop (SPEC §3.1 robot.joint_state_timeout).
    result.separation.speed_factor = 0.0;
    result.separation.allowed_speed = 0.0;
  }
  result.timings.distance = ms_since(t);

  add_sensor_views(result, steps, margins);
  result.timings.total = ms_since(start);
  return result;
}

void Pipeline::add_sensor_views(FrameResult& result, const std::vector<SensorStep>& steps,
                                const std::vector<double>& margins) const {
  for (std::size_t i = 0; i < config_.sensors.size(); ++i) {
    std::optional<double> age;
    if (slots_[i].stamp) age = result.stamp - *slots_[i].stamp;
    result.sensors.push_back(SensorView{config_.sensors[i].name, slots_[i].T_base_sensor, slots_[i].stamp, age,
                                        margins[i], steps[i].stale, slots_[i].rays,
                                        !steps[i].stale && steps[i].sets ? steps[i].sets->all : nullptr});
  }
}

}  // namespace closerange
