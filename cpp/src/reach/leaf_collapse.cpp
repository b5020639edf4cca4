//! Leaf subtrees swept as grown balls instead of joint by joint (docs/reachability.md (g)).
#include "sweep.hpp"

namespace closerange::reach::detail {

namespace {

//! The farthest a point at distance `rho` [m] from the joint's axis moves over the joint's reachable
//! interval: the chord 2ρ·sin(θ/2) of the largest turn θ ≤ π; for a prismatic joint its largest travel.
double joint_displacement(const Sweep& j, double rho) {
  const double extent = std::max(-j.lower, j.upper);
  if (j.prismatic) return extent;
  return 2.0 * rho * std::sin(0.5 * std::min(extent, kPi));
}

double distance_to_axis(const Sweep& j, const Vec3& p) {
  if (j.prismatic) return 0.0;
  const Vec3 w = p - j.origin;
  return (w - w.dot(j.axis) * j.axis).norm();
}

}  // namespace

SweptShapes collapse_leaf_subtrees(const std::vector<int>& parent_of_motion, const std::vector<Sweep>& sweeps,
                                   const Points3& points, const std::vector<int>& motion_of_point, double point_radius,
                                   double limit) {
  const std::size_t n_motions = sweeps.size(), n_points = motion_of_point.size();
  constexpr double kHuge = std::numeric_limits<double>::infinity();
  // (1) Per point the chord bound E of (b): after the joints from its own up to m it lies within E of
  // its current position. max_chord[m] is the largest E over m's subtree (+inf once above `limit`;
  // E only grows towards the root).
  std::vector<double> max_chord(n_motions, 0.0);
  for (std::size_t i = 0; i < n_points; ++i) {
    const Vec3 p = points.row(static_cast<Eigen::Index>(i)).transpose();
    double reach = point_radius;
    for (int m = motion_of_point[i]; m >= 0; m = parent_of_motion[m]) {
      if (max_chord[m] == kHuge) break;  // and so is everything above
      reach += joint_displacement(sweeps[m], distance_to_axis(sweeps[m], p) + reach);
      if (reach > limit) {
        for (int a = m; a >= 0 && max_chord[a] != kHuge; a = parent_of_motion[a]) max_chord[a] = kHuge;
        break;
      }
      max_chord[m] = std::max(max_chord[m], reach);
    }
  }
  // (2) Per motion a ball (centre on its axis, fixed to its parent's link) holding its whole subtree
  // under every motion of the subtree's joints, children first (they have lower indices).
  std::vector<Vec3> centre(n_motions, Vec3::Zero()), sum(n_motions, Vec3::Zero());
  std::vector<double> radius(n_motions, 0.0);
  std::vector<std::size_t> count(n_motions, 0);
  std::vector<std::vector<int>> own(n_motions), children(n_motions);
  for (std::size_t i = 0; i < n_points; ++i) {
    if (motion_of_point[i] >= 0) own[motion_of_point[i]].push_back(static_cast<int>(i));
  }
  for (std::size_t m = 0; m < n_motions; ++m) {
    if (parent_of_motion[m] >= 0) children[parent_of_motion[m]].push_back(static_cast<int>(m));
  }
  for (std::size_t m = 0; m < n_motions; ++m) {
    for (int i : own[m]) sum[m] += points.row(i).transpose();
    count[m] += own[m].size();
    for (int c : children[m]) sum[m] += sum[c], count[m] += count[c];
    if (count[m] == 0) continue;
    const Sweep& j = sweeps[m];
    const Vec3 mean = sum[m] / static_cast<double>(count[m]);
    // Candidates: the joint's origin and the mean's foot on the axis (a revolute joint keeps every
    // distance to a point of its axis); a prismatic joint adds its travel to any centre.
    const Vec3 foot = j.prismatic ? mean : j.origin + (mean - j.origin).dot(j.axis) * j.axis;
    double best = kHuge;
    for (const Vec3& c : {Vec3(j.origin), foot}) {
      double r = 0.0;
      for (int i : own[m]) r = std::max(r, (points.row(i).transpose() - c).norm() + point_radius);
      for (int k : children[m]) {
        if (count[k] > 0) r = std::max(r, (centre[k] - c).norm() + radius[k]);
      }
      if (j.prismatic) r += std::max(-j.lower, j.upper);
      if (r < best) best = r, centre[m] = c;
    }
    radius[m] = best;
  }
  // (3) A motion is collapsed when either bound of its subtree is within `limit`; both only grow
  // towards the root, so the collapsed motions are whole subtrees. A collapse root hands its subtree
  // to its parent: as grown points when their chord bound is the smaller, else as its one ball.
  auto collapsed = [&](int m) { return limit > 0.0 && count[m] > 0 && (max_chord[m] <= limit || radius[m] <= limit); };
  SweptShapes out;
  std::vector<Vec3> centres;
  for (std::size_t i = 0; i < n_points; ++i) {
    int m = motion_of_point[i];
    int root = -1;
    for (int a = m; a >= 0 && collapsed(a); a = parent_of_motion[a]) root = a;
    if (root < 0) {
      centres.push_back(points.row(static_cast<Eigen::Index>(i)).transpose());
      out.motion.push_back(m);
      out.radius.push_back(point_radius);
      continue;
    }
    if (max_chord[root] <= radius[root]) {
      double reach = point_radius;
      const Vec3 p = points.row(static_cast<Eigen::Index>(i)).transpose();
      for (int a = m; a != parent_of_motion[root]; a = parent_of_motion[a]) {
        reach += joint_displacement(sweeps[a], distance_to_axis(sweeps[a], p) + reach);
      }
      centres.push_back(p);
      out.motion.push_back(parent_of_motion[root]);
      out.radius.push_back(reach);
    }
  }
  for (std::size_t m = 0; m < n_motions; ++m) {
    const int parent = parent_of_motion[m];
    if (collapsed(static_cast<int>(m)) && (parent < 0 || !collapsed(parent)) && max_chord[m] > radius[m]) {
      centres.push_back(centre[m]);
      out.motion.push_back(parent);
      out.radius.push_back(radius[m]);
    }
    if (collapsed(static_cast<int>(m))) ++out.collapsed_motions;
  }
  out.points.resize(static_cast<Eigen::Index>(centres.size()), 3);
  for (std::size_t k = 0; k < centres.size(); ++k)
    out.points.row(static_cast<Eigen::Index>(k)) = centres[k].transpose();
  return out;
}

}  // namespace closerange::reach::detail
