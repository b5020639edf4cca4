#include <nanobind/stl/optional.h>
#include <nanobind/stl/pair.h>
#include <nanobind/stl/tuple.h>
#include <nanobind/stl/variant.h>
#include <closerange/filter/self_filter.hpp>

#include <string>

#include "bindings.hpp"
#include "convert.hpp"
#include "render_convert.hpp"

namespace closerange::python {
namespace {

using RangeArray = nb::ndarray<const float, nb::ndim<2>, nb::c_contig, nb::device::cpu>;

std::tuple<nb::ndarray<nb::numpy, float>, nb::ndarray<nb::numpy, uint8_t>> apply_filter(
    const filter::SelfFilter& self_filter, const std::vector<Eigen::Matrix4d>& T_base_link,
    const sensor::SensorModel& model, const Eigen::Matrix4d& T_base_sensor, const RangeArray& range,
    const std::optional<std::pair<double, double>>& floor) {
  sensor::RangeImage image{static_cast<int>(range.shape(1)), static_cast<int>(range.shape(0)),
                           std::vector<float>(range.data(), range.data() + range.size())};
  std::optional<filter::Floor> floor_plane;
  if (floor) floor_plane = filter::Floor{floor->first, floor->second};
  std::vector<Isometry3> poses;
  poses.reserve(T_base_link.size());
  for (std::size_t l = 0; l < T_base_link.size(); ++l)
    poses.push_back(to_isometry(T_base_link[l], ("T_base_link[" + std::to_string(l) + "]").c_str()));
  auto out = self_filter.apply(poses, model, to_isometry(T_base_sensor, "T_base_sensor"), image, floor_plane);
  std::vector<uint8_t> labels(out.label.size());
  for (std::size_t i = 0; i < labels.size(); ++i) labels[i] = static_cast<uint8_t>(out.label[i]);
  const auto h = range.shape(0), w = range.shape(1);
  return {to_numpy(std::move(out.range.value), {h, w}), to_numpy(std::move(labels), {h, w})};
}

}  // namespace

void bind_filter(nb::module_& m) {
  nb::enum_<filter::RayLabel>(m, "RayLabel",
                              "Self-filter label of a ray (an IntEnum: the uint8 values of SelfFilter.apply)",
                              nb::is_arithmetic())
      .value("none", filter::RayLabel::none)
      .value("obstacle", filter::RayLabel::obstacle)
      .value("robot", filter::RayLabel::robot)
      .value("floor", filter::RayLabel::floor);
  nb::class_<filter::Floor>(m, "Floor", "The floor plane z = `z` in B; points less than `margin` above it are floor.")
      .def(nb::init<double, double>(), nb::arg("z") = 0.0, nb::arg("margin") = 0.05)
      .def_rw("z", &filter::Floor::z, "[m]")
      .def_rw("margin", &filter::Floor::margin, "[m]");
  nb::class_<filter::SelfFilter>(
      m, "SelfFilter",
      "Labels measured points within `padding` of the robot's collision geometry (exact 3D test); "
      "one BVH per link, built once, in the link's frame.")
      .def(
          "__init__",
          [](filter::SelfFilter* self, const std::vector<MeshArrays>& link_meshes, double padding) {
            new (self) filter::SelfFilter({padding}, to_meshes(link_meshes));
          },
          nb::arg("link_meshes"), nb::arg("padding") = 0.03,
          "link_meshes: list of ((V, 3) float64 [m], (F, 3) int32), one per link in its own frame; padding [m] >= 0")
      .def_prop_ro("padding", [](const filter::SelfFilter& f) { return f.config().padding; })
      .def_prop_ro("link_count", [](const filter::SelfFilter& f) { return f.link_count(); })
      .def("apply", &apply_filter, nb::arg("T_base_link"), nb::arg("model"), nb::arg("T_base_sensor"), nb::arg("range"),
           nb::arg("floor") = nb::none(),
           "T_base_link: list of (4, 4) link poses in B, one per link mesh; model: DepthCamera | LaserScanner | Lidar; "
           "T_base_sensor (4, 4); range (H, W) float32 [m], NaN = no return; floor: (z, margin) [m] or None -> "
           "(range (H, W) float32 with too-close returns moved to range_min, NaN for none; labels (H, W) uint8 "
           "0 none, 1 obstacle, 2 robot, 3 floor)");
}

}  // namespace closerange::python
