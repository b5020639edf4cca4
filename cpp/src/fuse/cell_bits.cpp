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

//! Bit i set where p[i] < threshold, for the 64 bytes at p.
inline uint64_t below_bits(const uint8_t* p, uint8_t threshold) {
#if defined(__SSE2__)
  // Unsigned a < b as signed (a ^ 0x80) < (b ^ 0x80).
  const __m128i flip = _mm_set1_epi8(static_cast<char>(0x80));
  const __m128i t = _mm_set1_epi8(static_cast<char>(threshold ^ 0x80));
  uint64_t bits = 0;
  for (int i = 0; i < 4; ++i) {
    const __m128i v = _mm_xor_si128(_mm_loadu_si128(reinterpret_cast<const __m128i*>(p + 16 * i)), flip);
    bits |= static_cast<uint64_t>(static_cast<uint16_t>(_mm_movemask_epi8(_mm_cmplt_epi8(v, t)))) << (16 * i);
  }
  return bits;
#else
  uint64_t bits = 0;
  for (int i = 0; i < 64; ++i) bits |= static_cast<uint64_t>(p[i] < threshold) << i;
  return bits;
#endif
}

//! The cells of [begin, end) (begin < end) in word w.
inline uint64_t range_keep(std::size_t w, std::size_t begin, std::size_t end) {
  const std::size_t first = w << 6;
  const std::size_t lo = std::max(begin, first) - first, hi = std::min(end, first + 64) - first;
  return (hi == 64 ? ~uint64_t{0} : (uint64_t{1} << hi) - 1) & ~((uint64_t{1} << lo) - 1);
}

//! The members among cells [begin, end) ORed into `words`: bits64(p) gives the 64 cells at p,
//! one(k) a single cell (the lattice's last partial word).
template <class Bits64, class One>
void pack_range_by(std::size_t size, std::size_t begin, std::size_t end, uint64_t* words, Bits64&& bits64, One&& one) {
  for (std::size_t w = begin >> 6; (w << 6) < end; ++w) {
    const std::size_t first = w << 6;
    uint64_t bits = 0;
    if (first + 64 <= size) {
      bits = bits64(first);
    } else {
      for (std::size_t k = first; k < size; ++k) bits |= static_cast<uint64_t>(one(k)) << (k - first);
    }
    words[w] |= bits & range_keep(w, begin, end);  // only the cells of [begin, end) in this word
  }
}

//! The members among cells [begin, end) of `mask` ORed into `words`.
void pack_range(const uint8_t* mask, std::size_t size, std::size_t begin, std::size_t end, uint64_t* words) {
  pack_range_by(
      size, begin, end, words, [&](std::size_t k) { return nonzero_bits(mask + k); },
      [&](std::size_t k) { return mask[k] != 0; });
}

//! The cells among [begin, end) with values below `threshold` ORed into `words`.
void pack_below_range(const uint8_t* values, std::size_t size, std::size_t begin, std::size_t end, uint8_t threshold,
                      uint64_t* words) {
  pack_range_by(
      size, begin, end, words, [&](std::size_t k) { return below_bits(values + k, threshold); },
      [&](std::size_t k) { return values[k] < threshold; });
}

void check_size(const Lattice& lattice, std::size_t size, const char* what) {
  if (size != lattice.size()) {
    throw std::invalid_argument(std::string(what) + ": the mask has " + std::to_string(size) + " cells, the lattice " +
                                std::to_string(lattice.size()));
  }
}

