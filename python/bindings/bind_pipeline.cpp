#include "bindings.hpp"
#include "convert.hpp"
#include "voxel_mask.hpp"

#include <closerange/pipeline.hpp>
#include <nanobind/stl/optional.h>
#include <nanobind/stl/pair.h>
#include <nanobind/stl/shared_ptr.h>
#include <nanobind/stl/tuple.h>
#include <nanobind/stl/array.h>
#include <nanobind/stl/variant.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <span>

namespace closerange::python {
namespace {

using Array1f = nb::ndarray<nb::numpy, const float, nb::ndim<1>, nb::c_contig>;

sensor::InvalidPolicy invalid_policy(const std::string& name) {
  if (name == "unknown") return sensor::InvalidPolicy::unknown;
  if (name == "free") return sensor::InvalidPolicy::free;
  if (name == "obstacle") return sensor::InvalidPolicy::obstacle;
  throw std::invalid_argument("invalid: must be unknown, free or obstacle (got " + name + ")");
}

//! Centres (N, 3) [m] of the members of a mask.
Points3 centres(const Lattice& lattice, const VoxelMask& mask) {
  Points3 out(static_cast<Eigen::Index>(count(mask)), 3);
  Eigen::Index row = 0;
  for (std::size_t i = 0; i < mask.size(); ++i) {
    if (mask[i]) out.row(row++) = lattice.centre(lattice.cell(i)).transpose();
  }
  return out;
}

//! Members of `a` that are not in `b`.
VoxelMask minus(const VoxelMask& a, const VoxelMask& b) {
  VoxelMask out(a.size());
  for (std::size_t i = 0; i < a.size(); ++i) out[i] = a[i] && !b[i];
  return out;
}

//! A sensor's measured points in B with their labels: (N, 3) and (N,) uint8.
std::pair<Points3, std::vector<uint8_t>> sensor_points(const sensor::SensorModel& model, const SensorView& view) {
  if (!view.rays) return {Points3(0, 3), {}};
  const auto& rays = *view.rays;
  std::vector<Vec3> points;
  std::vector<uint8_t> labels;
  for (int v = 0; v < rays.range.height; ++v) {
    for (int u = 0; u < rays.range.width; ++u) {
      const std::size_t i = static_cast<std::size_t>(v) * rays.range.width + u;
      const float value = rays.range.value[i];
      if (!std::isfinite(value)) continue;
      const Vec3 ray = std::visit([&](const auto& m) { return m.ray(u, v); }, model);
      points.push_back(view.T_base_sensor * (value * ray));
      labels.push_back(static_cast<uint8_t>(rays.label[i]));
    }
  }
  Points3 out(static_cast<Eigen::Index>(points.size()), 3);
  for (std::size_t i = 0; i < points.size(); ++i) out.row(static_cast<Eigen::Index>(i)) = points[i].transpose();
  return {out, labels};
}

}  // namespace

void bind_pipeline(nb::module_& m) {
  nb::class_<PipelineConfig>(m, "PipelineConfig", "Configuration of the whole pipeline (SPEC §3.1, typed).")
      .def(nb::init<>())
      .def_prop_rw(
          "urdf", [](const PipelineConfig& c) { return c.robot.urdf.string(); },
          [](PipelineConfig& c, const std::string& path) { c.robot.urdf = path; })
      .def(
          "add_package_path",
          [](PipelineConfig& c, const std::string& name, const std::string& path) { c.robot.package_paths[name] = path; },
          nb::arg("name"), nb::arg("path"))
      .def_prop_rw(
          "base_frame", [](const PipelineConfig& c) { return c.robot.base_frame; },
          [](PipelineConfig& c, const std::string& name) { c.robot.base_frame = name; })
      .def(
          "set_platform",
          [](PipelineConfig& c, double x, double y, double yaw) { c.robot.platform = robot::PlatformConfig{x, y, yaw}; },
          nb::arg("x"), nb::arg("y"), nb::arg("yaw"), "platform max velocities [m/s, m/s, rad/s]")
      .def(
          "set_joint_velocity",
          [](PipelineConfig& c, const std::string& joint, double velocity) { c.robot.joint_velocity[joint] = velocity; },
          nb::arg("joint"), nb::arg("velocity"))
      .def_rw("padding", &PipelineConfig::padding)
      .def_rw("sample_spacing", &PipelineConfig::sample_spacing)
      .def_rw("horizon", &PipelineConfig::horizon)
      .def_rw("resolution", &PipelineConfig::resolution)
      .def(
          "set_bounds",
          [](PipelineConfig& c, const Vec3& lo, const Vec3& hi) { c.bounds = Box{lo, hi}; }, nb::arg("min"),
          nb::arg("max"))
      .def(
          "set_floor", [](PipelineConfig& c, double z, double margin) { c.floor = filter::Floor{z, margin}; },
          nb::arg("z"), nb::arg("margin"))
      .def(
          "set_free_space",
          [](PipelineConfig& c, const std::string& mode) {
            if (mode == "strict") c.free_space = classify::FreeSpace::strict;
            else if (mode == "paper") c.free_space = classify::FreeSpace::paper;
            else throw std::invalid_argument("fusion.free_space: must be strict or paper (got " + mode + ")");
          },
          nb::arg("mode"))
      .def(
          "set_method",
          [](PipelineConfig& c, const std::string& method) {
            if (method == "projection") c.method = classify::Method::projection;
            else if (method == "traversal") c.method = classify::Method::traversal;
            else throw std::invalid_argument("method: must be projection or traversal (got " + method + ")");
          },
          nb::arg("method"))
      .def_rw("threads", &PipelineConfig::threads)
      .def_rw("reach_slack", &PipelineConfig::reach_slack)
      .def_rw("joint_state_timeout", &PipelineConfig::joint_state_timeout)
      .def_rw("separation", &PipelineConfig::separation)
      .def(
          "set_unseen",
          [](PipelineConfig& c, const std::string& policy) {
            if (policy == "ignore") c.unseen = PipelineConfig::Unseen::ignore;
            else if (policy == "obstacle") c.unseen = PipelineConfig::Unseen::obstacle;
            else throw std::invalid_argument("separation.unseen: must be ignore or obstacle (got " + policy + ")");
          },
          nb::arg("policy"))
      .def(
          "add_sensor",
          [](PipelineConfig& c, const std::string& name, const sensor::SensorModel& model, const std::string& frame,
             const Eigen::Matrix4d& T_frame_sensor, const std::string& invalid, std::array<double, 4> noise,
             double timeout) {
            c.sensors.push_back(sensor::Sensor{name, model, frame, to_isometry(T_frame_sensor, "T_frame_sensor"),
                                               invalid_policy(invalid),
                                               sensor::NoiseModel{noise[0], noise[1], noise[2], noise[3]}, timeout});
          },
          nb::arg("name"), nb::arg("model"), nb::arg("frame"), nb::arg("T_frame_sensor"), nb::arg("invalid"),
          nb::arg("noise"), nb::arg("timeout"),
          "Adds a mounted sensor: model (DepthCamera | LaserScanner | Lidar), pose (4, 4) in `frame`, noise (s0, s1, s2, k).");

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
      .def_prop_ro("link_distances",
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
      .def_ro("min_distance_now", &FrameResult::min_distance_now)
      .def_ro("min_distance_unseen_bound", &FrameResult::min_distance_unseen_bound)
      .def_ro("age_margin", &FrameResult::age_margin)
      .def_ro("joint_state_age", &FrameResult::joint_state_age)
      .def_ro("joint_state_stale", &FrameResult::joint_state_stale)
      .def_prop_ro("data_age",
                   [](const FrameResult& r) {
                     nb::dict d;
                     for (const auto& s : r.sensors) {
                       if (s.age) d[nb::str(s.name.c_str())] = *s.age;
                     }
                     return d;
                   },
                   "{sensor: a_i [s]} for the sensors that have a frame")
      .def_prop_ro("sensor_margins",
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
                     return d;
                   })
      .def_prop_ro("T_base_link",
                   [](const FrameResult& r) {
                     std::vector<Matrix4> out;
                     for (const auto& T : r.robot_state.T_base_link) out.push_back(to_matrix(T));
                     return out;
                   })
      .def("write_octree", [](const FrameResult& r, const std::string& path) { r.octree->write_bt(path); },
           nb::arg("path"), "writes the obstacle octree (occupied = O(t), free = F(t)) as a standard .bt")
      .def_prop_ro("sensor_poses",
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
                               sensor::from_depth_image(*camera, width, height, encoding, is_bigendian, step, bytes), q);
          },
          nb::arg("sensor"), nb::arg("stamp"), nb::arg("width"), nb::arg("height"), nb::arg("encoding"),
          nb::arg("is_bigendian"), nb::arg("step"), nb::arg("data"), nb::arg("q"),
          "Stores a REP 118 depth image (32FC1 m / 16UC1 mm) captured at `stamp` with joint state q.")
      .def(
          "set_laser_scan",
          [](Pipeline& p, int sensor, double stamp, Array1f ranges, const Eigen::VectorXd& q) {
            const auto* scanner = std::get_if<sensor::LaserScanner>(&p.config().sensors.at(sensor).model);
            if (!scanner) throw std::invalid_argument(p.config().sensors.at(sensor).name + ": not a laser scanner");
            p.set_sensor_frame(sensor, stamp,
                               sensor::from_laser_scan(*scanner, std::span<const float>(ranges.data(), ranges.shape(0))),
                               q);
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
              motion.sensors.push_back(SensorMotion{to_isometry(T_now_capture[i], "T_now_capture"), platform_margin[i]});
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
            return std::make_pair(centres(p.lattice(), r.fusion.measured),
                                  centres(p.lattice(), minus(r.fusion.obstacle, r.fusion.measured)));
          },
          nb::arg("result"), "((M, 3) measured, (K, 3) occluded) obstacle voxel centres [m]")
      .def(
          "mask",
          [](const Pipeline& p, const FrameResult& r, const std::string& which) {
            const VoxelMask* mask = which == "obstacle"    ? &r.fusion.obstacle
                                    : which == "measured"  ? &r.fusion.measured
                                    : which == "free"      ? &r.fusion.free
                                    : which == "reachable" ? &r.reach.reachable
                                                           : nullptr;
            if (!mask) throw std::invalid_argument("mask: one of obstacle, measured, free, reachable (got " + which + ")");
            return to_numpy(*mask, p.lattice());
          },
          nb::arg("result"), nb::arg("which"), "a set as a (nz, ny, nx) bool array on the lattice")
      .def(
          "min_time",
          [](const Pipeline& p, const FrameResult& r) {
            const Vec3i dims = p.lattice().dims();
            const std::vector<float> min_time = r.min_time();
            auto* data = new float[min_time.size()];
            std::copy(min_time.begin(), min_time.end(), data);
            nb::capsule owner(data, [](void* d) noexcept { delete[] static_cast<float*>(d); });
            return nb::ndarray<nb::numpy, float, nb::ndim<3>>(
                data, {static_cast<size_t>(dims.z()), static_cast<size_t>(dims.y()), static_cast<size_t>(dims.x())},
                owner);
          },
          nb::arg("result"), "min time to reach [s] per cell, (nz, ny, nx) float32, +inf = unreachable")
      .def(
          "free_centres", [](const Pipeline& p, const FrameResult& r) { return centres(p.lattice(), r.fusion.free); },
          nb::arg("result"))
      .def(
          "reachable_centres",
          [](const Pipeline& p, const FrameResult& r) { return centres(p.lattice(), r.reach.reachable); },
          nb::arg("result"))
      .def(
          "write_measured",
          [](const Pipeline& p, const FrameResult& r, const std::string& path) {
            map::ObstacleOctree(p.lattice(), map::OctreeCells{&r.fusion.measured, nullptr}).write_bt(path);
          },
          nb::arg("result"), nb::arg("path"), "writes the measured part M(t) (occupied) as a .bt")
      .def(
          "write_reach",
          [](const Pipeline& p, const FrameResult& r, const std::string& path) {
            map::ObstacleOctree(p.lattice(), map::OctreeCells{&r.reach.reachable, nullptr}).write_bt(path);
          },
          nb::arg("result"), nb::arg("path"), "writes C(t) (occupied) as a .bt")
      .def(
          "robot_meshes",
          [](const Pipeline& p, const FrameResult& r) {
            std::vector<std::pair<Points3, Faces>> out;
            for (const auto& mesh : p.robot().collision_meshes_base(r.robot_state)) out.emplace_back(mesh.vertices, mesh.faces);
            return out;
          },
          nb::arg("result"), "the robot's collision meshes in B, one ((V, 3), (F, 3)) per link")
      .def(
          "sensor_rays",
          [](const Pipeline&, const FrameResult& r, int sensor) -> nb::object {
            const SensorView& view = r.sensors.at(sensor);
            if (!view.rays) return nb::none();
            const auto& rays = *view.rays;
            const std::size_t h = rays.range.height, w = rays.range.width;
            auto* range = new float[h * w];
            auto* labels = new uint8_t[h * w];
            std::copy(rays.range.value.begin(), rays.range.value.end(), range);
            for (std::size_t i = 0; i < h * w; ++i) labels[i] = static_cast<uint8_t>(rays.label[i]);
            nb::capsule range_owner(range, [](void* d) noexcept { delete[] static_cast<float*>(d); });
            nb::capsule labels_owner(labels, [](void* d) noexcept { delete[] static_cast<uint8_t*>(d); });
            return nb::make_tuple(nb::ndarray<nb::numpy, float, nb::ndim<2>>(range, {h, w}, range_owner),
                                  nb::ndarray<nb::numpy, uint8_t, nb::ndim<2>>(labels, {h, w}, labels_owner),
                                  to_matrix(view.T_base_sensor));
          },
          nb::arg("result"), nb::arg("sensor"),
          "((H, W) float32 range, (H, W) uint8 labels, (4, 4) T_base_sensor) of the self-filtered frame a sensor "
          "contributed, or None")
      .def(
          "sensor_points",
          [](const Pipeline& p, const FrameResult& r, int sensor) {
            const auto [points, labels] = sensor_points(p.config().sensors.at(sensor).model, r.sensors.at(sensor));
            return std::make_tuple(points, labels, to_matrix(r.sensors.at(sensor).T_base_sensor));
          },
          nb::arg("result"), nb::arg("sensor"),
          "((N, 3) measured points in B, (N,) uint8 labels, (4, 4) T_base_sensor) of the frame a sensor contributed");
}

}  // namespace closerange::python
