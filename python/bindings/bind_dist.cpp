#include "bindings.hpp"
#include "convert.hpp"
#include "voxel_mask.hpp"

#include <nanobind/stl/optional.h>
#include <nanobind/stl/pair.h>
#include <nanobind/stl/string.h>
#include <nanobind/stl/vector.h>
#include <closerange/dist/min_distance.hpp>
#include <closerange/dist/separation.hpp>

#include <utility>

namespace closerange::python {

namespace {
using Vertices = Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor>;
using FaceArray = Eigen::Matrix<int32_t, Eigen::Dynamic, 3, Eigen::RowMajor>;

dist::RobotGeometry robot_geometry(const Eigen::Ref<const Points3>& sample_points,
                                   const std::vector<int>& link_of_point,
                                   const std::vector<std::pair<Vertices, FaceArray>>& link_meshes,
                                   const std::vector<std::string>& link_names) {
  dist::RobotGeometry robot{sample_points, link_of_point, {}, link_names};
  for (const auto& [v, f] : link_meshes) robot.link_meshes_base.push_back(TriangleMesh{v, f});
  return robot;
}

}  // namespace

void bind_dist(nb::module_& m) {
  nb::enum_<dist::DistanceKind>(m, "DistanceKind", "Which distance the separation monitoring is given.")
      .value("bound", dist::DistanceKind::bound, "min_distance_bound: to the obstacle voxels' boxes")
      .value("centres", dist::DistanceKind::centres, "min_distance: to the voxel centres");
  nb::class_<dist::ObstacleIndex>(m, "ObstacleIndex", "Spatial index of the obstacle voxels O(t) of one frame.")
      .def(
          "__init__",
          [](dist::ObstacleIndex* self, const Lattice& lattice, const MaskArray& obstacle) {
            new (self) dist::ObstacleIndex(lattice, to_mask(obstacle, lattice, "obstacle"));
          },
          nb::arg("lattice"), nb::arg("obstacle"), "obstacle: bool/uint8 mask of lattice.size cells.")
      .def_prop_ro("obstacle_voxels", &dist::ObstacleIndex::obstacle_voxels)
      .def_prop_ro("boundary_voxels", &dist::ObstacleIndex::boundary_voxels);

  nb::class_<dist::LinkDistance>(m, "LinkDistance",
                                 "Minimum distances of one link [m] (None: no samples / no obstacle).")
      .def_ro("min_distance", &dist::LinkDistance::min_distance)
      .def_ro("min_distance_bound", &dist::LinkDistance::min_distance_bound);

  nb::class_<dist::DistanceResult>(m, "DistanceResult",
                                   "Minimum distance robot – O(t) (SPEC §1.8). Every field None when O(t) is empty. "
                                   "Points are (3,) float64 in B [m].")
      .def_ro("min_distance", &dist::DistanceResult::min_distance, "sample points to voxel centres (the paper's)")
      .def_ro("robot_point", &dist::DistanceResult::robot_point)
      .def_ro("obstacle_point", &dist::DistanceResult::obstacle_point)
      .def_ro("link", &dist::DistanceResult::link)
      .def_ro("link_name", &dist::DistanceResult::link_name)
      .def_ro("min_distance_bound", &dist::DistanceResult::min_distance_bound,
              "robot meshes to voxel boxes: never above the true distance")
      .def_ro("bound_robot_point", &dist::DistanceResult::bound_robot_point)
      .def_ro("bound_obstacle_point", &dist::DistanceResult::bound_obstacle_point)
      .def_ro("bound_link", &dist::DistanceResult::bound_link)
      .def_ro("links", &dist::DistanceResult::links, "per link index")
      .def_ro("obstacle_voxels", &dist::DistanceResult::obstacle_voxels)
      .def_ro("boundary_voxels", &dist::DistanceResult::boundary_voxels);

  m.def(
      "min_distance",
      [](const dist::ObstacleIndex& obstacles, const Eigen::Ref<const Points3>& sample_points,
         const std::vector<int>& link_of_point, const std::vector<std::pair<Vertices, FaceArray>>& link_meshes,
         const std::vector<std::string>& link_names, bool compute_bound) {
        return dist::min_distance(robot_geometry(sample_points, link_of_point, link_meshes, link_names), obstacles,
                                  dist::DistanceRequest{compute_bound});
      },
      nb::arg("obstacles"), nb::arg("sample_points"), nb::arg("link_of_point"),
      nb::arg("link_meshes") = std::vector<std::pair<Vertices, FaceArray>>{},
      nb::arg("link_names") = std::vector<std::string>{}, nb::arg("compute_bound") = true,
      "sample_points: (N, 3) float64 [m] in B; link_of_point: (N,) link index; link_meshes: per link index\n"
      "(vertices (V, 3) float64 [m] in B, faces (F, 3) int32); link_names: per link index.");

  nb::class_<dist::SeparationConfig>(m, "SeparationConfig", "Speed and separation monitoring (ISO/TS 15066 §5.5.4).")
      .def(nb::init<>())
      .def_rw("human_speed", &dist::SeparationConfig::human_speed, "v_h [m/s] (1.6, ISO 13855)")
      .def_rw("reaction_time", &dist::SeparationConfig::reaction_time, "T_r [s]")
      .def_rw("stopping_time", &dist::SeparationConfig::stopping_time, "T_s [s]")
      .def_rw("stopping_distance", &dist::SeparationConfig::stopping_distance, "S_s at full speed [m], optional")
      .def_rw("robot_deceleration", &dist::SeparationConfig::robot_deceleration, "a [m/s^2], optional")
      .def_rw("intrusion_distance", &dist::SeparationConfig::intrusion_distance, "C [m]")
      .def_rw("sensor_uncertainty", &dist::SeparationConfig::sensor_uncertainty, "Z_d sensor part [m]")
      .def_rw("robot_uncertainty", &dist::SeparationConfig::robot_uncertainty, "Z_r [m]")
      .def_rw("min_speed_factor", &dist::SeparationConfig::min_speed_factor, "factors below this become 0");

  nb::class_<dist::SeparationResult>(m, "SeparationResult",
                                     "Protective separation distance, its terms [m] and the speed factor.")
      .def_ro("protective_distance", &dist::SeparationResult::protective_distance)
      .def_ro("human_term", &dist::SeparationResult::human_term)
      .def_ro("reaction_term", &dist::SeparationResult::reaction_term)
      .def_ro("stopping_term", &dist::SeparationResult::stopping_term)
      .def_ro("intrusion_distance", &dist::SeparationResult::intrusion_distance)
      .def_ro("human_uncertainty", &dist::SeparationResult::human_uncertainty)
      .def_ro("robot_uncertainty", &dist::SeparationResult::robot_uncertainty)
      .def_ro("minimum_distance", &dist::SeparationResult::minimum_distance)
      .def_ro("distance", &dist::SeparationResult::distance)
      .def_ro("margin", &dist::SeparationResult::margin)
      .def_ro("speed_factor", &dist::SeparationResult::speed_factor)
      .def_ro("allowed_speed", &dist::SeparationResult::allowed_speed);

  m.def(
      "separation",
      [](const dist::SeparationConfig& config, std::optional<double> distance, double robot_speed, double resolution,
         dist::DistanceKind kind) {
        return dist::separation(config, {distance, kind, resolution, robot_speed});
      },
      nb::arg("config"), nb::arg("distance"), nb::arg("robot_speed"), nb::arg("resolution") = 0.10,
      nb::arg("kind") = dist::DistanceKind::bound,
      "distance [m] (None: no obstacle); robot_speed v_r [m/s]; resolution r [m]; kind: DistanceKind.bound "
      "(min_distance_bound)\n"
      "or DistanceKind.centres (min_distance: Z_d gains (√3/2)·r).");
}

}  // namespace closerange::python
