#pragma once
//! Array conversions between numpy and the core's value types, in one place.
#include <nanobind/eigen/dense.h>
#include <nanobind/nanobind.h>
#include <nanobind/ndarray.h>
#include <nanobind/stl/string.h>
#include <nanobind/stl/vector.h>
#include <closerange/core/types.hpp>

#include <cstddef>
#include <initializer_list>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

namespace closerange::python {
namespace nb = nanobind;

//! (4, 4) float64 ndarray <-> isometry.
using Matrix4 = Eigen::Matrix<double, 4, 4, Eigen::RowMajor>;
inline Matrix4 to_matrix(const Isometry3& T) { return T.matrix(); }
inline Isometry3 to_isometry(const Eigen::Matrix4d& M, const char* name) {
  if (!M.allFinite() || (M.row(3) - Eigen::RowVector4d(0, 0, 0, 1)).norm() > 1e-9) {
    throw std::invalid_argument(std::string(name) + ": must be a finite (4, 4) rigid transform");
  }
  Isometry3 T = Isometry3::Identity();
  T.matrix() = M;
  return T;
}

//! The one way an array leaves C++ without a copy: a numpy array of `shape` that owns `values`
//! (moved; freed when the last Python reference goes). Scalar is the numpy dtype, T unless a
//! byte vector is handed out as bool (a VoxelMask).
template <class T, class Scalar = T>
nb::ndarray<nb::numpy, Scalar> to_numpy(std::vector<T>&& values, std::initializer_list<std::size_t> shape) {
  static_assert(sizeof(T) == sizeof(Scalar), "to_numpy: the dtype must have the element's size");
  auto* owned = new std::vector<T>(std::move(values));
  nb::capsule owner(owned, [](void* p) noexcept { delete static_cast<std::vector<T>*>(p); });
  return nb::ndarray<nb::numpy, Scalar>(owned->data(), shape.size(), shape.begin(), owner);
}

//! (N, 3) points: checked shape, any float dtype converted to float64.
inline Points3 to_points(const Eigen::Ref<const Points3>& array) { return array; }

}  // namespace closerange::python
