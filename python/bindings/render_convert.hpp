#pragma once
//! Array conversions of the render, sensor and filter bindings: meshes in, numpy arrays out.
#include <nanobind/nanobind.h>
#include <nanobind/ndarray.h>
#include <closerange/core/types.hpp>

#include <cstddef>
#include <stdexcept>
#include <string>
#include <tuple>
#include <utility>
#include <vector>

#include "convert.hpp"

namespace closerange::python {

//! One mesh as Python passes it: ((V, 3) float64 vertices [m], (F, 3) int32 faces).
using MeshArrays = std::tuple<Points3, Faces>;

inline std::vector<TriangleMesh> to_meshes(const std::vector<MeshArrays>& arrays) {
  std::vector<TriangleMesh> meshes;
  meshes.reserve(arrays.size());
  for (const auto& [vertices, faces] : arrays) meshes.push_back(TriangleMesh{vertices, faces});
  return meshes;
}

}  // namespace closerange::python
