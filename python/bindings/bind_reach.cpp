#include "bindings.hpp"
#include "convert.hpp"

#include <nanobind/stl/string.h>
#include <nanobind/stl/vector.h>
#include <closerange/reach/reachability_grid.hpp>

namespace closerange::python {

namespace {

//! A lattice-shaped (nz, ny, nx) numpy copy of a dense per-cell array (x fastest).
template <typename T>
nb::ndarray<nb::numpy, T> lattice_array(std::vector<T> values, const Vec3i& dims) {
  return to_numpy(std::move(values), {static_cast<std::size_t>(dims.z()), static_cast<std::size_t>(dims.y()),
                                      static_cast<std::size_t>(dims.x())});
}

//! The robot stage binds RobotState / JointMotion; until it does, plain value bindings live here.
void bind_robot_state_fallback(nb::module_& m) {
  if (!nb::type<robot::JointMotion>().is_valid()) {
    nb::class_<robot::JointMotion>(m, "JointMotion", "A moving joint at the current state, in B (SPEC §1.2).")
        .def(nb::init<>())
        .def_rw("name", &robot::JointMotion::name)
        .def_rw("prismatic", &robot::JointMotion::prismatic)
        .def_rw("axis_base", &robot::JointMotion::axis_base, "(3,) unit axis in B")
        .def_rw("origin_base", &robot::JointMotion::origin_base, "(3,) point on the axis in B [m]")
        .def_rw("lower_delta", &robot::JointMotion::lower_delta, "lowest reachable displacement (<= 0)")
        .def_rw("upper_delta", &robot::JointMotion::upper_delta, "highest reachable displacement (>= 0)")
        .def_rw("max_velocity", &robot::JointMotion::max_velocity, "[rad/s or m/s]")
        .def_rw("child_link", &robot::JointMotion::child_link)
        .def_rw("parent_joint", &robot::JointMotion::parent_joint);
  }
  if (!nb::type<robot::RobotState>().is_valid()) {
    nb::class_<robot::RobotState>(m, "RobotState", "The robot at one joint state, in B.")
        .def(nb::init<>())
        .def_rw("motions", &robot::RobotState::motions, "moving joints, leaves to root")
        .def_rw("link_motion", &robot::RobotState::link_motion, "per link: nearest moving joint above it, or -1");
  }
}

}  // namespace

void bind_reach(nb::module_& m) {
  bind_robot_state_fallback(m);

  nb::class_<reach::ReachableSet>(m, "ReachableSet", "C(t): min time to reach per lattice cell and the binary set.")
      .def_prop_ro("count", &reach::ReachableSet::count, "number of reachable cells")
      .def_prop_ro(
          "min_time", [](const reach::ReachableSet& s) { return lattice_array(s.min_time, s.dims); },
          nb::rv_policy::move,
          "(nz, ny, nx) float32 min time to reach [s], +inf = unreachable; [z, y, x] from lattice.min_cell")
      .def_prop_ro(
          "reachable", [](const reach::ReachableSet& s) { return lattice_array(s.reachable, s.dims); },
          nb::rv_policy::move, "(nz, ny, nx) uint8 mask of C(t), 1 = reachable")
      .def_ro("sweep_cell", &reach::ReachableSet::sweep_cell, "internal sweep cell edge used [m]");

  nb::class_<reach::ReachabilityGrid>(m, "ReachabilityGrid",
                                      "Reachability grid C(t) of SPEC §1.2 (conservative joint-space sweep).")
      .def(
          "__init__",
          [](reach::ReachabilityGrid* self, double horizon, double point_radius, double sweep_cell,
             double step_fraction, double time_step, double leaf_collapse) {
            reach::ReachabilityGrid::Config config{horizon, point_radius, sweep_cell, step_fraction, time_step};
            config.leaf_collapse = leaf_collapse;
            new (self) reach::ReachabilityGrid(config);
          },
          nb::arg("horizon") = 0.5, nb::arg("point_radius") = 0.05, nb::arg("sweep_cell") = 0.0,
          nb::arg("step_fraction") = 1.0, nb::arg("time_step") = 0.05, nb::arg("leaf_collapse") = 0.3,
          "horizon [s]; point_radius [m]: every geometry point lies within it of an input point; "
          "sweep_cell [m]: internal cell target (0 = the lattice resolution); step_fraction: sweep step in cells; "
          "time_step [s]: time flooring; "
          "leaf_collapse [m]: leaf subtrees moving at most this far are swept as grown balls (0 = every joint)")
      .def(
          "compute",
          [](const reach::ReachabilityGrid& self, const Lattice& lattice, const robot::RobotState& state,
             const Eigen::Ref<const Points3>& points_base, const std::vector<int>& link_of_point) {
            return self.compute(lattice, state, points_base, link_of_point);
          },
          nb::arg("lattice"), nb::arg("state"), nb::arg("points_base"), nb::arg("link_of_point"),
          "points_base: (N, 3) float64 [m] in B; link_of_point: (N,) int link indices. Returns a ReachableSet.");
}

}  // namespace closerange::python
