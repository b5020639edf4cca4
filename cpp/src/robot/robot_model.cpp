#include <closerange/robot/robot_model.hpp>

#include "robot/geometry.hpp"

#include <console_bridge/console.h>
#include <urdf_parser/urdf_parser.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <iostream>
#include <limits>
#include <mutex>
#include <sstream>
#include <stdexcept>

namespace closerange::robot {

struct RobotModel::SampleCache {
  std::mutex mutex;
  std::map<std::pair<double, int>, Points3> points_link;
};

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

std::string one_line(std::string text) {
  for (char& c : text) {
    if (c == '\n' || c == '\r') c = ' ';
  }
  while (!text.empty() && text.back() == ' ') text.pop_back();
  return text;
}

//! Collects urdfdom's console_bridge messages so that a parse failure becomes one exception line.
class CapturingHandler : public console_bridge::OutputHandler {
 public:
  void log(const std::string& text, console_bridge::LogLevel level, const char*, int) override {
    if (level < console_bridge::CONSOLE_BRIDGE_LOG_ERROR) return;
    if (!errors_.empty()) errors_ += "; ";
    errors_ += one_line(text);
  }
  std::string errors_;
};

std::mutex console_bridge_mutex;  // console_bridge's output handler is process-global

urdf::ModelInterfaceSharedPtr parse_urdf(const std::filesystem::path& file) {
  std::ifstream in(file);
  if (!in || !std::filesystem::is_regular_file(file))
    throw std::runtime_error(file.string() + ": cannot read URDF file");
  std::stringstream buffer;
  buffer << in.rdbuf();
  CapturingHandler handler;
  urdf::ModelInterfaceSharedPtr model;
  {
    const std::lock_guard lock(console_bridge_mutex);
    console_bridge::useOutputHandler(&handler);
    model = urdf::parseURDF(buffer.str());
    console_bridge::restorePreviousOutputHandler();
  }
  if (!model) {
    throw std::runtime_error(
        file.string() + ": invalid URDF: " + (handler.errors_.empty() ? std::string("parse failed") : handler.errors_));
  }
  return model;
}

Isometry3 to_isometry(const urdf::Pose& pose) {
  Isometry3 T = Isometry3::Identity();
  T.translation() = Vec3(pose.position.x, pose.position.y, pose.position.z);
  T.linear() = Eigen::Quaterniond(pose.rotation.w, pose.rotation.x, pose.rotation.y, pose.rotation.z)
                   .normalized()
                   .toRotationMatrix();
  return T;
}

//! `folder / relative`, which must stay inside `folder` (compared lexically, after resolving
//! "." and ".."; a symbolic link inside the folder may point anywhere, as ROS workspaces need).
std::filesystem::path inside(const std::filesystem::path& folder, const std::filesystem::path& relative,
                             const std::string& uri, const std::string& what, const RobotModelConfig& config) {
  const std::filesystem::path base = std::filesystem::absolute(folder).lexically_normal();
  const std::filesystem::path path = (base / relative).lexically_normal();
  const std::filesystem::path rest = path.lexically_relative(base);
  if (relative.is_absolute() || relative.has_root_name() || rest.empty() || *rest.begin() == "..") {
    throw std::runtime_error(config.urdf.string() + ": mesh '" + uri + "' lies outside " + what + " " + base.string());
  }
  return path;
}

std::filesystem::path resolve_uri(const std::string& uri, const RobotModelConfig& config) {
  const std::string package_prefix = "package://", file_prefix = "file://";
  if (uri.rfind(package_prefix, 0) == 0) {
    const std::string rest = uri.substr(package_prefix.size());
    const auto slash = rest.find('/');
    const std::string package = rest.substr(0, slash);
    const auto it = config.package_paths.find(package);
    if (it == config.package_paths.end()) {
      throw std::runtime_error(config.urdf.string() + ": mesh '" + uri + "': package '" + package +
                               "' is not in package_paths");
    }
    if (slash == std::string::npos) return it->second;
    return inside(it->second, std::filesystem::path(rest.substr(slash + 1)), uri, "package '" + package + "' at",
                  config);
  }
  if (uri.rfind(file_prefix, 0) == 0) return std::filesystem::path(uri.substr(file_prefix.size()));  // says where it is
  const std::filesystem::path path(uri);
  if (path.is_absolute()) return path;
  return inside(config.urdf.parent_path(), path, uri, "the URDF's folder", config);
}

TriangleMesh geometry_mesh(const urdf::Geometry& geometry, const RobotModelConfig& config) {
  switch (geometry.type) {
    case urdf::Geometry::BOX: {
      const auto& box = static_cast<const urdf::Box&>(geometry);
      return box_mesh(Vec3(box.dim.x, box.dim.y, box.dim.z));
    }
    case urdf::Geometry::CYLINDER: {
      const auto& cylinder = static_cast<const urdf::Cylinder&>(geometry);
      return cylinder_mesh(cylinder.radius, cylinder.length);
    }
    case urdf::Geometry::SPHERE:
      return sphere_mesh(static_cast<const urdf::Sphere&>(geometry).radius);
    case urdf::Geometry::MESH: {
      const auto& mesh = static_cast<const urdf::Mesh&>(geometry);
      return load_mesh_file(resolve_uri(mesh.filename, config), Vec3(mesh.scale.x, mesh.scale.y, mesh.scale.z));
    }
  }
  throw std::runtime_error(config.urdf.string() + ": unknown collision geometry type");
}

//! urdfdom's links hold their children by shared_ptr, so a URDF whose joints close a cycle
//! (a -> b -> a) parses into a reference cycle that is never freed (LeakSanitizer found it).
//! Clearing every link's child lists when the parsed model goes out of scope breaks it.
struct ReleaseUrdfLinks {
  urdf::ModelInterface& model;
  explicit ReleaseUrdfLinks(urdf::ModelInterface& parsed) : model(parsed) {}
  ReleaseUrdfLinks(const ReleaseUrdfLinks&) = delete;
  ReleaseUrdfLinks& operator=(const ReleaseUrdfLinks&) = delete;
  ~ReleaseUrdfLinks() {
    for (auto& entry : model.links_) {
      entry.second->child_links.clear();
      entry.second->child_joints.clear();
    }
  }
};

}  // namespace

