#include <closerange/map/obstacle_octree.hpp>

#include <algorithm>
#include <array>
#include <bit>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <vector>

namespace closerange::map {
namespace {

constexpr int kTreeDepth = 16;
constexpr uint8_t kUnknown = 0, kFree = 1, kOccupied = 2, kMixed = 3;  // node codes of the pyramid

void check_cells(const Lattice& lattice, const OctreeCells& cells) {
  if (cells.occupied == nullptr) throw std::invalid_argument("octree: the occupied set is required");
  if (cells.occupied->size() != lattice.size()) {
    throw std::invalid_argument("octree: occupied set has " + std::to_string(cells.occupied->size()) +
                                " cells, the lattice " + std::to_string(lattice.size()));
  }
  if (cells.free != nullptr && cells.free->size() != lattice.size()) {
    throw std::invalid_argument("octree: free set has " + std::to_string(cells.free->size()) + " cells, the lattice " +
                                std::to_string(lattice.size()));
  }
  if (cells.within != nullptr && !cells.within->empty()) {
    const fuse::CellWindow clipped = cells.within->intersect(fuse::CellWindow::all(lattice));
    if (clipped.lo != cells.within->lo || clipped.hi != cells.within->hi)
      throw std::invalid_argument("octree: the window is not inside the lattice");
  }
}

//! One level of the code pyramid: blocks of 2^level cells, indexed in key space (key >> level).
struct Level {
  Vec3i lo;    // first block (key >> level) per axis
  Vec3i dims;  // blocks per axis
  std::vector<uint8_t> code;
  std::size_t index(const Vec3i& b) const {
    const Vec3i rel = b - lo;
    return (static_cast<std::size_t>(rel.z()) * dims.y() + rel.y()) * dims.x() + rel.x();
  }
  bool contains(const Vec3i& b) const {
    const Vec3i rel = b - lo;
    return (rel.array() >= 0).all() && (rel.array() < dims.array()).all();
  }
};

//! Byte i of kSpread[b] is bit i of b (0 or 1).
constexpr std::array<uint64_t, 256> kSpread = [] {
  std::array<uint64_t, 256> table{};
  for (unsigned b = 0; b < 256; ++b)
    for (unsigned i = 0; i < 8; ++i) table[b] |= static_cast<uint64_t>((b >> i) & 1) << (8 * i);
  return table;
}();

//! Level-0 codes straight from the masks or bit sets (never materialised as a whole level).
struct CellCodes {
  const Lattice* lattice = nullptr;
  const uint8_t* occupied = nullptr;        // byte masks, or
  const uint8_t* free = nullptr;            // may be null
  const uint64_t* occupied_bits = nullptr;  // bit sets (CellBits words)
  const uint64_t* free_bits = nullptr;      // may be null
  std::size_t words = 0;                    // words of each bit set
  fuse::CellWindow within;                  // every member lies here (the whole lattice when not told otherwise)

