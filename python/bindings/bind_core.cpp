#include "bindings.hpp"
#include "convert.hpp"

#include <nanobind/stl/array.h>
#include <nanobind/stl/pair.h>
#include <closerange/core/lattice.hpp>

#include <array>

namespace closerange::python {

void bind_core(nb::module_& m) {
  nb::class_<Box>(m, "Box", "An axis-aligned box [min, max] in B [m].")
      .def(nb::init<Vec3, Vec3>(), nb::arg("min"), nb::arg("max"))
      .def_rw("min", &Box::min, "(3,) float64 [m]")
      .def_rw("max", &Box::max, "(3,) float64 [m]");

  nb::class_<Lattice>(m, "Lattice", "Voxel lattice aligned with OctoMap keys: cell k covers [k·r, (k+1)·r).")
      .def(
          "__init__",
          [](Lattice* self, double resolution, const std::array<double, 3>& min, const std::array<double, 3>& max) {
            new (self) Lattice(resolution, Box{Vec3(min.data()), Vec3(max.data())});
          },
          nb::arg("resolution"), nb::arg("min"), nb::arg("max"),
          "Lattice over the box [min, max] (m), widened outward to whole cells.")
      .def_ro_static("KEY_OFFSET", &Lattice::kKeyOffset,
                     "OctoMap's key of cell 0: cell indices lie in [-KEY_OFFSET, KEY_OFFSET - 1]")
      .def_static(
          "cell_range",
          [](double resolution, const std::array<double, 3>& min, const std::array<double, 3>& max) {
            const auto [first, last] = Lattice::cell_range(resolution, Box{Vec3(min.data()), Vec3(max.data())});
            return std::make_pair(first, last);
          },
          nb::arg("resolution"), nb::arg("min"), nb::arg("max"),
          "first and last cell index per axis ((3,), (3,) float64, whole numbers) of the box widened outward, "
          "before the key-range check")
      .def_prop_ro("resolution", &Lattice::resolution)
      .def_prop_ro("min_cell", &Lattice::min_cell, "(3,) int first cell index per axis")
      .def_prop_ro("dims", &Lattice::dims, "(3,) int cells per axis")
      .def_prop_ro("size", &Lattice::size)
      .def("cell_of", &Lattice::cell_of, nb::arg("point"), "cell index floor(p / r) of a point (3,) [m]")
      .def("centre", &Lattice::centre, nb::arg("cell"), "centre (3,) [m] of a cell");
}

}  // namespace closerange::python