CellWindow checked_window(const Lattice& lattice, const CellWindow& within) {
  const CellWindow w = within.intersect(CellWindow::all(lattice));
  if (!within.empty() && (w.lo != within.lo || w.hi != within.hi))
    throw std::invalid_argument("pack: the window is not inside the lattice");
  return w;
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

CellWindow bits_window(const Lattice& lattice, const CellBits& a, const CellBits* b, const CellWindow& within) {
  check_size(lattice, a.size(), "bits_window");
  if (b != nullptr) check_size(lattice, b->size(), "bits_window");
  const CellWindow win = checked_window(lattice, within);
  if (win.empty()) return CellWindow{};
  const Vec3i d = lattice.dims();
  const auto nx = static_cast<std::size_t>(d.x());
  CellWindow box{d, Vec3i::Zero()};  // empty until a member is seen
  const uint64_t* wa = a.words();
  const uint64_t* wb = b != nullptr ? b->words() : nullptr;
  for (int z = win.lo.z(); z < win.hi.z(); ++z) {
    for (int y = win.lo.y(); y < win.hi.y(); ++y) {
      const std::size_t row = (static_cast<std::size_t>(z) * d.y() + y) * nx;
      const std::size_t begin = row + static_cast<std::size_t>(win.lo.x()),
                        end = row + static_cast<std::size_t>(win.hi.x());
      std::size_t first = end, last = begin;
      for (std::size_t w = begin >> 6; (w << 6) < end; ++w) {
        const uint64_t bits = (wa[w] | (wb != nullptr ? wb[w] : 0)) & range_keep(w, begin, end);
        if (bits == 0) continue;
        if (first == end) first = (w << 6) + static_cast<std::size_t>(std::countr_zero(bits));
        last = (w << 6) + 63 - static_cast<std::size_t>(std::countl_zero(bits));
      }
      if (first == end) continue;
      box.lo = box.lo.cwiseMin(Vec3i(static_cast<int>(first - row), y, z));
      box.hi = box.hi.cwiseMax(Vec3i(static_cast<int>(last - row) + 1, y + 1, z + 1));
    }
  }
  if (box.empty()) return CellWindow{};
  return box;
}

CellWindow pack_below_into(const Lattice& lattice, const std::vector<uint8_t>& values, uint8_t threshold,
                           CellBits& out) {
  check_size(lattice, values.size(), "pack_below");
  out.assign(values.size());
  pack_below_range(values.data(), values.size(), 0, values.size(), threshold, out.words());
  // The window from the bits, row by row (a 64th of the bytes read).
  return bits_window(lattice, out, nullptr, CellWindow::all(lattice));
}

void pack_below_into(const Lattice& lattice, const std::vector<uint8_t>& values, uint8_t threshold,
                     const CellWindow& within, CellBits& out) {
  check_size(lattice, values.size(), "pack_below");
  const CellWindow w = checked_window(lattice, within);
  out.assign(values.size());
  if (w.empty()) return;
  const Vec3i d = lattice.dims();
  for (int z = w.lo.z(); z < w.hi.z(); ++z) {
    for (int y = w.lo.y(); y < w.hi.y(); ++y) {
      const std::size_t row = (static_cast<std::size_t>(z) * d.y() + y) * d.x();
      pack_below_range(values.data(), values.size(), row + w.lo.x(), row + w.hi.x(), threshold, out.words());
    }
  }
}

void pack_below_into(const std::vector<uint8_t>& values, uint8_t threshold, const CellBits& candidates, CellBits& out) {
  const std::size_t n = values.size();
  if (candidates.size() != n) {
    throw std::invalid_argument("pack_below: the candidates have " + std::to_string(candidates.size()) +
                                " cells, the values " + std::to_string(n));
  }
  out.assign(n);
  const uint64_t* cand = candidates.words();
  uint64_t* words = out.words();
  for (std::size_t w = 0; w < candidates.word_count(); ++w) {
    const uint64_t c = cand[w];
    if (c == 0) continue;  // no candidate: the values there are not read
    const std::size_t first = w << 6;
    if (first + 64 <= n) {
      words[w] = below_bits(values.data() + first, threshold) & c;
    } else {
      uint64_t bits = 0;  // the lattice's last, partial word
      for (std::size_t k = first; k < n; ++k) bits |= static_cast<uint64_t>(values[k] < threshold) << (k - first);
      words[w] = bits & c;
    }
  }
}

CellBits pack(const VoxelMask& mask) {
  CellBits out(mask.size());
  pack_range(mask.data(), mask.size(), 0, mask.size(), out.words());
  return out;
}

}  // namespace closerange::fuse