  static bool bit(const uint64_t* words, std::size_t k) { return (words[k >> 6] >> (k & 63)) & 1; }
  //! The 64 cells from k on of a bit set (cell k in bit 0; cells past the last word 0).
  uint64_t bits_at(const uint64_t* bits, std::size_t k) const {
    const std::size_t w = k >> 6, shift = k & 63;
    uint64_t out = bits[w] >> shift;
    if (shift != 0 && w + 1 < words) out |= bits[w + 1] << (64 - shift);
    return out;
  }
  //! The 64 cells from cell k on (k may be negative or run past the end: those cells are 0).
  uint64_t bits_from(const uint64_t* bits, std::ptrdiff_t k) const {
    auto word = [&](std::ptrdiff_t w) { return w >= 0 && w < static_cast<std::ptrdiff_t>(words) ? bits[w] : 0; };
    const std::ptrdiff_t w = k >> 6;  // floor, also for k < 0
    const unsigned shift = static_cast<unsigned>(k & 63);
    uint64_t out = word(w) >> shift;
    if (shift != 0) out |= word(w + 1) << (64 - shift);
    return out;
  }
  uint8_t at(std::size_t k) const {
    if (occupied_bits != nullptr) {
      return bit(occupied_bits, k) ? kOccupied : ((free_bits != nullptr && bit(free_bits, k)) ? kFree : kUnknown);
    }
    return occupied[k] != 0 ? kOccupied : ((free != nullptr && free[k] != 0) ? kFree : kUnknown);
  }
  //! Whether cells [begin, end) of a bit set hold no member.
  static bool bits_empty(const uint64_t* words, std::size_t begin, std::size_t end) {
    if (begin >= end) return true;
    const std::size_t first = begin >> 6, last = (end - 1) >> 6;
    for (std::size_t w = first; w <= last; ++w) {
      uint64_t word = words[w];
      if (w == first) word &= ~uint64_t{0} << (begin & 63);
      if (w == last && (end & 63) != 0) word &= (uint64_t{1} << (end & 63)) - 1;
      if (word != 0) return false;
    }
    return true;
  }
  //! True when the key rows y, y + 1 of layers z, z + 1 hold no occupied or free cell (rows outside the
  //! lattice, or outside `within`, count as empty). An OR over the bytes (words) of the window's part of
  //! the rows: faster than the codes, and most rows are empty.
  bool rows_empty(int key_y, int key_z) const {
    for (int dz = 0; dz < 2; ++dz)
      for (int dy = 0; dy < 2; ++dy) {
        const Vec3i cell(lattice->min_cell().x(), key_y + dy - Lattice::kKeyOffset, key_z + dz - Lattice::kKeyOffset);
        const Vec3i rel = cell - lattice->min_cell();
        if (rel.y() < within.lo.y() || rel.y() >= within.hi.y() || rel.z() < within.lo.z() || rel.z() >= within.hi.z())
          continue;
        const std::size_t begin = lattice->index(cell);
        if (occupied_bits != nullptr) {
          for (const uint64_t* bits : {occupied_bits, free_bits}) {
            if (bits != nullptr && !bits_empty(bits, begin + within.lo.x(), begin + within.hi.x())) return false;
          }
          continue;
        }
        for (const uint8_t* mask : {occupied, free}) {
          if (mask == nullptr) continue;
          uint8_t any = 0;
          for (int x = within.lo.x(); x < within.hi.x(); ++x) any |= mask[begin + x];
          if (any != 0) return false;
        }
      }
    return true;
  }
  //! Codes of the lattice row (y, z) (cell indices) into out[0, nx) from byte masks; from bit sets
  //! the window's columns alone into out[0, within width) (the pyramid's extent is the window).
  void row(int y, int z, uint8_t* out) const {
    const std::size_t begin = lattice->index(Vec3i(lattice->min_cell().x(), y, z));
    const int nx = lattice->dims().x();
    if (occupied_bits != nullptr) {
      // Outside the window's columns nothing is a member: only its columns are decoded, 8 cells at once
      // (byte i of kSpread[b] is bit i of b: per byte 2 occupied, else 1 free, else 0 unknown).
      const int x0 = within.lo.x();  // out[0] is the window's first column
      for (int x = within.lo.x(); x < within.hi.x(); x += 64) {
        const std::size_t k = begin + static_cast<std::size_t>(x);
        const int len = std::min(64, within.hi.x() - x);
        const uint64_t o = bits_at(occupied_bits, k), f = free_bits != nullptr ? bits_at(free_bits, k) : 0;
        for (int b = 0; b < len; b += 8) {
          const uint64_t oc = kSpread[(o >> b) & 0xff], fr = kSpread[(f >> b) & 0xff];
          const uint64_t code = (oc << 1) | (fr & ~oc);
          if constexpr (std::endian::native == std::endian::little) {
            std::memcpy(out + (x - x0) + b, &code, static_cast<std::size_t>(std::min(8, len - b)));
          } else {
            for (int i = 0; i < std::min(8, len - b); ++i) out[x - x0 + b + i] = static_cast<uint8_t>(code >> (8 * i));
          }
        }
      }
      return;
    }
    const uint8_t* o = occupied + begin;
    if (free != nullptr) {
      const uint8_t* f = free + begin;
      // Branch-free (vectorised): occupied 2, else free 1, else unknown 0.
      for (int x = 0; x < nx; ++x) {
        const uint8_t oc = o[x] != 0, fr = f[x] != 0;
        out[x] = static_cast<uint8_t>(2 * oc + (fr & (oc ^ 1)));
      }
    } else {
      for (int x = 0; x < nx; ++x) out[x] = static_cast<uint8_t>(2 * (o[x] != 0));
    }
  }
};

//! Bit 2i of x to bit i (the odd bits dropped): 32 parents from the bits of their 64 children.
constexpr uint64_t even_bits(uint64_t x) {
  x &= 0x5555555555555555ULL;
  x = (x | (x >> 1)) & 0x3333333333333333ULL;
  x = (x | (x >> 2)) & 0x0F0F0F0F0F0F0F0FULL;
  x = (x | (x >> 4)) & 0x00FF00FF00FF00FFULL;
  x = (x | (x >> 8)) & 0x0000FFFF0000FFFFULL;
  return (x | (x >> 16)) & 0x00000000FFFFFFFFULL;
}

//! Level 1 straight from bit sets, 32 parents per step: a parent is occupied when its eight children
//! are, free when all are free (not occupied), unknown when none is a member, else mixed; children
//! outside the window (its columns, rows and layers: `cells.within`) are unknown. The same codes as
//! the fold of build_pyramid over the decoded rows (ObstacleOctree.BitSetsGiveTheTreeOfTheMasks).
[[gnu::noinline]] void level_one_from_bits(const Lattice& lattice, const CellCodes& cells, const Level& child,
                                           Level& level) {
  const Vec3i child_hi = child.lo + child.dims - Vec3i::Ones();
  const Vec3i hi = level.lo + level.dims - Vec3i::Ones();
  const Vec3i min_key = lattice.min_cell().array() + Lattice::kKeyOffset;  // key of lattice cell (0, 0, 0)
  const Vec3i d = lattice.dims();
  for (int pz = level.lo.z(); pz <= hi.z(); ++pz) {
    for (int py = level.lo.y(); py <= hi.y(); ++py) {
      // The four child rows: their first cell's index, or none outside the window (unknown).
      std::array<std::ptrdiff_t, 4> row{};
      std::array<bool, 4> in{};
      bool any_row = false;
      for (int r = 0; r < 4; ++r) {
        const int ky = 2 * py + (r & 1), kz = 2 * pz + (r >> 1);
        in[r] = ky >= child.lo.y() && ky <= child_hi.y() && kz >= child.lo.z() && kz <= child_hi.z();
        if (!in[r]) continue;
        any_row = true;
        row[r] = (static_cast<std::ptrdiff_t>(kz - min_key.z()) * d.y() + (ky - min_key.y())) * d.x() - min_key.x();
      }
      if (!any_row) continue;
      uint8_t* prow = level.code.data() + level.index(Vec3i(level.lo.x(), py, pz));
      for (int px = level.lo.x(); px <= hi.x(); px += 32) {
        const int kx = 2 * px;  // the key of the first child column
        // Children in the window's columns [child.lo.x, child_hi.x]: bit j is child column kx + j.
        const int keep_lo = std::max(0, child.lo.x() - kx), keep_hi = std::min(63, child_hi.x() - kx);
        const uint64_t keep = (~uint64_t{0} << keep_lo) & (~uint64_t{0} >> (63 - keep_hi));
        uint64_t all_occupied = ~uint64_t{0}, all_free = ~uint64_t{0}, any = 0;
        for (int r = 0; r < 4; ++r) {
          uint64_t o = 0, f = 0;
          if (in[r]) {
            o = cells.bits_from(cells.occupied_bits, row[r] + kx) & keep;
            if (cells.free_bits != nullptr) f = cells.bits_from(cells.free_bits, row[r] + kx) & keep & ~o;
          }
          all_occupied &= o;
          all_free &= f;
          any |= o | f;
        }
        if (any == 0) continue;  // unknown parents: the level's codes start at 0
        const uint64_t occupied = even_bits(all_occupied & (all_occupied >> 1));
        const uint64_t free = even_bits(all_free & (all_free >> 1));
        const uint64_t mixed = even_bits(any | (any >> 1)) & ~occupied & ~free;
        const int n = std::min(32, hi.x() - px + 1);
        for (int b = 0; b < n; b += 8) {
          const uint64_t code = (kSpread[(occupied >> b) & 0xff] << 1) | kSpread[(free >> b) & 0xff] |
                                (kSpread[(mixed >> b) & 0xff] * kMixed);
          const int len = std::min(8, n - b);
          uint8_t* out = prow + (px - level.lo.x()) + b;
          if constexpr (std::endian::native == std::endian::little) {
            std::memcpy(out, &code, static_cast<std::size_t>(len));
          } else {
            for (int i = 0; i < len; ++i) out[i] = static_cast<uint8_t>(code >> (8 * i));
          }
        }
      }
    }
  }
}

// (not inlined, nor level_one_from_bits: each shows apart in a profile)
[[gnu::noinline]] std::vector<Level> build_pyramid(const Lattice& lattice, const CellCodes& cells) {
  std::vector<Level> levels(kTreeDepth + 1);
  const Vec3i key_lo = lattice.min_cell().array() + Lattice::kKeyOffset;
  Level& base = levels[0];  // extent only: its codes come from `cells`
  if (cells.occupied_bits != nullptr) {
    // Bit sets: the extent is the window (every member lies there; the caller made it non-empty), so
    // no level is built or zeroed over the rest of the lattice. Blocks outside are unknown either way.
    base.lo = key_lo + cells.within.lo;
    base.dims = cells.within.hi - cells.within.lo;
  } else {
    base.lo = key_lo;
    base.dims = lattice.dims();
  }
  // Each level from the one below: a parent is its children's common code when all eight agree
  // (all unknown, all free, all occupied), else mixed. Children outside the level below are
  // unknown (a zero row stands in for a missing row). Branch-free over the interior of each row.
  for (int l = 1; l <= kTreeDepth; ++l) {
    const Level& child = levels[l - 1];
    Level& level = levels[l];
    level.lo = Vec3i(child.lo.x() >> 1, child.lo.y() >> 1, child.lo.z() >> 1);
    const Vec3i child_hi = child.lo + child.dims - Vec3i::Ones();
    const Vec3i hi(child_hi.x() >> 1, child_hi.y() >> 1, child_hi.z() >> 1);
    level.dims = hi - level.lo + Vec3i::Ones();
    level.code.resize(static_cast<std::size_t>(level.dims.prod()));
    if (l == 1 && cells.occupied_bits != nullptr) {
      level_one_from_bits(lattice, cells, child, level);
      continue;
    }
    const int cnx = child.dims.x();
    const std::vector<uint8_t> zero_row(static_cast<std::size_t>(cnx), kUnknown);
    std::vector<uint8_t> scratch(l == 1 ? 4 * static_cast<std::size_t>(cnx) : 0);
    auto child_row = [&](int y, int z, int slot) -> const uint8_t* {
      if (y < child.lo.y() || y > child_hi.y() || z < child.lo.z() || z > child_hi.z()) return zero_row.data();
      if (l > 1) return child.code.data() + child.index(Vec3i(child.lo.x(), y, z));
      uint8_t* out = scratch.data() + static_cast<std::size_t>(slot) * cnx;
      cells.row(y - Lattice::kKeyOffset, z - Lattice::kKeyOffset, out);
      return out;
    };
    // Parents whose two x children both exist: px in [x_begin, x_end].
    const int x_begin = (child.lo.x() + 1) >> 1, x_end = ((child_hi.x() + 1) >> 1) - 1;
    uint8_t* out = level.code.data();
    for (int pz = level.lo.z(); pz <= hi.z(); ++pz) {
      for (int py = level.lo.y(); py <= hi.y(); ++py) {
        if (l == 1 && cells.rows_empty(2 * py, 2 * pz)) continue;  // four empty cell rows: unknown parents (0)
        const uint8_t* rows[4] = {child_row(2 * py, 2 * pz, 0), child_row(2 * py + 1, 2 * pz, 1),
                                  child_row(2 * py, 2 * pz + 1, 2), child_row(2 * py + 1, 2 * pz + 1, 3)};
        auto at = [&](int r, int cx) -> uint8_t {
          return (cx < child.lo.x() || cx > child_hi.x()) ? kUnknown : rows[r][cx - child.lo.x()];
        };
        auto fold_edge = [&](int px) {
          const uint8_t c0 = at(0, 2 * px);
          bool same = true;
          for (int r = 0; r < 4; ++r) same = same && at(r, 2 * px) == c0 && at(r, 2 * px + 1) == c0;
          return same ? c0 : kMixed;
        };
        uint8_t* prow = out + level.index(Vec3i(level.lo.x(), py, pz)) - level.lo.x();
        const uint8_t* r0 = rows[0] - child.lo.x();
        const uint8_t* r1 = rows[1] - child.lo.x();
        const uint8_t* r2 = rows[2] - child.lo.x();
        const uint8_t* r3 = rows[3] - child.lo.x();
        for (int px = x_begin; px <= x_end; ++px) {
          const int cx = 2 * px;
          const uint8_t c0 = r0[cx];
          const bool same = (r0[cx + 1] == c0) & (r1[cx] == c0) & (r1[cx + 1] == c0) & (r2[cx] == c0) &
                            (r2[cx + 1] == c0) & (r3[cx] == c0) & (r3[cx + 1] == c0);
          prow[px] = same ? c0 : kMixed;
        }
        for (const int px : {level.lo.x(), hi.x()}) {
          if (px < x_begin || px > x_end) prow[px] = fold_edge(px);  // at most the two end parents
        }
      }
    }
  }
  return levels;
}

//! The pruned tree's nodes written straight from the pyramid in OctoMap's binary node format
//! (OccupancyOcTreeBase::writeBinaryNode): per inner node two bytes, children 0–3 then 4–7, two
//! bits per child at bits 2i (low) and 2i + 1 (high): 00 unknown, 10 free leaf (low bit), 01
//! occupied leaf (high bit), 11 has children; then, depth first in child order, the nodes of the
//! children that have children. No tree node is allocated.
class NodeWriter {
 public:
  NodeWriter(const std::vector<Level>& levels, const CellCodes& cells, std::string& out)
      : levels_(levels), cells_(cells), out_(out) {}
  std::size_t nodes = 0, leaves = 0;

