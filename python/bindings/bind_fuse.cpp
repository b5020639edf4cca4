#include "bindings.hpp"
#include "convert.hpp"
#include "voxel_mask.hpp"

#include <nanobind/stl/string.h>
#include <nanobind/stl/vector.h>
#include <closerange/fuse/fusion.hpp>

namespace closerange::python {

namespace {
//! One sensor's sets, owned (Python arrays are copied in).
struct SensorSets {
  std::string name;
  VoxelMask P, O, F;
  bool stale = false;
};

fuse::FusionResult fuse_owned(const Lattice& lattice, const MaskArray& reachable,
                              const std::vector<SensorSets>& sensors, const std::string& stale_policy) {
  if (stale_policy != "unknown" && stale_policy != "keep_obstacles") {
    throw std::invalid_argument("stale_policy: must be 'unknown' or 'keep_obstacles' (got '" + stale_policy + "')");
  }
  std::vector<fuse::SensorSetsView> views;
  for (const SensorSets& s : sensors) views.push_back({s.name, &s.P, &s.O, &s.F, s.stale});
  const fuse::FusionConfig config{stale_policy == "unknown" ? fuse::StalePolicy::unknown
                                                            : fuse::StalePolicy::keep_obstacles};
  return fuse::fuse(lattice, to_mask(reachable, lattice, "reachable"), views, config);
}
}  // namespace

void bind_fuse(nb::module_& m) {
  nb::class_<SensorSets>(m, "FusionInput", "One sensor's sets P, O, F on a lattice (copied), and whether it is stale.")
      .def(
          "__init__",
          [](SensorSets* self, const std::string& name, const Lattice& lattice, const MaskArray& P, const MaskArray& O,
             const MaskArray& F, bool stale) {
            new (self)
                SensorSets{name, to_mask(P, lattice, "P"), to_mask(O, lattice, "O"), to_mask(F, lattice, "F"), stale};
          },
          nb::arg("name"), nb::arg("lattice"), nb::arg("P"), nb::arg("O"), nb::arg("F"), nb::arg("stale") = false,
          "P, O, F: bool/uint8 arrays of lattice.size cells ((nz, ny, nx) order).")
      .def_ro("name", &SensorSets::name)
      .def_ro("stale", &SensorSets::stale);

  nb::class_<fuse::FusionResult>(m, "FusionResult", "Fused sets of one frame (SPEC §1.6); masks are (nz, ny, nx) bool.")
      .def_ro("reachable_voxels", &fuse::FusionResult::reachable_voxels)
      .def_ro("obstacle_voxels", &fuse::FusionResult::obstacle_voxels)
      .def_ro("measured_voxels", &fuse::FusionResult::measured_voxels)
      .def_ro("occluded_voxels", &fuse::FusionResult::occluded_voxels)
      .def_ro("free_voxels", &fuse::FusionResult::free_voxels)
      .def_ro("unknown_voxels", &fuse::FusionResult::unknown_voxels)
      .def_ro("stale_sensors", &fuse::FusionResult::stale_sensors);

  m.def(
      "fuse",
      [](const Lattice& lattice, const MaskArray& reachable, const std::vector<SensorSets>& sensors,
         const std::string& stale_policy) {
        fuse::FusionResult r = fuse_owned(lattice, reachable, sensors, stale_policy);
        return nb::make_tuple(r, to_numpy(std::move(r.obstacle), lattice), to_numpy(std::move(r.measured), lattice),
                              to_numpy(std::move(r.free), lattice));
      },
      nb::arg("lattice"), nb::arg("reachable"), nb::arg("sensors"), nb::arg("stale_policy") = "unknown",
      "Fusion, paper eq. 3–4: O = C ∩ ∪(P_i ∪ Õ_i), Õ_i = O_i \\ ∪_{j≠i} F_j; F = C ∩ ∪F_i \\ O.\n"
      "reachable: C(t), bool/uint8 of lattice.size cells. sensors: list of FusionInput.\n"
      "stale_policy: 'unknown' (a stale sensor contributes nothing) or 'keep_obstacles' (only no free space).\n"
      "Returns (result: FusionResult, obstacle, measured, free) with the masks as (nz, ny, nx) bool arrays.");
}

}  // namespace closerange::python
