#pragma once
#include <closerange/core/types.hpp>

#include <filesystem>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace closerange::robot {

//! Maximum velocities of the omnidirectional platform (SPEC §1.1).
struct PlatformConfig {
  double max_velocity_x = 1.0;    //!< m/s along B's x axis
  double max_velocity_y = 1.0;    //!< m/s along B's y axis
  double max_velocity_yaw = 1.5;  //!< rad/s about B's z axis through B's origin
};

struct RobotModelConfig {
  std::filesystem::path urdf;                                  //!< URDF file
  std::map<std::string, std::filesystem::path> package_paths;  //!< package name -> folder, for package:// URIs
  std::string base_frame = "base_link";                        //!< frame B of the map
  std::optional<PlatformConfig> platform;                      //!< omnidirectional base, if any
  std::map<std::string, double> joint_velocity;                //!< per-joint overrides of URDF velocity limits
};

enum class JointType { revolute, continuous, prismatic, fixed };

//! One URDF joint, as read.
struct Joint {
  std::string name;
  JointType type = JointType::fixed;
  int parent_link = -1;  //!< index into RobotModel::link_names()
  int child_link = -1;
  Isometry3 T_parent_joint;             //!< joint origin in the parent link frame
  Vec3 axis_joint = Vec3::UnitZ();      //!< unit axis in the joint frame
  double lower = 0.0, upper = 0.0;      //!< position limits [rad or m]; ±inf for continuous
  double max_velocity = 0.0;            //!< [rad/s or m/s]; +inf when the URDF gives none
  std::optional<std::string> mimic_of;  //!< master joint: q = multiplier · q_master + offset
  double mimic_multiplier = 1.0;
  double mimic_offset = 0.0;
};

//! A moving joint at the current state, in B: what the reachability sweep needs (SPEC §1.2).
struct JointMotion {
  std::string name;
  bool prismatic = false;
  Vec3 axis_base = Vec3::UnitZ();   //!< unit axis in B
  Vec3 origin_base = Vec3::Zero();  //!< a point on the axis in B [m]
  double lower_delta = 0.0;         //!< lowest reachable displacement from the current position (≤ 0)
  double upper_delta = 0.0;         //!< highest (≥ 0) [rad or m], limits only (not yet the horizon)
  double max_velocity = 0.0;        //!< [rad/s or m/s], > 0; +inf = moves instantly
  int child_link = -1;              //!< index of the link it moves
  int parent_joint = -1;  //!< index into RobotState::motions of the next moving joint towards the root, -1 at the root
};

//! The robot at one joint state, in B. A plain value: every later stage reads only this.
struct RobotState {
  std::vector<Isometry3> T_base_link;  //!< pose of every link (RobotModel::link_names() order)
  //! Moving joints from the leaves to the root (children before parents); the platform's
  //! three joints, when configured, come last: yaw, then y, then x.
  std::vector<JointMotion> motions;
  std::vector<int> link_motion;  //!< per link: the index of the nearest moving joint above it, or -1
};

//! A robot from a URDF file (SPEC §1.1): kinematic tree, limits, collision geometry.
//! Link geometry is held as triangle meshes in the link frame (primitives tessellated).
//! Immutable after construction; all queries are const and thread-safe.
class RobotModel {
 public:
  //! Throws std::runtime_error with a one-line message naming the file (missing file,
  //! malformed XML, missing mesh, joint loop, unknown base_frame, unknown joint override).
  explicit RobotModel(const RobotModelConfig& config);

  const std::vector<std::string>& link_names() const { return link_names_; }
  const std::vector<Joint>& joints() const { return joints_; }
  //! Actuated joints (revolute, continuous, prismatic; not mimic), the order of a joint vector q.
  const std::vector<std::string>& joint_names() const { return joint_names_; }
  int link_index(const std::string& name) const;  //!< -1 when absent

  //! Collision geometry of one link, merged into one mesh in the link frame [m].
  const TriangleMesh& collision_mesh(int link) const { return collision_mesh_link_[link]; }
  //! Surface sample points of one link in its frame, about `spacing` apart (cached per spacing).
  Points3 sample_points_link(int link, double spacing) const;

  //! Forward kinematics: q (joint_names() order) -> state in B. Throws std::invalid_argument
  //! naming the joint for a NaN value or a wrong length.
  RobotState state(const Eigen::VectorXd& q) const;
  //! The same from a name -> position map; a missing actuated joint is an error naming it.
  RobotState state(const std::map<std::string, double>& q) const;

  //! Time in which the robot can move from q_from to q_to (joint_names() order) along the straight
  //! line in joint space, every joint at most at its velocity limit: the largest |Δposition| / v over
  //! the moving joints, mimic joints included [s]. +inf when a position of either state lies outside
  //! its joint's limits (that path would not be admissible) or a value is not finite.
  //! Throws std::invalid_argument for a wrong length.
  double transfer_time(const Eigen::VectorXd& q_from, const Eigen::VectorXd& q_to) const;

  //! All collision geometry in B at a state, one mesh per link (empty meshes for links without any).
  std::vector<TriangleMesh> collision_meshes_base(const RobotState& state) const;
  //! Surface sample points in B at a state, and the link of each point.
  Points3 sample_points_base(const RobotState& state, double spacing, std::vector<int>* link_of_point = nullptr) const;

 private:
  RobotModelConfig config_;
  std::vector<std::string> link_names_;
  std::vector<Joint> joints_;
  std::vector<std::string> joint_names_;
  std::vector<TriangleMesh> collision_mesh_link_;
  int base_link_ = -1;
  // Robot-stage details. links_ and joints_ are in depth-first order from the URDF root
  // (a parent before its children), so one pass over joints_ is forward kinematics.
  std::vector<int> link_parent_joint_;  // per link: index into joints_, -1 at the root
  std::vector<int> joint_q_index_;      // per joint: index into q (the master's for a mimic), -1 if fixed
  double joint_position(std::size_t j, const Eigen::VectorXd& q) const;  // of moving joint j (mimics follow)
  Isometry3 T_base_root_ = Isometry3::Identity();
  struct SampleCache;  // sample points per spacing, shared by copies (the model is immutable)
  std::shared_ptr<SampleCache> sample_cache_;
};

}  // namespace closerange::robot