  void write_root() {
    const uint8_t code = levels_[kTreeDepth].code.at(0);
    if (code == kUnknown) return;
    ++nodes;
    if (code != kMixed) {
      ++leaves;
      out_.append(2, '\0');  // a root leaf: no children (a lattice of the whole key space)
      return;
    }
    write_node(kTreeDepth, Vec3i::Zero());
  }

 private:
  void write_node(int level, const Vec3i& block) {
    const Level& below = levels_[level - 1];
    std::array<uint8_t, 8> codes{};
    const Vec3i first = 2 * block;
    const Vec3i rel = first - below.lo;
    if ((rel.array() >= 0).all() && (rel.array() + 1 < below.dims.array()).all()) {
      // All eight children inside the level below (most nodes): read at strides from the first child.
      if (level == 1) {
        const Vec3i d = cells_.lattice->dims();
        const std::size_t k = cells_.lattice->index(first.array() - Lattice::kKeyOffset);
        const std::size_t sy = static_cast<std::size_t>(d.x()), sz = sy * static_cast<std::size_t>(d.y());
        for (unsigned c = 0; c < 8; ++c) codes[c] = cells_.at(k + (c & 1) + ((c >> 1) & 1) * sy + (c >> 2) * sz);
      } else {
        const std::size_t i = below.index(first);
        const std::size_t sy = static_cast<std::size_t>(below.dims.x()),
                          sz = sy * static_cast<std::size_t>(below.dims.y());
        for (unsigned c = 0; c < 8; ++c) codes[c] = below.code[i + (c & 1) + ((c >> 1) & 1) * sy + (c >> 2) * sz];
      }
    } else {
      for (unsigned c = 0; c < 8; ++c) {
        const Vec3i cb = first + Vec3i(c & 1, (c >> 1) & 1, (c >> 2) & 1);
        if (!below.contains(cb)) continue;  // outside the level below: unknown
        codes[c] = level == 1 ? cells_.at(cells_.lattice->index(cb.array() - Lattice::kKeyOffset))
                              : below.code[below.index(cb)];
      }
    }
    uint8_t bytes[2] = {0, 0};
    for (unsigned c = 0; c < 8; ++c) {
      const uint8_t code = codes[c];
      if (code == kUnknown) continue;
      ++nodes;
      leaves += code != kMixed;
      const unsigned bits = code == kMixed ? 3u : code == kOccupied ? 2u : 1u;
      bytes[c / 4] = static_cast<uint8_t>(bytes[c / 4] | (bits << (2 * (c % 4))));
    }
    out_.push_back(static_cast<char>(bytes[0]));
    out_.push_back(static_cast<char>(bytes[1]));
    for (unsigned c = 0; c < 8; ++c) {
      if (codes[c] == kMixed) write_node(level - 1, first + Vec3i(c & 1, (c >> 1) & 1, (c >> 2) & 1));
    }
  }

