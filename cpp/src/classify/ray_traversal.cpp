#include <closerange/classify/ray_traversal.hpp>

#include "ray_span.hpp"

#include <octomap/OcTree.h>

#include <algorithm>
#include <cmath>

namespace closerange::classify {
namespace {

//! Marks the keys of segment [t0, t1] of ray origin + t·dir: computeRayKeys (end excluded), plus the end key
//! when `with_end`.
void mark_segment(const octomap::OcTree& tree, const Lattice& lattice, const Vec3& origin, const Vec3& dir, double t0,
                  double t1, bool with_end, octomap::KeyRay& keys, VoxelMask& mask) {
  if (!(t1 >= t0)) return;
  const Vec3 a = origin + t0 * dir, b = origin + t1 * dir;
  const octomap::point3d pa(float(a.x()), float(a.y()), float(a.z())), pb(float(b.x()), float(b.y()), float(b.z()));
  auto mark_key = [&](const octomap::OcTreeKey& key) {
    const Vec3i cell(static_cast<int>(key[0]) - Lattice::kKeyOffset, static_cast<int>(key[1]) - Lattice::kKeyOffset,
                     static_cast<int>(key[2]) - Lattice::kKeyOffset);
    if (lattice.contains(cell)) mask[lattice.index(cell)] = 1;
  };
  if (tree.computeRayKeys(pa, pb, keys)) {
    for (const auto& key : keys) mark_key(key);
  }
  if (with_end) {
    octomap::OcTreeKey key;
    if (tree.coordToKeyChecked(pb, key)) mark_key(key);
  }
}

}  // namespace

SensorSets classify_traversal(const Lattice& lattice, const sensor::Sensor& sensor, const Isometry3& T_base_sensor,
                              const filter::LabelledRays& rays, const Config& config) {
  detail::validate(lattice, sensor, T_base_sensor, rays, config);
  const std::size_t n = lattice.size();
  SensorSets sets{VoxelMask(n, 0), VoxelMask(n, 0), VoxelMask(n, 0), VoxelMask(n, 0), VoxelMask(n, 0), VoxelMask(n, 0)};
  detail::bin_obstacle_points(lattice, sensor, T_base_sensor, rays, {}, sets.P);

  const octomap::OcTree tree(lattice.resolution());
  octomap::KeyRay keys;
  VoxelMask free_candidates(n, 0);
  const double rmin = sensor::range_min(sensor.model), rmax = sensor::range_max(sensor.model);
  // Rays are clipped to the box grown by a hair: computeRayKeys drops the last cell before an end point that
  // lies exactly on a cell face (it stops once the next face is not nearer than the end), as a box exit does.
  Box box = lattice.bounds();
  box.min.array() -= 1e-4 * lattice.resolution(), box.max.array() += 1e-4 * lattice.resolution();
  const Vec3 origin = T_base_sensor.translation();
  const int width = rays.range.width;
  for (std::size_t i = 0; i < rays.label.size(); ++i) {
    const int u = static_cast<int>(i % width), v = static_cast<int>(i / width);
    const Vec3 dir = T_base_sensor.linear() * detail::ray_direction(sensor.model, u, v);
    double t_in = 0.0, t_out = 0.0;
    if (!detail::clip_to_box(origin, dir, box, t_in, t_out)) continue;
    const detail::RaySpan span =
        detail::ray_span(rays.label[i], rays.range.value[i], rmin, rmax, sensor.invalid, sensor.noise);
    // V: [range_min, range_max]; free candidates: [range_min, f) (end excluded); hidden: [f, e] (end included).
    mark_segment(tree, lattice, origin, dir, std::max(rmin, t_in), std::min(rmax, t_out), true, keys, sets.V);
    const double free_end = std::min(span.free_end, t_out);
    if (free_end > std::max(rmin, t_in)) {
      mark_segment(tree, lattice, origin, dir, std::max(rmin, t_in), free_end, false, keys, free_candidates);
    }
    VoxelMask& hidden = span.hidden == detail::Hidden::obstacle ? sets.O
                        : span.hidden == detail::Hidden::robot  ? sets.R
                                                                : sets.U;
    mark_segment(tree, lattice, origin, dir, std::max(span.free_end, t_in), std::min(span.hidden_end, t_out), true,
                 keys, hidden);
  }
  for (std::size_t i = 0; i < n; ++i) {
    sets.F[i] = free_candidates[i] && !sets.O[i] && !sets.R[i] && !sets.U[i];
  }
  detail::apply_restriction(config, sets);
  if (config.outputs == Outputs::fusion_only) {
    for (VoxelMask* unused : {&sets.R, &sets.U, &sets.V}) VoxelMask().swap(*unused);
  }
  return sets;
}

OctomapInsertion octomap_insert_point_cloud(const Lattice& lattice, const sensor::Sensor& sensor,
                                            const Isometry3& T_base_sensor, const filter::LabelledRays& rays) {
  detail::validate(lattice, sensor, T_base_sensor, rays, Config{});
  const double rmin = sensor::range_min(sensor.model), rmax = sensor::range_max(sensor.model);
  const Box box = lattice.bounds();
  const int width = rays.range.width;
  octomap::Pointcloud cloud;
  cloud.reserve(rays.label.size());
  for (std::size_t i = 0; i < rays.label.size(); ++i) {
    const filter::RayLabel label = rays.label[i];
    if (label != filter::RayLabel::obstacle && label != filter::RayLabel::floor) continue;
    const float raw = rays.range.value[i];
    if (!(std::isfinite(raw) && raw <= rmax)) continue;  // no return (sensor_sets.hpp)
    const int u = static_cast<int>(i % width), v = static_cast<int>(i / width);
    const Vec3 p = T_base_sensor * (std::max<double>(raw, rmin) * detail::ray_direction(sensor.model, u, v));
    if ((p.array() < box.min.array()).any() || (p.array() >= box.max.array()).any()) continue;
    cloud.push_back(float(p.x()), float(p.y()), float(p.z()));
  }
  octomap::OcTree tree(lattice.resolution());
  const Vec3 o = T_base_sensor.translation();
  tree.insertPointCloud(cloud, octomap::point3d(float(o.x()), float(o.y()), float(o.z())));
  OctomapInsertion out;
  out.points = cloud.size();
  out.nodes = tree.size();
  for (auto it = tree.begin_leafs(), end = tree.end_leafs(); it != end; ++it)
    out.occupied_leaves += tree.isNodeOccupied(*it);
  return out;
}

}  // namespace closerange::classify
