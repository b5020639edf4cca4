#include <closerange/fuse/window.hpp>

#include <cstring>
#include <stdexcept>
#include <string>

namespace closerange::fuse {

CellWindow bounding_window(const Lattice& lattice, const VoxelMask& mask) {
  if (mask.size() != lattice.size()) {
    throw std::invalid_argument("bounding_window: the mask has " + std::to_string(mask.size()) +
                                " cells, the lattice " + std::to_string(lattice.size()));
  }
  const Vec3i d = lattice.dims();
  const auto nx = static_cast<std::size_t>(d.x());
  CellWindow w{d, Vec3i::Zero()};  // empty until a member is seen
  const uint8_t* m = mask.data();
  for (int z = 0; z < d.z(); ++z) {
    for (int y = 0; y < d.y(); ++y) {
      const uint8_t* row = m + (static_cast<std::size_t>(z) * d.y() + y) * nx;
      // Whole words first: most rows of a frame's sets are empty.
      uint64_t any = 0;
      std::size_t x = 0;
      for (; x + 8 <= nx; x += 8) {
        uint64_t word;
        std::memcpy(&word, row + x, 8);
        any |= word;
      }
      for (; x < nx; ++x) any |= row[x];
      if (any == 0) continue;
      int first = 0, last = d.x() - 1;
      while (row[first] == 0) ++first;
      while (row[last] == 0) --last;
      w.lo = w.lo.cwiseMin(Vec3i(first, y, z));
      w.hi = w.hi.cwiseMax(Vec3i(last + 1, y + 1, z + 1));
    }
  }
  if (w.empty()) return CellWindow{};
  return w;
}

}  // namespace closerange::fuse