  const std::vector<Level>& levels_;
  const CellCodes& cells_;
  std::string& out_;
};

//! An OcTree read from node data (OctoMap's own reader), with the root's value set as OctoMap's
//! updateInnerOccupancy sets it (the reader leaves the root at the occupied clamp).
class ReadOcTree : public octomap::OcTree {
 public:
  ReadOcTree(double leaf_size, const std::string& node_data, bool root_occupied) : octomap::OcTree(leaf_size) {
    if (node_data.empty()) return;
    std::istringstream in(node_data, std::ios::binary);
    readBinaryData(in);
    if (nodeHasChildren(root)) {
      root->setLogOdds(root->getMaxChildLogOdds());
    } else {
      root->setLogOdds(root_occupied ? clamping_thres_max : clamping_thres_min);
    }
  }
};

}  // namespace

namespace {

void build_nodes(const Lattice& lattice, const CellCodes& codes, std::string& node_data, std::size_t& nodes,
                 std::size_t& leaves, bool& root_occupied) {
  const std::vector<Level> levels = build_pyramid(lattice, codes);
  root_occupied = levels[kTreeDepth].code.at(0) == kOccupied;
  NodeWriter writer(levels, codes, node_data);
  writer.write_root();
  nodes = writer.nodes;
  leaves = writer.leaves;
}

}  // namespace

ObstacleOctree::ObstacleOctree(const Lattice& lattice, const OctreeCells& cells) : resolution_(lattice.resolution()) {
  check_cells(lattice, cells);
  CellCodes codes{};
  codes.lattice = &lattice;
  codes.occupied = cells.occupied->data();
  codes.free = cells.free != nullptr ? cells.free->data() : nullptr;
  codes.within = cells.within != nullptr ? *cells.within : fuse::CellWindow::all(lattice);
  build_nodes(lattice, codes, node_data_, num_nodes_, num_leaf_nodes_, root_occupied_);
}

ObstacleOctree::ObstacleOctree(const Lattice& lattice, const OctreeBits& cells) : resolution_(lattice.resolution()) {
  if (cells.occupied == nullptr) throw std::invalid_argument("octree: the occupied set is required");
  for (const fuse::CellBits* bits : {cells.occupied, cells.free}) {
    if (bits != nullptr && bits->size() != lattice.size()) {
      throw std::invalid_argument("octree: a set has " + std::to_string(bits->size()) + " cells, the lattice " +
                                  std::to_string(lattice.size()));
    }
  }
  if (cells.within != nullptr && !cells.within->empty()) {
    const fuse::CellWindow clipped = cells.within->intersect(fuse::CellWindow::all(lattice));
    if (clipped.lo != cells.within->lo || clipped.hi != cells.within->hi)
      throw std::invalid_argument("octree: the window is not inside the lattice");
  }
  CellCodes codes{};
  codes.lattice = &lattice;
  codes.occupied_bits = cells.occupied->words();
  codes.free_bits = cells.free != nullptr ? cells.free->words() : nullptr;
  codes.words = cells.occupied->word_count();
  const fuse::CellWindow within = cells.within != nullptr ? *cells.within : fuse::CellWindow::all(lattice);
  // The pyramid over the bounding box of the members alone: no member, no node (all unknown).
  codes.within = fuse::bits_window(lattice, *cells.occupied, cells.free, within);
  if (codes.within.empty()) return;
  build_nodes(lattice, codes, node_data_, num_nodes_, num_leaf_nodes_, root_occupied_);
}

const octomap::OcTree& ObstacleOctree::tree() const {
  std::call_once(tree_once_, [this] { tree_ = std::make_unique<ReadOcTree>(resolution_, node_data_, root_occupied_); });
  return *tree_;
}

std::string ObstacleOctree::to_bt_bytes() const {
  // OctoMap's AbstractOccupancyOcTree::writeBinaryConst byte for byte, without its " done."
  // print per file (one per .bt written, flooding the CLI output).
  std::ostringstream header;
  header << "# Octomap OcTree binary file\n"
         << "# (feel free to add / change comments, but leave the first line as it is!)\n#\n"
         << "id OcTree\n"
         << "size " << num_nodes_ << '\n'
         << "res " << resolution_ << '\n'  // default stream format, as OctoMap's
         << "data\n";
  return header.str() + node_data_;
}

void ObstacleOctree::write_bt(const std::filesystem::path& path) const {
  // Write to a temporary name and rename, so that a reader never sees half a file.
  const std::filesystem::path tmp = path.string() + ".part";
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) throw std::runtime_error(path.string() + ": cannot open for writing");
    const std::string bytes = to_bt_bytes();
    out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
    if (!out) throw std::runtime_error(path.string() + ": write failed");
  }
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) throw std::runtime_error(path.string() + ": cannot write (" + ec.message() + ")");
}

