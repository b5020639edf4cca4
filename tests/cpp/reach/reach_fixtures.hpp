#pragma once
//! Hand-built serial robots for the reachability tests: joints given at the zero configuration in
//! B, forward kinematics by the product of exponentials from that zero reference (an oracle that is
//! independent of the sweep's current-state formulation), and link geometry as sample points.
#include <closerange/core/types.hpp>
#include <closerange/robot/robot_model.hpp>

#include <cmath>
#include <limits>
#include <random>
#include <vector>

namespace closerange::reach::testing {

constexpr double kInfinity = std::numeric_limits<double>::infinity();

struct ChainJoint {
  bool prismatic = false;
  Vec3 axis = Vec3::UnitZ();   //!< unit axis in B at q = 0
  Vec3 origin = Vec3::Zero();  //!< a point on the axis in B at q = 0 [m]
  double lower = -kInfinity;   //!< position limits [rad or m]
  double upper = kInfinity;
  double velocity = 1.0;  //!< [rad/s or m/s]
  std::string name;
};

//! A serial chain root -> leaf: joint i moves link i + 1; link 0 is fixed.
struct Chain {
  std::vector<ChainJoint> joints;
  std::vector<std::vector<Vec3>> link_points;  //!< per link (joints.size() + 1), in B at q = 0

  std::size_t links() const { return joints.size() + 1; }

  Isometry3 joint_motion(std::size_t i, double q) const {
    const ChainJoint& j = joints[i];
    if (j.prismatic) return Isometry3(Eigen::Translation3d(q * j.axis));
    return Eigen::Translation3d(j.origin) * Eigen::AngleAxisd(q, j.axis) * Eigen::Translation3d(-j.origin);
  }

  //! Per link: the motion of B-at-zero points to B at q (PoE from the zero reference).
  std::vector<Isometry3> link_transforms(const Eigen::VectorXd& q) const {
    std::vector<Isometry3> T(links(), Isometry3::Identity());
    for (std::size_t i = 0; i < joints.size(); ++i) T[i + 1] = T[i] * joint_motion(i, q[i]);
    return T;
  }

  //! The RobotState at q: motions leaves to root, limits as deltas from q.
  robot::RobotState state(const Eigen::VectorXd& q) const {
    const auto T = link_transforms(q);
    robot::RobotState s;
    s.T_base_link = T;
    const int n = static_cast<int>(joints.size());
    s.link_motion.assign(links(), -1);
    for (int i = n - 1; i >= 0; --i) {
      const ChainJoint& j = joints[i];
      robot::JointMotion m;
      m.name = j.name;
      m.prismatic = j.prismatic;
      m.axis_base = T[i].linear() * j.axis;
      m.origin_base = T[i] * j.origin;
      m.lower_delta = j.lower - q[i];
      m.upper_delta = j.upper - q[i];
      m.max_velocity = j.velocity;
      m.child_link = i + 1;
      const int index = n - 1 - i;
      m.parent_joint = i == 0 ? -1 : index + 1;
      s.motions.push_back(m);
      s.link_motion[i + 1] = index;
    }
    return s;
  }

  //! Points of every link at q, and the link of each.
  Points3 points(const Eigen::VectorXd& q, std::vector<int>* link_of_point) const {
    const auto T = link_transforms(q);
    std::size_t n = 0;
    for (const auto& l : link_points) n += l.size();
    Points3 p(static_cast<Eigen::Index>(n), 3);
    link_of_point->clear();
    Eigen::Index row = 0;
    for (std::size_t l = 0; l < link_points.size(); ++l) {
      for (const Vec3& v : link_points[l]) {
        p.row(row++) = (T[l] * v).transpose();
        link_of_point->push_back(static_cast<int>(l));
      }
    }
    return p;
  }

