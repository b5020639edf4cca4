#include <closerange/core/lattice.hpp>

#include <algorithm>
#include <cmath>
#include <numeric>
#include <sstream>
#include <stdexcept>

namespace closerange {

Lattice::Lattice(double resolution, const Box& bounds) : resolution_(resolution), inv_resolution_(1.0 / resolution) {
  if (!(resolution > 0.0) || !std::isfinite(resolution)) {
    std::ostringstream msg;
    msg << "resolution: must be positive (got " << resolution << ")";
    throw std::invalid_argument(msg.str());
  }
  for (int a = 0; a < 3; ++a) {
    if (!std::isfinite(bounds.min[a]) || !std::isfinite(bounds.max[a]) || !(bounds.min[a] < bounds.max[a])) {
      std::ostringstream msg;
      msg << "bounds: min must be less than max on every axis (axis " << "xyz"[a] << ": " << bounds.min[a]
          << " >= " << bounds.max[a] << ")";
      throw std::invalid_argument(msg.str());
    }
  }
  const Vec3i lo = cell_of(bounds.min);
  Vec3i hi = cell_of(bounds.max);
  for (int a = 0; a < 3; ++a) {
    // Widen outward to whole cells: a max exactly on a cell border ends the previous cell.
    if (hi[a] * resolution_ >= bounds.max[a] && hi[a] > lo[a]) hi[a] -= 1;
    if (lo[a] < -kKeyOffset || hi[a] > kKeyOffset - 1) {
      std::ostringstream msg;
      msg << "bounds: outside OctoMap's key range of +-" << kKeyOffset << " cells of " << resolution
          << " m on axis " << "xyz"[a];
      throw std::invalid_argument(msg.str());
    }
  }
  min_cell_ = lo;
  dims_ = hi - lo + Vec3i::Ones();
  const std::size_t cells = size();  // each axis <= 65536 cells: the product fits in 64 bits
  if (cells > kMaxCells) {
    std::ostringstream msg;
    msg << "bounds: " << dims_.x() << " x " << dims_.y() << " x " << dims_.z() << " = " << cells << " cells of "
        << resolution << " m, more than the " << kMaxCells << " a lattice may have";
    throw std::invalid_argument(msg.str());
  }
}

Box Lattice::bounds() const {
  return Box{min_cell_.cast<double>() * resolution_, (min_cell_ + dims_).cast<double>() * resolution_};
}

Vec3i Lattice::cell_of(const Vec3& p) const {
  return Vec3i(static_cast<int>(std::floor(inv_resolution_ * p.x())), static_cast<int>(std::floor(inv_resolution_ * p.y())),
               static_cast<int>(std::floor(inv_resolution_ * p.z())));
}

Vec3i Lattice::cell(std::size_t index) const {
  const std::size_t nx = dims_.x(), ny = dims_.y();
  const int x = static_cast<int>(index % nx);
  const int y = static_cast<int>((index / nx) % ny);
  const int z = static_cast<int>(index / (nx * ny));
  return min_cell_ + Vec3i(x, y, z);
}

Box Lattice::cell_box(const Vec3i& cell) const {
  const Vec3 lo = cell.cast<double>() * resolution_;
  return Box{lo, lo + Vec3::Constant(resolution_)};
}

std::size_t count(const VoxelMask& mask) {
  return static_cast<std::size_t>(std::count_if(mask.begin(), mask.end(), [](uint8_t m) { return m != 0; }));
}

}  // namespace closerange