std::unique_ptr<octomap::OcTree> build_octree_reference(const Lattice& lattice, const OctreeCells& cells) {
  check_cells(lattice, cells);
  auto tree = std::make_unique<octomap::OcTree>(lattice.resolution());
  const float occupied = tree->getClampingThresMaxLog(), free = tree->getClampingThresMinLog();
  for (std::size_t k = 0; k < lattice.size(); ++k) {
    const bool occ = (*cells.occupied)[k] != 0;
    const bool fr = cells.free != nullptr && (*cells.free)[k] != 0;
    if (!occ && !fr) continue;
    const auto key = lattice.octomap_key(lattice.cell(k));
    tree->setNodeValue(octomap::OcTreeKey(key.x(), key.y(), key.z()), occ ? occupied : free, /*lazy_eval=*/true);
  }
  tree->updateInnerOccupancy();
  tree->prune();
  return tree;
}

OctreeMasks masks_of(const octomap::OcTree& tree, const Lattice& lattice) {
  const double r = lattice.resolution();
  if (std::abs(tree.getResolution() - r) > 1e-9 * r) {
    std::ostringstream msg;
    msg << "octree resolution " << tree.getResolution() << " m differs from the lattice's " << r << " m";
    throw std::invalid_argument(msg.str());
  }
  OctreeMasks masks;
  masks.occupied.assign(lattice.size(), 0);
  masks.free.assign(lattice.size(), 0);
  const Vec3i lo = lattice.min_cell(), hi = lattice.min_cell() + lattice.dims() - Vec3i::Ones();
  for (auto it = tree.begin_leafs(), end = tree.end_leafs(); it != end; ++it) {
    const int span = 1 << (kTreeDepth - static_cast<int>(it.getDepth()));
    const octomap::point3d c = it.getCoordinate();
    // First cell of the leaf: its lower corner is centre − span·r/2, a whole number of cells.
    const Vec3i first(static_cast<int>(std::lround(c.x() / r - 0.5 * span)),
                      static_cast<int>(std::lround(c.y() / r - 0.5 * span)),
                      static_cast<int>(std::lround(c.z() / r - 0.5 * span)));
    const bool occupied = tree.isNodeOccupied(*it);
    VoxelMask& target = occupied ? masks.occupied : masks.free;
    const Vec3i a = first.cwiseMax(lo), b = (first + Vec3i::Constant(span - 1)).cwiseMin(hi);
    const std::size_t inside =
        (b.array() >= a.array()).all() ? static_cast<std::size_t>((b - a + Vec3i::Ones()).prod()) : 0;
    masks.outside_cells += static_cast<std::size_t>(span) * span * span - inside;
    if (inside == 0) continue;
    for (int z = a.z(); z <= b.z(); ++z)
      for (int y = a.y(); y <= b.y(); ++y) {
        const std::size_t row = lattice.index(Vec3i(a.x(), y, z));
        std::fill_n(target.begin() + static_cast<std::ptrdiff_t>(row), b.x() - a.x() + 1, uint8_t{1});
      }
  }
  return masks;
}