RobotModel::RobotModel(const RobotModelConfig& config)
    : config_(config), sample_cache_(std::make_shared<SampleCache>()) {
  const std::string file = config.urdf.string();
  const urdf::ModelInterfaceSharedPtr model = parse_urdf(config.urdf);
  const ReleaseUrdfLinks release{*model};

  // A link with two parents (urdfdom keeps only one of them) or links cut off from the root.
  std::map<std::string, std::string> parent_joint_of;
  for (const auto& [name, joint] : model->joints_) {
    const auto [it, inserted] = parent_joint_of.emplace(joint->child_link_name, name);
    if (!inserted) {
      throw std::runtime_error(file + ": link '" + joint->child_link_name + "' has two parents (joints '" + it->second +
                               "' and '" + name + "'): not a tree");
    }
  }
  const urdf::LinkConstSharedPtr root = model->getRoot();
  if (!root) throw std::runtime_error(file + ": invalid URDF: no root link");

  // Depth-first order from the root, children sorted by joint name.
  std::vector<urdf::LinkConstSharedPtr> order{root};
  for (std::size_t i = 0; i < order.size(); ++i) {
    std::vector<urdf::JointSharedPtr> children = order[i]->child_joints;
    std::sort(children.begin(), children.end(), [](const auto& a, const auto& b) { return a->name > b->name; });
    // Insert right after the current link to keep depth-first (pre-)order.
    std::vector<urdf::LinkConstSharedPtr> child_links;
    for (auto it = children.rbegin(); it != children.rend(); ++it)
      child_links.push_back(model->getLink((*it)->child_link_name));
    order.insert(order.begin() + static_cast<std::ptrdiff_t>(i) + 1, child_links.begin(), child_links.end());
    if (order.size() > model->links_.size()) throw std::runtime_error(file + ": joint loop in the kinematic tree");
  }
  if (order.size() != model->links_.size()) {
    for (const auto& entry : model->links_) {
      const std::string& name = entry.first;  // not a structured binding: clang 14 (the fuzz build) cannot capture one
      if (std::none_of(order.begin(), order.end(), [&](const auto& l) { return l->name == name; })) {
        throw std::runtime_error(file + ": link '" + name + "' is not connected to the root link '" + root->name +
                                 "' (joint loop?)");
      }
    }
  }

  for (const auto& link : order) link_names_.push_back(link->name);
  link_parent_joint_.assign(link_names_.size(), -1);
  for (std::size_t l = 1; l < order.size(); ++l) {
    const urdf::Joint& u = *order[l]->parent_joint;
    Joint joint;
    joint.name = u.name;
    switch (u.type) {
      case urdf::Joint::REVOLUTE:
        joint.type = JointType::revolute;
        break;
      case urdf::Joint::CONTINUOUS:
        joint.type = JointType::continuous;
        break;
      case urdf::Joint::PRISMATIC:
        joint.type = JointType::prismatic;
        break;
      case urdf::Joint::FIXED:
        joint.type = JointType::fixed;
        break;
      default:
        throw std::runtime_error(file + ": joint '" + u.name +
                                 "': type not supported (floating and planar joints are not)");
    }
    joint.parent_link = link_index(u.parent_link_name);
    joint.child_link = static_cast<int>(l);
    joint.T_parent_joint = to_isometry(u.parent_to_joint_origin_transform);
    if (joint.type != JointType::fixed) {
      const Vec3 axis(u.axis.x, u.axis.y, u.axis.z);
      if (!(axis.norm() > 1e-12)) throw std::runtime_error(file + ": joint '" + u.name + "': zero axis");
      joint.axis_joint = axis.normalized();
    }
    if (joint.type == JointType::continuous) {
      joint.lower = -kInf;
      joint.upper = kInf;
    } else if (joint.type != JointType::fixed && u.limits) {
      joint.lower = u.limits->lower;
      joint.upper = u.limits->upper;
      if (joint.lower > joint.upper)
        throw std::runtime_error(file + ": joint '" + u.name + "': lower limit above upper");
    }
    joint.max_velocity = (u.limits && u.limits->velocity > 0.0) ? u.limits->velocity : kInf;
    if (u.mimic) {
      joint.mimic_of = u.mimic->joint_name;
      joint.mimic_multiplier = u.mimic->multiplier;
      joint.mimic_offset = u.mimic->offset;
    }
    link_parent_joint_[l] = static_cast<int>(joints_.size());
    joints_.push_back(joint);
  }

  // Actuated joints, velocity overrides, then the mimic joints from their masters.
  std::map<std::string, int> joint_index;
  for (std::size_t j = 0; j < joints_.size(); ++j) joint_index[joints_[j].name] = static_cast<int>(j);
  for (const auto& [name, velocity] : config.joint_velocity) {
    const auto it = joint_index.find(name);
    if (it == joint_index.end()) throw std::runtime_error(file + ": joint_velocity: unknown joint '" + name + "'");
    if (joints_[it->second].type == JointType::fixed)
      throw std::runtime_error(file + ": joint_velocity: joint '" + name + "' is fixed");
    if (!(velocity > 0.0))
      throw std::runtime_error(file + ": joint_velocity: joint '" + name + "' needs a velocity > 0");
    joints_[it->second].max_velocity = velocity;
  }
  joint_q_index_.assign(joints_.size(), -1);
  for (std::size_t j = 0; j < joints_.size(); ++j) {
    Joint& joint = joints_[j];
    if (joint.type == JointType::fixed || joint.mimic_of) continue;
    joint_q_index_[j] = static_cast<int>(joint_names_.size());
    joint_names_.push_back(joint.name);
    if (std::isinf(joint.max_velocity) && !config.joint_velocity.contains(joint.name)) {
      std::cerr << "closerange: warning: " << file << ": joint '" << joint.name
                << "' has no velocity limit: it sweeps its whole range"
                << (joint.type == JointType::continuous ? " (a full turn)" : "") << '\n';
    }
  }
  for (std::size_t j = 0; j < joints_.size(); ++j) {
    Joint& joint = joints_[j];
    if (joint.type == JointType::fixed || !joint.mimic_of) continue;
    const auto it = joint_index.find(*joint.mimic_of);
    if (it == joint_index.end() || joint_q_index_[it->second] < 0) {
      throw std::runtime_error(file + ": joint '" + joint.name + "' mimics '" + *joint.mimic_of +
                               "', which is not an actuated joint");
    }
    joint_q_index_[j] = joint_q_index_[it->second];
    if (!config.joint_velocity.contains(joint.name)) {
      const double m = std::abs(joint.mimic_multiplier);
      joint.max_velocity = m > 0.0 ? m * joints_[it->second].max_velocity : std::numeric_limits<double>::min();
    }
  }

  // Frame B: no moving joint between the root and base_frame.
  base_link_ = link_index(config.base_frame);
  if (base_link_ < 0) throw std::runtime_error(file + ": base_frame '" + config.base_frame + "' is not a link");
  Isometry3 T_root_base = Isometry3::Identity();
  for (int l = base_link_; link_parent_joint_[l] >= 0;) {
    const Joint& joint = joints_[link_parent_joint_[l]];
    if (joint.type != JointType::fixed) {
      throw std::runtime_error(file + ": moving joint '" + joint.name + "' lies between the root link '" +
                               link_names_[0] + "' and base_frame '" + config.base_frame + "'");
    }
    T_root_base = joint.T_parent_joint * T_root_base;
    l = joint.parent_link;
  }
  T_base_root_ = T_root_base.inverse();
  if (config.platform) {
    const PlatformConfig& p = *config.platform;
    for (const auto& [key, v] :
         {std::pair{"x", p.max_velocity_x}, {"y", p.max_velocity_y}, {"yaw", p.max_velocity_yaw}}) {
      if (!(v > 0.0)) throw std::runtime_error(file + ": platform max_velocity." + std::string(key) + " must be > 0");
    }
  }

  // Collision geometry per link, in the link frame.
  for (const auto& link : order) {
    std::vector<TriangleMesh> parts;
    for (const auto& collision : link->collision_array) {
      if (!collision || !collision->geometry) continue;
      try {
        parts.push_back(transformed(geometry_mesh(*collision->geometry, config), to_isometry(collision->origin)));
      } catch (const std::runtime_error& e) {
        const std::string what = e.what();
        if (what.rfind(file, 0) == 0) throw;
        throw std::runtime_error(file + ": link '" + link->name + "': " + what);
      }
    }
    collision_mesh_link_.push_back(merged(parts));
  }
}

