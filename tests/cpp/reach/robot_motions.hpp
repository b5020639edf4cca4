#pragma once
//! Sampled admissible motions of a real RobotModel (SPEC §1.1): joint displacements δ within the
//! limits and |δ| ≤ v·t, the state RobotModel::state(q + δ), and the platform pose
//! Trans(dx, dy, 0)·Rz(ψ) applied in B; dense surface samples of the collision meshes, made here
//! independently of the robot stage's sampler.
#include <closerange/robot/robot_model.hpp>

#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

namespace closerange::reach::testing {

//! Area-weighted random surface samples of a mesh, about one per spacing² (and its vertices).
inline std::vector<Vec3> dense_surface(const TriangleMesh& mesh, double spacing, std::mt19937& rng) {
  std::vector<Vec3> out;
  for (Eigen::Index i = 0; i < mesh.vertices.rows(); ++i) out.push_back(mesh.vertices.row(i).transpose());
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  double carry = 0.0;
  for (Eigen::Index f = 0; f < mesh.faces.rows(); ++f) {
    const Vec3 a = mesh.vertices.row(mesh.faces(f, 0)), b = mesh.vertices.row(mesh.faces(f, 1)),
               c = mesh.vertices.row(mesh.faces(f, 2));
    carry += 0.5 * (b - a).cross(c - a).norm() / (spacing * spacing);
    for (; carry >= 1.0; carry -= 1.0) {
      double u = unit(rng), v = unit(rng);
      if (u + v > 1.0) u = 1.0 - u, v = 1.0 - v;
      out.push_back(a + u * (b - a) + v * (c - a));
    }
  }
  return out;
}

//! A robot with its platform velocities, the limits of its actuated joints, and dense link samples.
struct MovingRobot {
  const robot::RobotModel& model;
  std::optional<robot::PlatformConfig> platform;
  std::vector<double> lower, upper, velocity;   //!< per actuated joint (joint_names() order)
  std::vector<std::vector<Vec3>> link_samples;  //!< per link, in the link frame

  MovingRobot(const robot::RobotModel& m, std::optional<robot::PlatformConfig> p, double dense_spacing)
      : model(m), platform(p) {
    for (const std::string& name : model.joint_names()) {
      for (const robot::Joint& j : model.joints()) {
        if (j.name != name) continue;
        lower.push_back(j.lower);
        upper.push_back(j.upper);
        velocity.push_back(j.max_velocity);
      }
    }
    std::mt19937 rng(11);
    for (std::size_t l = 0; l < model.link_names().size(); ++l) {
      link_samples.push_back(dense_surface(model.collision_mesh(static_cast<int>(l)), dense_spacing, rng));
    }
  }

  //! A motion within `horizon`: q + δ and the platform pose; *time = the least time it needs. A
  //! `corner` puts every joint and the platform at an end of its interval (its velocity or position
  //! limit), where the set is widest.
  struct Motion {
    Eigen::VectorXd q;
    Isometry3 T_platform = Isometry3::Identity();  //!< Trans(dx, dy, 0)·Rz(ψ)
    double time = 0.0;
  };
  Motion sample(const Eigen::VectorXd& q, double horizon, std::mt19937& rng, bool corner = false) const {
    std::uniform_real_distribution<double> unit(0.0, 1.0);
    Motion m;
    m.q = q;
    // 10 % of the displacements at an end of their interval, where the set is widest.
    auto pick = [&](double lo, double hi) {
      const double u = unit(rng);
      if (corner) return u < 0.5 ? lo : hi;
      return u < 0.05 ? lo : (u < 0.1 ? hi : lo + unit(rng) * (hi - lo));
    };
    for (Eigen::Index i = 0; i < q.size(); ++i) {
      const double v = velocity[i];
      const double lo = std::min(0.0, std::max(lower[i] - q[i], -v * horizon));
      const double hi = std::max(0.0, std::min(upper[i] - q[i], v * horizon));
      const double d = pick(lo, hi);
      m.q[i] += d;
      m.time = std::max(m.time, std::abs(d) / v);
    }
    if (platform) {
      const double dx = pick(-platform->max_velocity_x * horizon, platform->max_velocity_x * horizon);
      const double dy = pick(-platform->max_velocity_y * horizon, platform->max_velocity_y * horizon);
      const double psi = pick(-platform->max_velocity_yaw * horizon, platform->max_velocity_yaw * horizon);
      m.T_platform = Eigen::Translation3d(dx, dy, 0.0) * Eigen::AngleAxisd(psi, Vec3::UnitZ());
      m.time = std::max({m.time, std::abs(dx) / platform->max_velocity_x, std::abs(dy) / platform->max_velocity_y,
                         std::abs(psi) / platform->max_velocity_yaw});
    }
    return m;
  }

  //! Calls f(point_in_B) for every dense sample at the motion.
  template <typename F>
  void for_each_point(const Motion& m, F&& f) const {
    const robot::RobotState s = model.state(m.q);
    for (std::size_t l = 0; l < link_samples.size(); ++l) {
      const Isometry3 T = m.T_platform * s.T_base_link[l];
      for (const Vec3& p : link_samples[l]) f(Vec3(T * p));
    }
  }
};

}  // namespace closerange::reach::testing
