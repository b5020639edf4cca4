#pragma once
//! A set of lattice cells, one bit per cell (an eighth of a VoxelMask): what a pipeline keeps of each
//! sensor's sets and hands out in every frame (C(t), O(t), M(t), F(t)). Cell k (Lattice::index) is
//! bit k % 64 of word k / 64; bits past the last cell are 0.
#include <closerange/core/lattice.hpp>
#include <closerange/fuse/window.hpp>

#include <bit>
#include <cstddef>
#include <cstdint>
#include <vector>

namespace closerange::fuse {

//! Members of a word: inline bit arithmetic (the baseline x86-64 target has no popcnt instruction, and
//! std::popcount becomes a library call there: restricted() at 0.02 m took 3.0 ms with it, 1.5 ms with this).
inline std::size_t popcount(uint64_t x) {
  x -= (x >> 1) & 0x5555555555555555ULL;
  x = (x & 0x3333333333333333ULL) + ((x >> 2) & 0x3333333333333333ULL);
  x = (x + (x >> 4)) & 0x0F0F0F0F0F0F0F0FULL;
  return static_cast<std::size_t>((x * 0x0101010101010101ULL) >> 56);
}

class CellBits {
 public:
  CellBits() = default;
  //! The empty set on `cells` cells.
  explicit CellBits(std::size_t cells) : cells_(cells), words_((cells + 63) / 64, 0) {}

  std::size_t size() const { return cells_; }  //!< cells (not members)
  bool test(std::size_t k) const { return (words_[k >> 6] >> (k & 63)) & 1; }
  void set(std::size_t k) { words_[k >> 6] |= uint64_t{1} << (k & 63); }
  std::size_t count() const;  //!< members
  bool none() const;          //!< no member
  //! The set as a VoxelMask (0 / 1 per cell).
  VoxelMask bytes() const;
  //! The empty set on `cells` cells, reusing the buffer.
  void assign(std::size_t cells);

  std::size_t word_count() const { return words_.size(); }
  const uint64_t* words() const { return words_.data(); }
  uint64_t* words() { return words_.data(); }

  //! Calls f(k) for every member k, in increasing order.
  template <class F>
  void for_each(F&& f) const {
    for (std::size_t w = 0; w < words_.size(); ++w) {
      for (uint64_t bits = words_[w]; bits != 0; bits &= bits - 1)
        f((w << 6) + static_cast<std::size_t>(std::countr_zero(bits)));
    }
  }

  bool operator==(const CellBits& other) const = default;

 private:
  std::size_t cells_ = 0;
  std::vector<uint64_t> words_;
};

//! The members of `mask` (lattice.size() bytes, nonzero = member) as bits, reading only the rows of
//! `within`: the caller guarantees every member lies there (members outside may or may not be taken).
//! Throws std::invalid_argument when the size differs from the lattice or the window is not inside it.
CellBits pack(const Lattice& lattice, const VoxelMask& mask, const CellWindow& within);
//! The same into `out`, reusing its buffer.
void pack_into(const Lattice& lattice, const VoxelMask& mask, const CellWindow& within, CellBits& out);
//! The members of the whole mask as bits (no window).
CellBits pack(const VoxelMask& mask);

//! The bounding window of the members of `a` ∪ `b` (b may be null) that lie in `within` (a window
//! inside the lattice; sets of lattice.size() cells): CellWindow{} when none. Reads only the words
//! of the window's rows.
CellWindow bits_window(const Lattice& lattice, const CellBits& a, const CellBits* b, const CellWindow& within);

//! The cells k with values[k] < threshold (values: lattice.size() bytes, Lattice::index order) as
//! bits into `out`, in one pass over the values; returns their bounding window (CellWindow{} when
//! none), the same as bounding_window of the mask `values < threshold`. Throws std::invalid_argument
//! when the size differs from the lattice.
CellWindow pack_below_into(const Lattice& lattice, const std::vector<uint8_t>& values, uint8_t threshold,
                           CellBits& out);
//! The same, reading only the rows of `within`: the caller guarantees every such cell lies there
//! (cells outside may or may not be taken). Throws as pack_into.
void pack_below_into(const Lattice& lattice, const std::vector<uint8_t>& values, uint8_t threshold,
                     const CellWindow& within, CellBits& out);

//! The members k of `candidates` with values[k] < threshold into `out`, reading the values only in the words that
//! hold a candidate: C(t) from its sweep's ticks, within the sweep's members (the cells below any threshold are
//! members of the sweep), at a fraction of a pass over the window. Throws std::invalid_argument when the sizes differ.
void pack_below_into(const std::vector<uint8_t>& values, uint8_t threshold, const CellBits& candidates, CellBits& out);

}  // namespace closerange::fuse
