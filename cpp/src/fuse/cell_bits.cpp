#include <closerange/fuse/cell_bits.hpp>

#include <algorithm>
#include <stdexcept>
#include <string>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

namespace closerange::fuse {
namespace {

//! Bit i set where p[i] != 0, for the 64 bytes at p.
inline uint64_t nonzero_bits(const uint8_t* p) {
#if defined(__SSE2__)
  const __m128i zero = _mm_setzero_si128();
  uint64_t zeros = 0;
  for (int i = 0; i < 4; ++i) {
    const __m128i v = _mm_loadu_si128(reinterpret_cast<const __m128i*>(p + 16 * i));
    zeros |= static_cast<uint64_t>(static_cast<uint16_t>(_mm_movemask_epi8(_mm_cmpeq_epi8(v, zero)))) << (16 * i);
  }
  return ~zeros;
#else
  uint64_t bits = 0;
  for (int i = 0; i < 64; ++i) bits |= static_cast<uint64_t>(p[i] != 0) << i;
  return bits;
#endif
}

//! The members among cells [begin, end) of `mask` ORed into `words`.
void pack_range(const uint8_t* mask, std::size_t size, std::size_t begin, std::size_t end, uint64_t* words) {
  for (std::size_t w = begin >> 6; (w << 6) < end; ++w) {
    const std::size_t first = w << 6;
    uint64_t bits = 0;
    if (first + 64 <= size) {
      bits = nonzero_bits(mask + first);
    } else {
      for (std::size_t k = first; k < size; ++k) bits |= static_cast<uint64_t>(mask[k] != 0) << (k - first);
    }
    // Only the cells of [begin, end) in this word.
    const std::size_t lo = std::max(begin, first) - first, hi = std::min(end, first + 64) - first;
    const uint64_t keep = (hi == 64 ? ~uint64_t{0} : (uint64_t{1} << hi) - 1) & ~((uint64_t{1} << lo) - 1);
    words[w] |= bits & keep;
  }
}

}  // namespace

std::size_t CellBits::count() const {
  std::size_t n = 0;
  for (const uint64_t w : words_) n += popcount(w);
  return n;
}

bool CellBits::none() const {
  return std::all_of(words_.begin(), words_.end(), [](uint64_t w) { return w == 0; });
}

VoxelMask CellBits::bytes() const {
  VoxelMask out(cells_, 0);
  for_each([&](std::size_t k) { out[k] = 1; });
  return out;
}

void CellBits::assign(std::size_t cells) {
  cells_ = cells;
  words_.assign((cells + 63) / 64, 0);
}

void pack_into(const Lattice& lattice, const VoxelMask& mask, const CellWindow& within, CellBits& out) {
  if (mask.size() != lattice.size()) {
    throw std::invalid_argument("pack: the mask has " + std::to_string(mask.size()) + " cells, the lattice " +
                                std::to_string(lattice.size()));
  }
  const CellWindow w = within.intersect(CellWindow::all(lattice));
  if (!within.empty() && (w.lo != within.lo || w.hi != within.hi))
    throw std::invalid_argument("pack: the window is not inside the lattice");
  out.assign(mask.size());
  if (w.empty()) return;
  const Vec3i d = lattice.dims();
  for (int z = w.lo.z(); z < w.hi.z(); ++z) {
    for (int y = w.lo.y(); y < w.hi.y(); ++y) {
      const std::size_t row = (static_cast<std::size_t>(z) * d.y() + y) * d.x();
      pack_range(mask.data(), mask.size(), row + w.lo.x(), row + w.hi.x(), out.words());
    }
  }
}

CellBits pack(const Lattice& lattice, const VoxelMask& mask, const CellWindow& within) {
  CellBits out;
  pack_into(lattice, mask, within, out);
  return out;
}

CellBits pack(const VoxelMask& mask) {
  CellBits out(mask.size());
  pack_range(mask.data(), mask.size(), 0, mask.size(), out.words());
  return out;
}

}  // namespace closerange::fuse
