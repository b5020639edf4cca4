#include "bindings.hpp"
#include "convert.hpp"
#include "voxel_mask.hpp"

#include <nanobind/stl/array.h>
#include <nanobind/stl/optional.h>
#include <nanobind/stl/pair.h>
#include <nanobind/stl/shared_ptr.h>
#include <nanobind/stl/tuple.h>
#include <nanobind/stl/variant.h>
#include <closerange/core/voxel_sets.hpp>
#include <closerange/filter/labelled_points.hpp>
#include <closerange/pipeline.hpp>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <span>

namespace closerange::python {
namespace {

using Array1f = nb::ndarray<nb::numpy, const float, nb::ndim<1>, nb::c_contig>;

//! Labels as their uint8 values (RayLabel).
std::vector<uint8_t> labels_u8(const std::vector<filter::RayLabel>& labels) {
  std::vector<uint8_t> out(labels.size());
  for (std::size_t i = 0; i < labels.size(); ++i) out[i] = static_cast<uint8_t>(labels[i]);
  return out;
}

//! A frame's set (bits) as a (nz, ny, nx) bool array, made on request.
MaskOut mask_array(const Pipeline& p, const FrameResult& r, const std::string& which) {
  const fuse::CellBits* bits = which == "obstacle"    ? &r.fusion.obstacle
                               : which == "measured"  ? &r.fusion.measured
                               : which == "free"      ? &r.fusion.free
                               : which == "reachable" ? &r.reachable
                                                      : nullptr;
  if (!bits) throw std::invalid_argument("mask: one of obstacle, measured, free, reachable (got " + which + ")");
  return to_numpy(bits->bytes(), p.lattice());
}

}  // namespace

void bind_pipeline(nb::module_& m) {
  nb::enum_<PipelineConfig::Unseen>(m, "Unseen",
                                    "What the speed factor's distance counts (SPEC §3.1 separation.unseen).")
      .value("ignore", PipelineConfig::Unseen::ignore, "only O(t) (the paper's): min_distance_now")
      .value("obstacle", PipelineConfig::Unseen::obstacle,
             "O(t) and the unseen space: the unseen bound, age-corrected");
  nb::class_<PipelineConfig>(m, "PipelineConfig",
                             "Configuration of the whole pipeline (SPEC §3.1, typed). Nested configs are edited in "
                             "place (config.robot.base_frame = ...); lists and dicts are assigned whole.")
      .def(nb::init<>())
      .def_rw("robot", &PipelineConfig::robot, "RobotModelConfig: URDF, base frame, platform, velocity overrides")
      .def_rw("padding", &PipelineConfig::padding, "[m] self-filter inflation")
      .def_rw("sample_spacing", &PipelineConfig::sample_spacing, "[m] robot surface sample points")
      .def_rw("horizon", &PipelineConfig::horizon, "[s] close-range time horizon T")
      .def_rw("resolution", &PipelineConfig::resolution, "[m] leaf size r")
      .def_rw("bounds", &PipelineConfig::bounds, "Box: the map box in B [m]")
      .def_rw("sensors", &PipelineConfig::sensors, "list of Sensor (assigned whole)")
      .def_rw("floor", &PipelineConfig::floor, "Floor or None")
      .def_rw("free_space", &PipelineConfig::free_space, "FreeSpace")
      .def_rw("method", &PipelineConfig::method, "Method")
      .def_rw("separation", &PipelineConfig::separation, "SeparationConfig")
      .def_rw("threads", &PipelineConfig::threads, "sensors processed in parallel when > 1")
      .def_rw("reach_slack", &PipelineConfig::reach_slack, "[s] C(t) is swept for T + reach_slack and reused")
      .def_rw("background_sweep", &PipelineConfig::background_sweep,
              "the next sweep of C(t) on a thread of its own (same results either way)")
      .def_rw("joint_state_timeout", &PipelineConfig::joint_state_timeout,
              "[s] an older joint state makes the frame report it, speed factor 0")
      .def_rw("unseen", &PipelineConfig::unseen, "Unseen: what the speed factor's distance counts")
      .def_rw("all_sensor_sets", &PipelineConfig::all_sensor_sets,
              "classify every per-sensor set (R, U, V too) and keep them on the frame: Pipeline.sensors_in_reach")
      .def_rw("octree_and_distance", &PipelineConfig::octree_and_distance,
              "False: no octree, minimum distance or separation (speed factor 0), the same sets: for coverage");

  nb::class_<FrameResult>(m, "FrameResult", "Everything one fused frame produced.")
      .def_ro("stamp", &FrameResult::stamp)
      .def_prop_ro("reachable_voxels", [](const FrameResult& r) { return r.fusion.reachable_voxels; })
      .def_prop_ro("obstacle_voxels", [](const FrameResult& r) { return r.fusion.obstacle_voxels; })
      .def_prop_ro("measured_voxels", [](const FrameResult& r) { return r.fusion.measured_voxels; })
      .def_prop_ro("free_voxels", [](const FrameResult& r) { return r.fusion.free_voxels; })
      .def_prop_ro("unknown_voxels", [](const FrameResult& r) { return r.fusion.unknown_voxels; })
      .def_prop_ro("stale_sensors", [](const FrameResult& r) { return r.fusion.stale_sensors; })
      .def_prop_ro("min_distance", [](const FrameResult& r) { return r.distance.min_distance; })
      .def_prop_ro("min_distance_bound", [](const FrameResult& r) { return r.distance.min_distance_bound; })
      .def_prop_ro("robot_point", [](const FrameResult& r) { return r.distance.robot_point; })
      .def_prop_ro("obstacle_point", [](const FrameResult& r) { return r.distance.obstacle_point; })
      .def_prop_ro("link", [](const FrameResult& r) { return r.distance.link_name; })
      .def_prop_ro(
          "link_distances",
          [](const FrameResult& r) {
            std::vector<std::tuple<int, std::optional<double>, std::optional<double>>> out;
            for (std::size_t i = 0; i < r.distance.links.size(); ++i) {
              out.emplace_back(static_cast<int>(i), r.distance.links[i].min_distance,
                               r.distance.links[i].min_distance_bound);
            }
            return out;
          },
          "per link index: (link, min_distance, min_distance_bound)")
      .def_ro("robot_speed", &FrameResult::robot_speed)
      .def_ro("reach_swept", &FrameResult::reach_swept)
      .def_ro("reach_background", &FrameResult::reach_background)
      .def_ro("reach_waited", &FrameResult::reach_waited)
      .def_ro("min_distance_now", &FrameResult::min_distance_now)
      .def_ro("min_distance_unseen_bound", &FrameResult::min_distance_unseen_bound)
      .def_ro("age_margin", &FrameResult::age_margin)
      .def_ro("joint_state_age", &FrameResult::joint_state_age)
      .def_ro("joint_state_stale", &FrameResult::joint_state_stale)
      .def_prop_ro(
          "data_age",
          [](const FrameResult& r) {
            nb::dict d;
            for (const auto& s : r.sensors) {
              if (s.age) d[nb::str(s.name.c_str())] = *s.age;
            }
            return d;
          },
          "{sensor: a_i [s]} for the sensors that have a frame")
      .def_prop_ro(
          "sensor_margins",
          [](const FrameResult& r) {
            nb::dict d;
            for (const auto& s : r.sensors) {
              if (s.age) d[nb::str(s.name.c_str())] = s.margin;
            }
            return d;
          },
          "{sensor: m_i [m]} for the sensors that have a frame")
      .def_prop_ro("separation",
                   [](const FrameResult& r) {
                     const auto& s = r.separation;
                     nb::dict d;
                     d["protective_distance"] = s.protective_distance;
                     d["minimum_distance"] = s.minimum_distance;
                     d["speed_factor"] = s.speed_factor;
                     d["allowed_speed"] = s.allowed_speed;
                     d["margin"] = s.margin;
                     d["human_term"] = s.human_term;
                     d["reaction_term"] = s.reaction_term;
                     d["stopping_term"] = s.stopping_term;
                     d["intrusion_distance"] = s.intrusion_distance;
                     d["human_uncertainty"] = s.human_uncertainty;
                     d["robot_uncertainty"] = s.robot_uncertainty;
                     return d;
                   })
      .def_prop_ro("timings_ms",
                   [](const FrameResult& r) {
                     const auto& t = r.timings;
                     nb::dict d;
                     d["reachability"] = t.reachability;
                     d["self_filter"] = t.self_filter;
                     d["sensor_sets"] = t.sensor_sets;
                     d["fusion"] = t.fusion;
                     d["octree"] = t.octree;
                     d["distance"] = t.distance;
                     d["total"] = t.total;
                     d["reach_wait"] = t.reach_wait;
                     return d;
                   })
      .def_prop_ro("T_base_link",
                   [](const FrameResult& r) {
                     std::vector<Matrix4> out;
                     for (const auto& T : r.robot_state.T_base_link) out.push_back(to_matrix(T));
                     return out;
                   })
      .def(
          "write_octree",
          [](const FrameResult& r, const std::string& path) {
            if (!r.octree)
              throw std::invalid_argument("write_octree: the pipeline was built without octree_and_distance");
            r.octree->write_bt(path);
          },
          nb::arg("path"), "writes the obstacle octree (occupied = O(t), free = F(t)) as a standard .bt")
      .def_prop_ro(
          "sensor_poses",
          [](const FrameResult& r) {
            std::vector<Matrix4> out;
            for (const auto& s : r.sensors) out.push_back(to_matrix(s.T_base_sensor));
            return out;
          },
          "per sensor (config order): T_base_sensor (4, 4) its kept sets were classified at (changes "
          "exactly when its frame is new or was moved in B by more than the pipeline's tolerance)")
      .def("sensor_names", [](const FrameResult& r) {
        std::vector<std::string> out;
        for (const auto& s : r.sensors) out.push_back(s.name);
        return out;
      });

  nb::class_<Pipeline>(m, "Pipeline", "The pipeline of SPEC §1, one fused frame at a time.")
      .def(nb::init<PipelineConfig>(), nb::arg("config"))
      .def_prop_ro("joint_names", [](const Pipeline& p) { return p.robot().joint_names(); })
      .def_prop_ro("link_names", [](const Pipeline& p) { return p.robot().link_names(); })
      .def_prop_ro("lattice", &Pipeline::lattice, nb::rv_policy::reference_internal)
      .def("sensor_index", &Pipeline::sensor_index, nb::arg("name"))
      .def(
          "set_depth_image",
          [](Pipeline& p, int sensor, double stamp, int width, int height, const std::string& encoding,
             bool is_bigendian, int step, nb::bytes data, const Eigen::VectorXd& q) {
            const auto* camera = std::get_if<sensor::DepthCamera>(&p.config().sensors.at(sensor).model);
            if (!camera) throw std::invalid_argument(p.config().sensors.at(sensor).name + ": not a depth camera");
            const std::span<const uint8_t> bytes(static_cast<const uint8_t*>(data.data()), data.size());
            p.set_sensor_frame(sensor, stamp,
                               sensor::from_depth_image(*camera, width, height, encoding, is_bigendian, step, bytes),
                               q);
          },
          nb::arg("sensor"), nb::arg("stamp"), nb::arg("width"), nb::arg("height"), nb::arg("encoding"),
          nb::arg("is_bigendian"), nb::arg("step"), nb::arg("data"), nb::arg("q"),
          "Stores a REP 118 depth image (32FC1 m / 16UC1 mm) captured at `stamp` with joint state q.")
      .def(
          "set_laser_scan",
          [](Pipeline& p, int sensor, double stamp, Array1f ranges, const Eigen::VectorXd& q) {
            const auto* scanner = std::get_if<sensor::LaserScanner>(&p.config().sensors.at(sensor).model);
            if (!scanner) throw std::invalid_argument(p.config().sensors.at(sensor).name + ": not a laser scanner");
            p.set_sensor_frame(
                sensor, stamp,
                sensor::from_laser_scan(*scanner, std::span<const float>(ranges.data(), ranges.shape(0))), q);
          },
          nb::arg("sensor"), nb::arg("stamp"), nb::arg("ranges"), nb::arg("q"),
          "Stores a LaserScan's ranges (N,) float32 [m].")
      .def(
          "set_point_cloud",
          [](Pipeline& p, int sensor, double stamp, const Eigen::Ref<const Points3>& points, const Eigen::VectorXd& q) {
            const auto* lidar = std::get_if<sensor::Lidar>(&p.config().sensors.at(sensor).model);
            if (!lidar) throw std::invalid_argument(p.config().sensors.at(sensor).name + ": not a lidar");
            p.set_sensor_frame(sensor, stamp, sensor::from_point_cloud(*lidar, points), q);
          },
          nb::arg("sensor"), nb::arg("stamp"), nb::arg("points"), nb::arg("q"),
          "Stores a PointCloud2's points (N, 3) float64 [m] in the sensor frame.")
      .def("set_camera_model", &Pipeline::set_camera_model, nb::arg("sensor"), nb::arg("camera"))
      .def("update", nb::overload_cast<double, const Eigen::VectorXd&, const Eigen::VectorXd&>(&Pipeline::update),
           nb::arg("stamp"), nb::arg("q"), nb::arg("q_dot"), nb::call_guard<nb::gil_scoped_release>(),
           "Fuses one frame at `stamp`.")
      .def(
          "update_moved",
          [](Pipeline& p, double stamp, const Eigen::VectorXd& q, const Eigen::VectorXd& q_dot, double joint_state_age,
             const std::vector<Eigen::Matrix4d>& T_now_capture, const std::vector<double>& platform_margin) {
            if (T_now_capture.size() != platform_margin.size())
              throw std::invalid_argument("T_now_capture and platform_margin differ in length");
            FrameMotion motion;
            motion.joint_state_age = joint_state_age;
            for (std::size_t i = 0; i < T_now_capture.size(); ++i) {
              motion.sensors.push_back(
                  SensorMotion{to_isometry(T_now_capture[i], "T_now_capture"), platform_margin[i]});
            }
            nb::gil_scoped_release release;
            return p.update(stamp, q, q_dot, motion);
          },
          nb::arg("stamp"), nb::arg("q"), nb::arg("q_dot"), nb::arg("joint_state_age"), nb::arg("T_now_capture"),
          nb::arg("platform_margin"),
          "Fuses one frame at `stamp` knowing the joint state's age [s] and, with odometry, per sensor (4, 4) "
          "T_B(t)<-B(t_i) and the platform margin [m] of the odometry gaps (both empty: no odometry).")
      .def(
          "obstacle_centres",
          [](const Pipeline& p, const FrameResult& r) {
            const VoxelMask measured = r.fusion.measured.bytes();
            return std::make_pair(centres(p.lattice(), measured),
                                  centres(p.lattice(), difference(r.fusion.obstacle.bytes(), measured)));
          },
          nb::arg("result"), "((M, 3) measured, (K, 3) occluded) obstacle voxel centres [m]")
      .def("mask", &mask_array, nb::arg("result"), nb::arg("which"),
           "a set (obstacle | measured | free | reachable) as a (nz, ny, nx) bool array on the lattice")
      .def(
          "min_time",
          [](const Pipeline& p, const FrameResult& r) {
            const Vec3i dims = p.lattice().dims();
            return to_numpy(r.min_time(), {static_cast<std::size_t>(dims.z()), static_cast<std::size_t>(dims.y()),
                                           static_cast<std::size_t>(dims.x())});
          },
          nb::arg("result"), "min time to reach [s] per cell, (nz, ny, nx) float32, +inf = unreachable")
      .def(
          "free_centres",
          [](const Pipeline& p, const FrameResult& r) { return centres(p.lattice(), r.fusion.free.bytes()); },
          nb::arg("result"))
      .def(
          "reachable_centres",
          [](const Pipeline& p, const FrameResult& r) { return centres(p.lattice(), r.reachable.bytes()); },
          nb::arg("result"))
      .def(
          "write_measured",
          [](const Pipeline& p, const FrameResult& r, const std::string& path) {
            map::ObstacleOctree(p.lattice(), map::OctreeBits{&r.fusion.measured, nullptr}).write_bt(path);
          },
          nb::arg("result"), nb::arg("path"), "writes the measured part M(t) (occupied) as a .bt")
      .def(
          "write_reach",
          [](const Pipeline& p, const FrameResult& r, const std::string& path) {
            map::ObstacleOctree(p.lattice(), map::OctreeBits{&r.reachable, nullptr}).write_bt(path);
          },
          nb::arg("result"), nb::arg("path"), "writes C(t) (occupied) as a .bt")
      .def(
          "robot_meshes",
          [](const Pipeline& p, const FrameResult& r) {
            std::vector<std::pair<Points3, Faces>> out;
            for (const auto& mesh : p.robot().collision_meshes_base(r.robot_state))
              out.emplace_back(mesh.vertices, mesh.faces);
            return out;
          },
          nb::arg("result"), "the robot's collision meshes in B, one ((V, 3), (F, 3)) per link")
      .def(
          "sensor_rays",
          [](const Pipeline&, const FrameResult& r, int sensor) -> nb::object {
            const SensorView& view = r.sensors.at(sensor);
            if (!view.rays) return nb::none();
            const auto& rays = *view.rays;
            const auto h = static_cast<std::size_t>(rays.range.height), w = static_cast<std::size_t>(rays.range.width);
            return nb::make_tuple(to_numpy(std::vector<float>(rays.range.value), {h, w}),
                                  to_numpy(labels_u8(rays.label), {h, w}), to_matrix(view.T_base_sensor));
          },
          nb::arg("result"), nb::arg("sensor"),
          "((H, W) float32 range, (H, W) uint8 labels, (4, 4) T_base_sensor) of the self-filtered frame a sensor "
          "contributed, or None")
      .def(
          "sensors_in_reach",
          [](const Pipeline&, const FrameResult& r) {
            SensorsInReach in = sensors_in_reach(r);
            std::size_t rows = 0;
            std::vector<bool> present;
            for (const uint8_t p : in.present) {
              present.push_back(p != 0);
              rows += p != 0 ? 1 : 0;
            }
            return std::make_tuple(std::move(present),
                                   to_numpy<uint8_t, bool>(std::move(in.observed), {rows, in.cells}),
                                   to_numpy<uint8_t, bool>(std::move(in.robot), {in.cells}));
          },
          nb::arg("result"),
          "([S] bool: sensor has sets at this frame (not stale, a frame), (P, n) bool: P_i ∪ O_i ∪ F_i of each "
          "present sensor on the n cells of C(t) in index order, (n,) bool: in R_i of some present sensor); the "
          "pipeline's own sets, needs PipelineConfig.all_sensor_sets")
      .def(
          "sensor_points",
          [](const Pipeline& p, const FrameResult& r, int sensor) {
            const SensorView& view = r.sensors.at(static_cast<std::size_t>(sensor));
            filter::LabelledPoints points;
            if (view.rays)
              points = filter::labelled_points(p.config().sensors.at(static_cast<std::size_t>(sensor)).model,
                                               view.T_base_sensor, *view.rays);
            const std::size_t n = points.label.size();
            return std::make_tuple(std::move(points.points_base), to_numpy(labels_u8(points.label), {n}),
                                   to_matrix(view.T_base_sensor));
          },
          nb::arg("result"), nb::arg("sensor"),
          "((N, 3) measured points in B, (N,) uint8 labels, (4, 4) T_base_sensor) of the frame a sensor contributed");
}

}  // namespace closerange::python