int RobotModel::link_index(const std::string& name) const {
  const auto it = std::find(link_names_.begin(), link_names_.end(), name);
  return it == link_names_.end() ? -1 : static_cast<int>(it - link_names_.begin());
}

Points3 RobotModel::sample_points_link(int link, double spacing) const {
  if (link < 0 || link >= static_cast<int>(link_names_.size())) throw std::invalid_argument("link index out of range");
  if (!(spacing > 0.0) || !std::isfinite(spacing)) throw std::invalid_argument("sample_spacing must be > 0");
  const std::lock_guard lock(sample_cache_->mutex);
  const auto key = std::pair{spacing, link};
  auto it = sample_cache_->points_link.find(key);
  if (it == sample_cache_->points_link.end()) {
    it = sample_cache_->points_link.emplace(key, sample_surface(collision_mesh_link_[link], spacing)).first;
  }
  return it->second;
}

double RobotModel::joint_position(std::size_t j, const Eigen::VectorXd& q) const {
  const Joint& joint = joints_[j];
  const double qm = q[joint_q_index_[j]];
  return joint.mimic_of ? joint.mimic_multiplier * qm + joint.mimic_offset : qm;
}

double RobotModel::transfer_time(const Eigen::VectorXd& q_from, const Eigen::VectorXd& q_to) const {
  const auto n = static_cast<Eigen::Index>(joint_names_.size());
  if (q_from.size() != n || q_to.size() != n) {
    throw std::invalid_argument("transfer_time: joint states have " + std::to_string(q_from.size()) + " and " +
                                std::to_string(q_to.size()) + " values, the robot has " + std::to_string(n) +
                                " actuated joints");
  }
  constexpr double kInf = std::numeric_limits<double>::infinity();
  double time = 0.0;
  for (std::size_t j = 0; j < joints_.size(); ++j) {
    const Joint& joint = joints_[j];
    if (joint_q_index_[j] < 0) continue;
    const double a = joint_position(j, q_from), b = joint_position(j, q_to);
    if (!(a >= joint.lower && a <= joint.upper && b >= joint.lower && b <= joint.upper)) return kInf;  // also NaN
    time = std::max(time, std::abs(b - a) / joint.max_velocity);
  }
  return time;
}