  //! A random admissible motion from q: each δ uniform in its reachable interval (some at the ends).
  Eigen::VectorXd sample_delta(const Eigen::VectorXd& q, double horizon, std::mt19937& rng, double* time) const {
    Eigen::VectorXd d(joints.size());
    std::uniform_real_distribution<double> unit(0.0, 1.0);
    *time = 0.0;
    for (std::size_t i = 0; i < joints.size(); ++i) {
      const ChainJoint& j = joints[i];
      const double lo = std::min(0.0, std::max(j.lower - q[i], -j.velocity * horizon));
      const double hi = std::max(0.0, std::min(j.upper - q[i], j.velocity * horizon));
      const double u = unit(rng);
      // 10 % of the samples at an end of the interval, where the set is widest.
      d[i] = u < 0.05 ? lo : (u < 0.1 ? hi : lo + unit(rng) * (hi - lo));
      *time = std::max(*time, std::abs(d[i]) / j.velocity);
    }
    return d;
  }
};

inline void add_segment(std::vector<Vec3>& out, const Vec3& a, const Vec3& b, double spacing) {
  const int n = std::max(1, static_cast<int>(std::ceil((b - a).norm() / spacing)));
  for (int k = 0; k <= n; ++k) out.push_back(a + (b - a) * (static_cast<double>(k) / n));
}

//! Surface points of an axis-aligned box on a grid of at most `spacing` per face.
inline void add_box_surface(std::vector<Vec3>& out, const Vec3& lo, const Vec3& hi, double spacing) {
  for (int a = 0; a < 3; ++a) {
    const int b = (a + 1) % 3, c = (a + 2) % 3;
    const int nb = std::max(1, static_cast<int>(std::ceil((hi[b] - lo[b]) / spacing)));
    const int nc = std::max(1, static_cast<int>(std::ceil((hi[c] - lo[c]) / spacing)));
    for (double side : {lo[a], hi[a]}) {
      for (int i = 0; i <= nb; ++i) {
        for (int k = 0; k <= nc; ++k) {
          Vec3 p;
          p[a] = side;
          p[b] = lo[b] + (hi[b] - lo[b]) * i / nb;
          p[c] = lo[c] + (hi[c] - lo[c]) * k / nc;
          out.push_back(p);
        }
      }
    }
  }
}

//! An omnidirectional platform (x, y, yaw; 1.2 × 0.7 × 0.5 m body) carrying a 7-DoF arm of the
//! KUKA LWR 4 class (link lengths 0.31 / 0.4 / 0.39 / 0.078 m, limits ±170°/±120°, velocities
//! 110–204 °/s), link geometry as segments sampled at `spacing` (platform: its box surface).
inline Chain mobile_lwr(double spacing, bool with_platform = true, double platform_spacing = 0.0) {
  if (platform_spacing <= 0.0) platform_spacing = spacing;
  Chain c;
  const double deg = 3.14159265358979323846 / 180.0;
  c.link_points.emplace_back();  // link 0: B itself, nothing on it
  if (with_platform) {
    ChainJoint x{true, Vec3::UnitX(), Vec3::Zero(), -kInfinity, kInfinity, 1.0, "platform_x"};
    ChainJoint y{true, Vec3::UnitY(), Vec3::Zero(), -kInfinity, kInfinity, 1.0, "platform_y"};
    ChainJoint yaw{false, Vec3::UnitZ(), Vec3::Zero(), -kInfinity, kInfinity, 1.5, "platform_yaw"};
    c.joints = {x, y, yaw};
    c.link_points.emplace_back();
    c.link_points.emplace_back();
    c.link_points.emplace_back();
    add_box_surface(c.link_points.back(), Vec3(-0.6, -0.35, 0.0), Vec3(0.6, 0.35, 0.5), platform_spacing);
  }
  const Vec3 base(0.3, 0.0, 0.5);
  const double z1 = 0.31, z2 = z1 + 0.4, z3 = z2 + 0.39, z4 = z3 + 0.078 + 0.1;
  struct A {
    Vec3 axis;
    double z, limit, velocity;
  };
  const A arm[7] = {{Vec3::UnitZ(), 0.0, 170, 110}, {Vec3::UnitY(), z1, 120, 110}, {Vec3::UnitZ(), z1, 170, 128},
                    {-Vec3::UnitY(), z2, 120, 128}, {Vec3::UnitZ(), z2, 170, 204}, {Vec3::UnitY(), z3, 120, 184},
                    {Vec3::UnitZ(), z3, 170, 184}};
  const double link_end[7] = {z1, z1, z2, z2, z3, z3, z4};
  const double link_start[7] = {0.0, z1, z1, z2, z2, z3, z3};
  for (int i = 0; i < 7; ++i) {
    c.joints.push_back(ChainJoint{false, arm[i].axis, base + Vec3(0, 0, arm[i].z), -arm[i].limit * deg,
                                  arm[i].limit * deg, arm[i].velocity * deg, "a" + std::to_string(i + 1)});
    c.link_points.emplace_back();
    if (link_end[i] > link_start[i]) {
      add_segment(c.link_points.back(), base + Vec3(0, 0, link_start[i]), base + Vec3(0, 0, link_end[i]), spacing);
    }
  }
  return c;
}

//! A working configuration of mobile_lwr (platform at its origin).
inline Eigen::VectorXd mobile_lwr_q(bool with_platform = true) {
  Eigen::VectorXd q = Eigen::VectorXd::Zero(with_platform ? 10 : 7);
  const double arm[7] = {0.3, 0.6, -0.2, -1.3, 0.4, 0.9, 0.1};
  for (int i = 0; i < 7; ++i) q[(with_platform ? 3 : 0) + i] = arm[i];
  return q;
}

}  // namespace closerange::reach::testing
