#include "bindings.hpp"
#include "convert.hpp"
#include "voxel_mask.hpp"

#include <nanobind/stl/array.h>
#include <nanobind/stl/optional.h>
#include <nanobind/stl/variant.h>
#include <closerange/classify/ray_traversal.hpp>
#include <closerange/classify/sensor_sets.hpp>

#include <optional>
#include <stdexcept>
#include <string>

namespace closerange::python {
namespace {

//! The sets of one frame with the lattice shape they are laid out in.
struct SetsResult {
  Lattice lattice;
  classify::SensorSets sets;
};

using AnyArray = nb::ndarray<nb::c_contig, nb::device::cpu>;

//! Checks a (H, W) array of `dtype` named `name` against the model's grid.
void check_grid(const AnyArray& array, nb::dlpack::dtype dtype, const char* dtype_name, int width, int height,
                const char* name) {
  if (array.dtype() != dtype) throw std::invalid_argument(std::string(name) + ": dtype must be " + dtype_name);
  if (array.ndim() != 2 || array.shape(0) != static_cast<size_t>(height) ||
      array.shape(1) != static_cast<size_t>(width)) {
    std::string shape = "(";
    for (size_t i = 0; i < array.ndim(); ++i) shape += (i ? ", " : "") + std::to_string(array.shape(i));
    throw std::invalid_argument(std::string(name) + ": shape must be (H, W) = (" + std::to_string(height) + ", " +
                                std::to_string(width) + ") for this model, got " + shape + ")");
  }
}

//! Rays from a checked (H, W) float32 range and uint8 label array.
filter::LabelledRays to_rays(const AnyArray& range, const AnyArray& labels, int width, int height) {
  const std::size_t n = static_cast<std::size_t>(width) * height;
  filter::LabelledRays rays;
  rays.range = sensor::RangeImage{width, height, std::vector<float>(n)};
  rays.label.resize(n);
  const auto* r = static_cast<const float*>(range.data());
  const auto* l = static_cast<const uint8_t*>(labels.data());
  for (std::size_t i = 0; i < n; ++i) {
    if (l[i] > static_cast<uint8_t>(filter::RayLabel::floor)) {
      throw std::invalid_argument("labels: value " + std::to_string(l[i]) +
                                  " is not a RayLabel (0 none, 1 obstacle, "
                                  "2 robot, 3 floor)");
    }
    rays.range.value[i] = r[i];
    rays.label[i] = static_cast<filter::RayLabel>(l[i]);
  }
  return rays;
}

SetsResult classify_frame(const Lattice& lattice, const sensor::SensorModel& model, const Eigen::Matrix4d& T,
                          const AnyArray& range, const AnyArray& labels, sensor::InvalidPolicy invalid,
                          const std::array<double, 4>& noise, classify::FreeSpace free_space, classify::Method method,
                          const std::optional<MaskArray>& restrict_to) {
  const int width = std::visit([](const auto& m) { return m.width_rays(); }, model);
  const int height = std::visit([](const auto& m) { return m.height_rays(); }, model);
  check_grid(range, nb::dtype<float>(), "float32", width, height, "range");
  check_grid(labels, nb::dtype<uint8_t>(), "uint8", width, height, "labels");
  sensor::Sensor sensor{
      "sensor", model, "", Isometry3::Identity(), invalid, sensor::NoiseModel{noise[0], noise[1], noise[2], noise[3]}};
  classify::Config config;
  config.free_space = free_space;
  config.method = method;
  VoxelMask mask;
  if (restrict_to) mask = to_mask(*restrict_to, lattice, "restrict_to");
  config.restrict_to = mask;

  const filter::LabelledRays rays = to_rays(range, labels, width, height);
  const Isometry3 T_base_sensor = to_isometry(T, "T_base_sensor");
  nb::gil_scoped_release release;
  return SetsResult{lattice, classify::compute_sensor_sets(lattice, sensor, T_base_sensor, rays, config)};
}

nb::dict octomap_insertion(const Lattice& lattice, const sensor::SensorModel& model, const Eigen::Matrix4d& T,
                           const AnyArray& range, const AnyArray& labels) {
  const int width = std::visit([](const auto& m) { return m.width_rays(); }, model);
  const int height = std::visit([](const auto& m) { return m.height_rays(); }, model);
  check_grid(range, nb::dtype<float>(), "float32", width, height, "range");
  check_grid(labels, nb::dtype<uint8_t>(), "uint8", width, height, "labels");
  const filter::LabelledRays rays = to_rays(range, labels, width, height);
  const sensor::Sensor sensor{"sensor", model, "", Isometry3::Identity(), sensor::InvalidPolicy::unknown, {}};
  const Isometry3 T_base_sensor = to_isometry(T, "T_base_sensor");
  classify::OctomapInsertion out;
  {
    nb::gil_scoped_release release;
    out = classify::octomap_insert_point_cloud(lattice, sensor, T_base_sensor, rays);
  }
  nb::dict d;
  d["points"] = out.points;
  d["nodes"] = out.nodes;
  d["occupied_leaves"] = out.occupied_leaves;
  return d;
}

}  // namespace

void bind_classify(nb::module_& m) {
  nb::enum_<classify::FreeSpace>(m, "FreeSpace", "Which voxels a sensor proves free (SPEC §3.1 fusion.free_space).")
      .value("strict", classify::FreeSpace::strict, "the rays cover the whole voxel")
      .value("paper", classify::FreeSpace::paper, "some ray crosses the voxel (the paper's choice)");
  nb::enum_<classify::Method>(m, "Method", "How the per-sensor sets are computed.")
      .value("projection", classify::Method::projection, "the fast path: min tables over each voxel's footprint")
      .value("traversal", classify::Method::traversal, "the reference: per-ray traversal (OctoMap computeRayKeys)");
  static_assert(static_cast<int>(filter::RayLabel::none) == 0 && static_cast<int>(filter::RayLabel::floor) == 3);
  auto mask_prop = [](VoxelMask classify::SensorSets::*member) {
    return [member](const SetsResult& s) { return to_numpy(s.sets.*member, s.lattice); };
  };
  nb::class_<SetsResult>(
      m, "SensorSets", "Per-sensor voxel sets of one frame (SPEC §1.5), each a (nz, ny, nx) bool array on the lattice.")
      .def_prop_ro("P", mask_prop(&classify::SensorSets::P), nb::rv_policy::move,
                   "voxels holding an obstacle point (exact)")
      .def_prop_ro("O", mask_prop(&classify::SensorSets::O), nb::rv_policy::move,
                   "occupied or occluded by obstacle rays (over-approximated)")
      .def_prop_ro("R", mask_prop(&classify::SensorSets::R), nb::rv_policy::move,
                   "occupied or occluded by robot rays (over-approximated)")
      .def_prop_ro("U", mask_prop(&classify::SensorSets::U), nb::rv_policy::move,
                   "unknown: invalid rays per policy, or hidden by floor points")
      .def_prop_ro("F", mask_prop(&classify::SensorSets::F), nb::rv_policy::move, "certified free (under-approximated)")
      .def_prop_ro("V", mask_prop(&classify::SensorSets::V), nb::rv_policy::move,
                   "in the field of view within [range_min, range_max]");
  m.def("classify", &classify_frame, nb::arg("lattice"), nb::arg("model"), nb::arg("T_base_sensor"), nb::arg("range"),
        nb::arg("labels"), nb::arg("invalid") = sensor::InvalidPolicy::unknown,
        nb::arg("noise") = std::array<double, 4>{0, 0, 0, 0}, nb::arg("free_space") = classify::FreeSpace::strict,
        nb::arg("method") = classify::Method::projection, nb::arg("restrict_to") = nb::none(),
        "Per-sensor sets of one frame. model: DepthCamera | LaserScanner | Lidar; T_base_sensor (4, 4) float64 maps "
        "the sensor frame (optical frame for cameras) into B; range (H, W) float32 [m] (z-depth for cameras, distance "
        "for scanners; NaN = no return); labels (H, W) uint8 RayLabel values; invalid: InvalidPolicy; "
        "noise (s0, s1, s2, k): σ = s0 + s1·z + s2·z² [m], free space ends k·σ before a return; free_space: FreeSpace; "
        "method: Method; restrict_to: optional bool/uint8 mask of lattice.size() cells. "
        "ValueError naming the argument on a wrong dtype, shape or value.");
  m.def("octomap_insert_point_cloud", &octomap_insertion, nb::arg("lattice"), nb::arg("model"),
        nb::arg("T_base_sensor"), nb::arg("range"), nb::arg("labels"),
        "The benchmark's baseline: OctoMap's own OcTree::insertPointCloud of the frame's obstacle and floor points "
        "in the box, into a fresh tree at the lattice's resolution (classify::octomap_insert_point_cloud). Arguments "
        "as classify's; returns {points, nodes, occupied_leaves}.");
}

}  // namespace closerange::python