RobotState RobotModel::state(const Eigen::VectorXd& q) const {
  if (q.size() != static_cast<Eigen::Index>(joint_names_.size())) {
    throw std::invalid_argument("joint state has " + std::to_string(q.size()) + " values, the robot has " +
                                std::to_string(joint_names_.size()) + " actuated joints");
  }
  for (std::size_t i = 0; i < joint_names_.size(); ++i) {
    if (!std::isfinite(q[static_cast<Eigen::Index>(i)])) {
      throw std::invalid_argument("joint '" + joint_names_[i] + "': position is not a finite number");
    }
  }
  const std::size_t n_links = link_names_.size();
  std::vector<double> position(joints_.size(), 0.0);
  RobotState state;
  state.T_base_link.assign(n_links, Isometry3::Identity());
  state.T_base_link[0] = T_base_root_;
  for (std::size_t j = 0; j < joints_.size(); ++j) {
    const Joint& joint = joints_[j];
    Isometry3 T_joint_child = Isometry3::Identity();
    if (joint_q_index_[j] >= 0) {
      position[j] = joint_position(j, q);
      if (joint.type == JointType::prismatic) {
        T_joint_child.translation() = position[j] * joint.axis_joint;
      } else {
        T_joint_child.linear() = Eigen::AngleAxisd(position[j], joint.axis_joint).toRotationMatrix();
      }
    }
    state.T_base_link[joint.child_link] = state.T_base_link[joint.parent_link] * joint.T_parent_joint * T_joint_child;
  }

  // Moving joints from the leaves to the root: reverse depth-first order.
  std::vector<int> motion_of_joint(joints_.size(), -1);
  std::vector<int> moving;
  for (int j = static_cast<int>(joints_.size()) - 1; j >= 0; --j) {
    if (joint_q_index_[j] < 0) continue;
    motion_of_joint[j] = static_cast<int>(moving.size());
    moving.push_back(j);
  }
  const int n_arm = static_cast<int>(moving.size());
  const int above_arm = config_.platform ? n_arm : -1;  // platform_yaw, when configured
  auto nearest_motion_above = [&](int link) {
    for (int l = link; link_parent_joint_[l] >= 0; l = joints_[link_parent_joint_[l]].parent_link) {
      if (motion_of_joint[link_parent_joint_[l]] >= 0) return motion_of_joint[link_parent_joint_[l]];
    }
    return above_arm;
  };
  for (const int j : moving) {
    const Joint& joint = joints_[j];
    const Isometry3 T_base_joint = state.T_base_link[joint.parent_link] * joint.T_parent_joint;
    JointMotion motion;
    motion.name = joint.name;
    motion.prismatic = joint.type == JointType::prismatic;
    motion.axis_base = (T_base_joint.linear() * joint.axis_joint).normalized();
    motion.origin_base = T_base_joint.translation();
    motion.lower_delta = std::min(0.0, joint.lower - position[j]);
    motion.upper_delta = std::max(0.0, joint.upper - position[j]);
    motion.max_velocity = joint.max_velocity;
    motion.child_link = joint.child_link;
    motion.parent_joint = nearest_motion_above(joint.parent_link);
    state.motions.push_back(motion);
  }
  if (config_.platform) {
    const PlatformConfig& p = *config_.platform;
    auto platform = [&](const char* name, bool prismatic, const Vec3& axis, double velocity, int parent) {
      JointMotion motion;
      motion.name = name;
      motion.prismatic = prismatic;
      motion.axis_base = axis;
      motion.origin_base = Vec3::Zero();
      motion.lower_delta = -kInf;
      motion.upper_delta = kInf;
      motion.max_velocity = velocity;
      motion.child_link = 0;  // the platform carries the whole robot, from the root link down
      motion.parent_joint = parent;
      state.motions.push_back(motion);
    };
    platform("platform_yaw", false, Vec3::UnitZ(), p.max_velocity_yaw, n_arm + 1);
    platform("platform_y", true, Vec3::UnitY(), p.max_velocity_y, n_arm + 2);
    platform("platform_x", true, Vec3::UnitX(), p.max_velocity_x, -1);
  }
  state.link_motion.resize(n_links);
  for (std::size_t l = 0; l < n_links; ++l) state.link_motion[l] = nearest_motion_above(static_cast<int>(l));
  return state;
}

