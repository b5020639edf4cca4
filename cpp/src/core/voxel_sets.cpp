#include <closerange/core/voxel_sets.hpp>

#include <stdexcept>
#include <string>

namespace closerange {

Points3 centres(const Lattice& lattice, const VoxelMask& mask) {
  if (mask.size() != lattice.size()) {
    throw std::invalid_argument("centres: the mask has " + std::to_string(mask.size()) + " cells, the lattice " +
                                std::to_string(lattice.size()));
  }
  Points3 out(static_cast<Eigen::Index>(count(mask)), 3);
  Eigen::Index row = 0;
  for (std::size_t i = 0; i < mask.size(); ++i) {
    if (mask[i]) out.row(row++) = lattice.centre(lattice.cell(i)).transpose();
  }
  return out;
}

VoxelMask difference(const VoxelMask& a, const VoxelMask& b) {
  if (a.size() != b.size()) {
    throw std::invalid_argument("difference: masks of " + std::to_string(a.size()) + " and " +
                                std::to_string(b.size()) + " cells");
  }
  VoxelMask out(a.size());
  for (std::size_t i = 0; i < a.size(); ++i) out[i] = static_cast<uint8_t>(a[i] != 0 && b[i] == 0);
  return out;
}

}  // namespace closerange
