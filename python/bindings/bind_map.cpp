#include "bindings.hpp"
#include "convert.hpp"
#include "voxel_mask.hpp"

#include <nanobind/stl/filesystem.h>
#include <nanobind/stl/optional.h>
#include <nanobind/stl/string.h>
#include <closerange/map/obstacle_octree.hpp>

#include <optional>

namespace closerange::python {

namespace {
//! The tree with the masks it was built from kept alive.
struct PyObstacleOctree {
  VoxelMask occupied, free;
  map::ObstacleOctree tree;
  PyObstacleOctree(const Lattice& lattice, VoxelMask occ, std::optional<VoxelMask> fr)
      : occupied(std::move(occ)),
        free(fr ? std::move(*fr) : VoxelMask{}),
        tree(lattice, {&occupied, fr ? &free : nullptr}) {}
};

std::optional<VoxelMask> optional_mask(const std::optional<MaskArray>& a, const Lattice& lattice, const char* name) {
  if (!a) return std::nullopt;
  return to_mask(*a, lattice, name);
}
}  // namespace

void bind_map(nb::module_& m) {
  nb::class_<PyObstacleOctree>(
      m, "ObstacleOctree",
      "A pruned OctoMap OcTree at the lattice resolution (SPEC §1.7): occupied and free leaves, "
      "unknown absent.")
      .def(
          "__init__",
          [](PyObstacleOctree* self, const Lattice& lattice, const MaskArray& occupied,
             const std::optional<MaskArray>& free) {
            new (self)
                PyObstacleOctree(lattice, to_mask(occupied, lattice, "occupied"), optional_mask(free, lattice, "free"));
          },
          nb::arg("lattice"), nb::arg("occupied"), nb::arg("free") = nb::none(),
          "occupied, free: bool/uint8 masks of lattice.size cells; a cell in both is occupied.")
      .def(
          "write_bt", [](const PyObstacleOctree& t, const std::filesystem::path& path) { t.tree.write_bt(path); },
          nb::arg("path"), "Writes a standard OctoMap .bt file.")
      .def(
          "to_bt_bytes",
          [](const PyObstacleOctree& t) {
            const std::string b = t.tree.to_bt_bytes();
            return nb::bytes(b.data(), b.size());
          },
          "The .bt file's bytes.")
      .def_prop_ro("num_nodes", [](const PyObstacleOctree& t) { return t.tree.num_nodes(); })
      .def_prop_ro("num_leaf_nodes", [](const PyObstacleOctree& t) { return t.tree.num_leaf_nodes(); })
      .def_prop_ro("resolution", [](const PyObstacleOctree& t) { return t.tree.resolution(); });

  m.def(
      "write_bt",
      [](const std::filesystem::path& path, const Lattice& lattice, const MaskArray& occupied,
         const std::optional<MaskArray>& free) {
        PyObstacleOctree(lattice, to_mask(occupied, lattice, "occupied"), optional_mask(free, lattice, "free"))
            .tree.write_bt(path);
      },
      nb::arg("path"), nb::arg("lattice"), nb::arg("occupied"), nb::arg("free") = nb::none(),
      "Writes masks on a lattice as a standard OctoMap .bt file (occupied, free; unknown absent; pruned).");

  m.def(
      "read_bt",
      [](const std::filesystem::path& path, const Lattice& lattice) {
        map::OctreeMasks masks = map::read_bt(path, lattice);
        return nb::make_tuple(to_numpy(std::move(masks.occupied), lattice), to_numpy(std::move(masks.free), lattice));
      },
      nb::arg("path"), nb::arg("lattice"),
      "Reads a .bt file (OctoMap's reader) onto a lattice: (occupied, free), (nz, ny, nx) bool arrays. Leaves outside "
      "the lattice are dropped. Raises RuntimeError naming the file.");

  m.def(
      "write_frame_octrees",
      [](const std::filesystem::path& dir, int frame, const Lattice& lattice, const MaskArray& obstacle,
         const MaskArray& measured, const MaskArray& free, const std::optional<MaskArray>& reachable) {
        const VoxelMask o = to_mask(obstacle, lattice, "obstacle"), mm = to_mask(measured, lattice, "measured"),
                        f = to_mask(free, lattice, "free");
        const std::optional<VoxelMask> c = optional_mask(reachable, lattice, "reachable");
        const map::FrameOctreePaths p = map::write_frame_octrees(dir, frame, lattice, {&o, &mm, &f, c ? &*c : nullptr});
        return nb::make_tuple(p.obstacle, p.measured, c ? nb::cast(p.reach) : nb::none());
      },
      nb::arg("dir"), nb::arg("frame"), nb::arg("lattice"), nb::arg("obstacle"), nb::arg("measured"), nb::arg("free"),
      nb::arg("reachable") = nb::none(),
      "Writes DIR/NNNNNN.bt (occupied = O, free = F), DIR/NNNNNN.measured.bt (occupied = M) and, with `reachable`, "
      "DIR/NNNNNN.reach.bt (occupied = C). Returns the three paths (the last None without reachable).");
}

}  // namespace closerange::python