OctreeMasks read_bt(const std::filesystem::path& path, const Lattice& lattice) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error(path.string() + ": cannot open");
  std::string first_line;
  std::getline(in, first_line);
  if (first_line.rfind("# Octomap OcTree binary file", 0) != 0) {
    throw std::runtime_error(path.string() + ": not an OctoMap .bt file (first line '" + first_line.substr(0, 40) +
                             "')");
  }
  in.seekg(0);
  octomap::OcTree tree(lattice.resolution());
  if (!tree.readBinary(in)) throw std::runtime_error(path.string() + ": OctoMap cannot read this .bt file");
  try {
    return masks_of(tree, lattice);
  } catch (const std::invalid_argument& e) {
    throw std::runtime_error(path.string() + ": " + e.what());
  }
}

FrameOctreePaths frame_octree_paths(const std::filesystem::path& dir, int frame) {
  char stem[32];
  std::snprintf(stem, sizeof stem, "%06d", frame);
  return {dir / (std::string(stem) + ".bt"), dir / (std::string(stem) + ".measured.bt"),
          dir / (std::string(stem) + ".reach.bt")};
}

FrameOctreePaths write_frame_octrees(const std::filesystem::path& dir, int frame, const Lattice& lattice,
                                     const FrameSets& sets) {
  if (sets.obstacle == nullptr || sets.measured == nullptr || sets.free == nullptr) {
    throw std::invalid_argument("write_frame_octrees: obstacle, measured and free sets are required");
  }
  FrameOctreePaths paths = frame_octree_paths(dir, frame);
  ObstacleOctree(lattice, {sets.obstacle, sets.free}).write_bt(paths.obstacle);
  ObstacleOctree(lattice, {sets.measured, nullptr}).write_bt(paths.measured);
  if (sets.reachable != nullptr) {
    ObstacleOctree(lattice, {sets.reachable, nullptr}).write_bt(paths.reach);
  } else {
    paths.reach.clear();
  }
  return paths;
}

}  // namespace closerange::map
