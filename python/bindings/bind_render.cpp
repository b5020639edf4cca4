#include <nanobind/stl/tuple.h>
#include <nanobind/stl/variant.h>
#include <closerange/render/render.hpp>

#include <cmath>
#include <limits>

#include "bindings.hpp"
#include "convert.hpp"
#include "render_convert.hpp"

namespace closerange::python {
namespace {

using Points3Ref = Eigen::Ref<const Points3>;

//! Casts N rays; directions are normalised here, distances are along the unit ray.
std::tuple<nb::ndarray<nb::numpy, double>, nb::ndarray<nb::numpy, int32_t>> cast_rays(const render::RayCaster& caster,
                                                                                      const Points3Ref& origins,
                                                                                      const Points3Ref& directions,
                                                                                      double max_distance) {
  if (origins.rows() != directions.rows()) {
    throw std::invalid_argument("cast: origins has " + std::to_string(origins.rows()) + " rows but directions has " +
                                std::to_string(directions.rows()));
  }
  const auto n = static_cast<std::size_t>(origins.rows());
  std::vector<double> distance(n, std::numeric_limits<double>::quiet_NaN());
  std::vector<int32_t> mesh(n, -1);
  for (std::size_t i = 0; i < n; ++i) {
    const Vec3 d = directions.row(i).transpose();
    const double norm = d.norm();
    if (!(norm > 0.0) || !std::isfinite(norm)) continue;
    if (const auto hit = caster.cast(origins.row(i).transpose(), d / norm, max_distance)) {
      distance[i] = hit->distance;
      mesh[i] = hit->mesh;
    }
  }
  return {to_numpy(std::move(distance), {n}), to_numpy(std::move(mesh), {n})};
}

std::tuple<nb::ndarray<nb::numpy, float>, nb::ndarray<nb::numpy, int32_t>> render_arrays(
    const sensor::SensorModel& model, const std::vector<MeshArrays>& meshes_sensor) {
  auto r = render::render(model, to_meshes(meshes_sensor));
  const auto h = static_cast<std::size_t>(r.range.height), w = static_cast<std::size_t>(r.range.width);
  return {to_numpy(std::move(r.range.value), {h, w}), to_numpy(std::move(r.mesh_id), {h, w})};
}

}  // namespace

void bind_render(nb::module_& m) {
  m.def("render", &render_arrays, nb::arg("model"), nb::arg("meshes_sensor"),
        "Renders meshes [(V, 3) float64 vertices [m], (F, 3) int32 faces] given in the sensor frame with the "
        "model's projection -> (range (H, W) float32, NaN = nothing; mesh_id (H, W) int32, -1 = none). "
        "No range limits are applied.");
  nb::class_<render::RayCaster>(m, "RayCaster", "BVH over the triangles of several meshes; immutable, thread-safe.")
      .def(
          "__init__",
          [](render::RayCaster* self, const std::vector<MeshArrays>& meshes) {
            new (self) render::RayCaster(to_meshes(meshes));
          },
          nb::arg("meshes"), "meshes: list of ((V, 3) float64 [m], (F, 3) int32)")
      .def("cast", &cast_rays, nb::arg("origins"), nb::arg("directions"), nb::arg("max_distance"),
           "origins, directions (N, 3) [m] -> (distance (N,) float64 along the normalised direction, NaN = miss; "
           "mesh (N,) int32, -1 = miss)");
}

}  // namespace closerange::python
