#include "bindings.hpp"
#include "convert.hpp"

#include <nanobind/stl/filesystem.h>
#include <nanobind/stl/map.h>
#include <nanobind/stl/optional.h>
#include <nanobind/stl/pair.h>
#include <closerange/robot/robot_model.hpp>

namespace closerange::python {

using robot::Joint;
using robot::JointMotion;
using robot::JointType;
using robot::RobotModel;
using robot::RobotState;

namespace {

using Indices = Eigen::Matrix<int32_t, Eigen::Dynamic, 1>;
using MeshArrays = std::pair<Points3, Faces>;

//! A RobotState that knows its link names, so that Python can ask `state.link_pose("name")`.
struct NamedRobotState : RobotState {
  std::vector<std::string> link_names;
  Matrix4 link_pose(const std::string& name) const {
    const auto it = std::find(link_names.begin(), link_names.end(), name);
    if (it == link_names.end()) throw std::invalid_argument("unknown link '" + name + "'");
    return T_base_link[it - link_names.begin()].matrix();
  }
};

NamedRobotState named(const RobotModel& model, RobotState state) { return {std::move(state), model.link_names()}; }

//! The Python constructor's arguments as a RobotModelConfig; `platform` keys x, y, yaw [m/s, m/s, rad/s].
robot::RobotModelConfig make_config(const std::filesystem::path& urdf,
                                    const std::map<std::string, std::filesystem::path>& package_paths,
                                    const std::string& base_frame,
                                    const std::optional<std::map<std::string, double>>& platform,
                                    const std::map<std::string, double>& joint_velocity) {
  robot::RobotModelConfig config{urdf, package_paths, base_frame, std::nullopt, joint_velocity};
  if (platform) {
    robot::PlatformConfig p;
    for (const auto& [key, value] : *platform) {
      if (key == "x")
        p.max_velocity_x = value;
      else if (key == "y")
        p.max_velocity_y = value;
      else if (key == "yaw")
        p.max_velocity_yaw = value;
      else
        throw std::invalid_argument("platform: unknown key '" + key + "' (expected x, y, yaw)");
    }
    config.platform = p;
  }
  return config;
}

std::vector<Matrix4> poses_of(const RobotState& state) {
  std::vector<Matrix4> poses;
  for (const auto& T : state.T_base_link) poses.push_back(to_matrix(T));
  return poses;
}

std::vector<MeshArrays> mesh_arrays(std::vector<TriangleMesh> meshes) {
  std::vector<MeshArrays> out;
  for (auto& mesh : meshes) out.emplace_back(std::move(mesh.vertices), std::move(mesh.faces));
  return out;
}

std::pair<Points3, Indices> sample_points_base(const RobotModel& model, const RobotState& state, double spacing) {
  std::vector<int> link_of_point;
  Points3 points = model.sample_points_base(state, spacing, &link_of_point);
  return {std::move(points),
          Eigen::Map<const Eigen::VectorXi>(link_of_point.data(), static_cast<Eigen::Index>(link_of_point.size()))};
}

int link_of(const RobotModel& model, const std::string& name) {
  const int link = model.link_index(name);
  if (link < 0) throw std::invalid_argument("unknown link '" + name + "'");
  return link;
}

}  // namespace

void bind_robot(nb::module_& m) {
  nb::class_<robot::PlatformConfig>(m, "PlatformConfig", "An omnidirectional base: its maximum velocities.")
      .def(nb::init<double, double, double>(), nb::arg("max_velocity_x") = 1.0, nb::arg("max_velocity_y") = 1.0,
           nb::arg("max_velocity_yaw") = 1.5)
      .def_rw("max_velocity_x", &robot::PlatformConfig::max_velocity_x, "[m/s] along B's x axis")
      .def_rw("max_velocity_y", &robot::PlatformConfig::max_velocity_y, "[m/s] along B's y axis")
      .def_rw("max_velocity_yaw", &robot::PlatformConfig::max_velocity_yaw, "[rad/s] about B's z axis");

  nb::class_<robot::RobotModelConfig>(m, "RobotModelConfig", "The robot of a setup (SPEC §3.1 `robot`).")
      .def(nb::init<>())
      .def_rw("urdf", &robot::RobotModelConfig::urdf)
      .def_rw("package_paths", &robot::RobotModelConfig::package_paths, "package name -> folder (assigned whole)")
      .def_rw("base_frame", &robot::RobotModelConfig::base_frame)
      .def_rw("platform", &robot::RobotModelConfig::platform, "PlatformConfig or None")
      .def_rw("joint_velocity", &robot::RobotModelConfig::joint_velocity,
              "joint -> velocity limit override [rad/s or m/s] (assigned whole)");

  nb::enum_<JointType>(m, "JointType")
      .value("revolute", JointType::revolute)
      .value("continuous", JointType::continuous)
      .value("prismatic", JointType::prismatic)
      .value("fixed", JointType::fixed);

  nb::class_<Joint>(m, "Joint", "One URDF joint, as read (limits ±inf for continuous, max_velocity +inf when absent).")
      .def_ro("name", &Joint::name)
      .def_ro("type", &Joint::type)
      .def_ro("parent_link", &Joint::parent_link, "index into RobotModel.link_names")
      .def_ro("child_link", &Joint::child_link)
      .def_prop_ro(
          "T_parent_joint", [](const Joint& j) { return to_matrix(j.T_parent_joint); }, "(4, 4) float64")
      .def_ro("axis", &Joint::axis_joint, "(3,) unit axis in the joint frame")
      .def_ro("lower", &Joint::lower, "[rad or m]")
      .def_ro("upper", &Joint::upper, "[rad or m]")
      .def_ro("max_velocity", &Joint::max_velocity, "[rad/s or m/s]; a mimic joint's is |multiplier| · the master's")
      .def_ro("mimic_of", &Joint::mimic_of)
      .def_ro("mimic_multiplier", &Joint::mimic_multiplier)
      .def_ro("mimic_offset", &Joint::mimic_offset)
      .def("__repr__", [](const Joint& j) { return "<Joint " + j.name + ">"; });

  nb::class_<JointMotion>(m, "JointMotion", "A moving joint at the current state, in B (SPEC §1.2).")
      .def_ro("name", &JointMotion::name)
      .def_ro("prismatic", &JointMotion::prismatic)
      .def_ro("axis_base", &JointMotion::axis_base, "(3,) unit axis in B")
      .def_ro("origin_base", &JointMotion::origin_base, "(3,) a point on the axis in B [m]")
      .def_ro("lower_delta", &JointMotion::lower_delta, "≤ 0 [rad or m], from the current position")
      .def_ro("upper_delta", &JointMotion::upper_delta, "≥ 0 [rad or m]")
      .def_ro("max_velocity", &JointMotion::max_velocity, "[rad/s or m/s]")
      .def_ro("child_link", &JointMotion::child_link)
      .def_ro("parent_joint", &JointMotion::parent_joint,
              "index into motions of the next moving joint towards the root, -1 at the root")
      .def("__repr__", [](const JointMotion& j) { return "<JointMotion " + j.name + ">"; });

  nb::class_<RobotState>(m, "RobotStateData", "The robot at one joint state, in B (poses, motions).")
      .def_prop_ro("T_base_link", &poses_of,
                   "list of (4, 4) float64: pose of every link in B (RobotModel.link_names order)")
      .def_ro("motions", &RobotState::motions, "moving joints, leaves to root; the platform's yaw, y, x last")
      .def_ro("link_motion", &RobotState::link_motion, "per link: index of the nearest moving joint above it, or -1");
  nb::class_<NamedRobotState, RobotState>(m, "RobotState", "The robot at one joint state, in B.")
      .def_ro("link_names", &NamedRobotState::link_names)
      .def("link_pose", &NamedRobotState::link_pose, nb::arg("name"), "(4, 4) float64 pose of link `name` in B");

  nb::class_<RobotModel>(m, "RobotModel",
                         "A robot from a URDF file (SPEC §1.1): kinematic tree, limits, collision geometry. Immutable.")
      .def(
          "__init__",
          [](RobotModel* self, const std::filesystem::path& urdf,
             const std::map<std::string, std::filesystem::path>& package_paths, const std::string& base_frame,
             const std::optional<std::map<std::string, double>>& platform,
             const std::map<std::string, double>& joint_velocity) {
            new (self) RobotModel(make_config(urdf, package_paths, base_frame, platform, joint_velocity));
          },
          nb::arg("urdf"), nb::arg("package_paths") = std::map<std::string, std::filesystem::path>{},
          nb::arg("base_frame") = "base_link", nb::arg("platform") = nb::none(),
          nb::arg("joint_velocity") = std::map<std::string, double>{},
          "Loads `urdf`; package_paths maps package names to folders for package:// URIs; platform: "
          "{x, y, yaw} maximum velocities [m/s, m/s, rad/s] of an omnidirectional base, or None; "
          "joint_velocity: per-joint overrides of the URDF velocity limits.")
      .def_prop_ro("joint_names", &RobotModel::joint_names, "actuated joints: the order of a joint vector q")
      .def_prop_ro("link_names", &RobotModel::link_names)
      .def_prop_ro("joints", &RobotModel::joints, "every URDF joint (fixed ones too)")
      .def("link_index", &RobotModel::link_index, nb::arg("name"), "-1 when absent")
      .def(
          "state", [](const RobotModel& r, const std::map<std::string, double>& q) { return named(r, r.state(q)); },
          nb::arg("q"), "forward kinematics from {joint name: position [rad or m]}")
      .def(
          "state", [](const RobotModel& r, const Eigen::VectorXd& q) { return named(r, r.state(q)); }, nb::arg("q"),
          "forward kinematics from q: (n,) float64 in joint_names order")
      .def(
          "collision_mesh",
          [](const RobotModel& r, const std::string& link) {
            const auto& mesh = r.collision_mesh(link_of(r, link));
            return MeshArrays{mesh.vertices, mesh.faces};
          },
          nb::arg("link"), "(V, 3) float64 [m] vertices in the link frame, (F, 3) int32 faces")
      .def(
          "collision_meshes_base",
          [](const RobotModel& r, const RobotState& state) { return mesh_arrays(r.collision_meshes_base(state)); },
          nb::arg("state"), "per link (RobotModel.link_names order): (V, 3) float64 vertices in B, (F, 3) int32 faces")
      .def(
          "sample_points_link",
          [](const RobotModel& r, const std::string& link, double spacing) {
            return r.sample_points_link(link_of(r, link), spacing);
          },
          nb::arg("link"), nb::arg("spacing") = 0.05, "(N, 3) float64 [m] surface points in the link frame")
      .def("sample_points_base", &sample_points_base, nb::arg("state"), nb::arg("spacing") = 0.05,
           "surface points about `spacing` [m] apart: (N, 3) float64 in B, (N,) int32 link index");
}

}  // namespace closerange::python
