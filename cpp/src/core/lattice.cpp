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
      msg << "bounds: min must be less than max on every axis (axis "
          << "xyz"[a] << ": " << bounds.min[a] << " >= " << bounds.max[a] << ")";
      throw std::invalid_argument(msg.str());
    }
  }
  const auto [first, last] = cell_range(resolution, bounds);
  for (int a = 0; a < 3; ++a) {
    if (first[a] < -kKeyOffset || last[a] > kKeyOffset - 1) {
      std::ostringstream msg;
      msg << "bounds: outside OctoMap's key range of +-" << kKeyOffset << " cells of " << resolution << " m on axis "
          << "xyz"[a];
      throw std::invalid_argument(msg.str());
    }
  }
  min_cell_ = first.cast<int>();
  dims_ = last.cast<int>() - min_cell_ + Vec3i::Ones();
  const std::size_t cells = size();  // each axis <= 65536 cells: the product fits in 64 bits
  if (cells > kMaxCells) {
    std::ostringstream msg;
    msg << "bounds: " << dims_.x() << " x " << dims_.y() << " x " << dims_.z() << " = " << cells << " cells of "
        << resolution << " m, more than the " << kMaxCells << " a lattice may have";
    throw std::invalid_argument(msg.str());
  }
}

std::pair<Vec3, Vec3> Lattice::cell_range(double resolution, const Box& bounds) {
  const double inv_resolution = 1.0 / resolution;  // OctoMap's arithmetic, as cell_of
  Vec3 first, last;
  for (int a = 0; a < 3; ++a) {
    first[a] = std::floor(inv_resolution * bounds.min[a]);
    last[a] = std::floor(inv_resolution * bounds.max[a]);
    // Widen outward to whole cells: a max exactly on a cell border ends the previous cell.
    if (last[a] * resolution >= bounds.max[a] && last[a] > first[a]) last[a] -= 1;
  }
  return {first, last};
}

Box Lattice::bounds() const {
  return Box{min_cell_.cast<double>() * resolution_, (min_cell_ + dims_).cast<double>() * resolution_};
}

Vec3i Lattice::cell_of(const Vec3& p) const {
  return Vec3i(static_cast<int>(std::floor(inv_resolution_ * p.x())),
               static_cast<int>(std::floor(inv_resolution_ * p.y())),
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