RobotState RobotModel::state(const std::map<std::string, double>& q) const {
  Eigen::VectorXd values(static_cast<Eigen::Index>(joint_names_.size()));
  for (std::size_t i = 0; i < joint_names_.size(); ++i) {
    const auto it = q.find(joint_names_[i]);
    if (it == q.end()) throw std::invalid_argument("joint '" + joint_names_[i] + "': missing from the joint state");
    values[static_cast<Eigen::Index>(i)] = it->second;
  }
  return state(values);
}

std::vector<TriangleMesh> RobotModel::collision_meshes_base(const RobotState& state) const {
  if (state.T_base_link.size() != link_names_.size()) throw std::invalid_argument("robot state: wrong number of links");
  std::vector<TriangleMesh> meshes;
  meshes.reserve(link_names_.size());
  for (std::size_t l = 0; l < link_names_.size(); ++l)
    meshes.push_back(transformed(collision_mesh_link_[l], state.T_base_link[l]));
  return meshes;
}

Points3 RobotModel::sample_points_base(const RobotState& state, double spacing, std::vector<int>* link_of_point) const {
  if (state.T_base_link.size() != link_names_.size()) throw std::invalid_argument("robot state: wrong number of links");
  std::vector<Points3> per_link;
  Eigen::Index n = 0;
  for (std::size_t l = 0; l < link_names_.size(); ++l) {
    per_link.push_back(sample_points_link(static_cast<int>(l), spacing));
    n += per_link.back().rows();
  }
  Points3 out(n, 3);
  if (link_of_point) link_of_point->clear();
  Eigen::Index row = 0;
  for (std::size_t l = 0; l < link_names_.size(); ++l) {
    const Isometry3& T = state.T_base_link[l];
    out.middleRows(row, per_link[l].rows()) =
        (per_link[l] * T.linear().transpose()).rowwise() + T.translation().transpose();
    row += per_link[l].rows();
    if (link_of_point) link_of_point->insert(link_of_point->end(), per_link[l].rows(), static_cast<int>(l));
  }
  return out;
}

}  // namespace closerange::robot
