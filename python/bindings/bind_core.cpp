#include "bindings.hpp"
#include "convert.hpp"

#include <closerange/core/lattice.hpp>
#include <nanobind/stl/array.h>

#include <array>

namespace closerange::python {

void bind_core(nb::module_& m) {
  nb::class_<Lattice>(m, "Lattice", "Voxel lattice aligned with OctoMap keys: cell k covers [k·r, (k+1)·r).")
      .def(
          "__init__",
          [](Lattice* self, double resolution, const std::array<double, 3>& min, const std::array<double, 3>& max) {
            new (self) Lattice(resolution, Box{Vec3(min.data()), Vec3(max.data())});
          },
          nb::arg("resolution"), nb::arg("min"), nb::arg("max"),
          "Lattice over the box [min, max] (m), widened outward to whole cells.")
      .def_prop_ro("resolution", &Lattice::resolution)
      .def_prop_ro("min_cell", &Lattice::min_cell, "(3,) int first cell index per axis")
      .def_prop_ro("dims", &Lattice::dims, "(3,) int cells per axis")
      .def_prop_ro("size", &Lattice::size)
      .def("cell_of", &Lattice::cell_of, nb::arg("point"), "cell index floor(p / r) of a point (3,) [m]")
      .def("centre", &Lattice::centre, nb::arg("cell"), "centre (3,) [m] of a cell");
}

}  // namespace closerange::python
