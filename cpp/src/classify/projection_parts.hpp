#pragma once
//! Internals of the projection classifier shared by its parts: the min table of the rays, the frame being
//! classified, the footprint of a box in each sensor model, one voxel's verdict, and the entry points of the node
//! hierarchy (projection_nodes.cpp) and of the lidar paths (projection_lidar.cpp); projection.cpp prepares the rays
//! and dispatches. Private to cpp/src/classify.
#include <closerange/classify/projection.hpp>

#include "ray_span.hpp"

#include <algorithm>
#if defined(__SSE2__)
#include <emmintrin.h>
#endif
#include <array>
#include <bit>
#include <cmath>
#include <cstddef>
#include <cstring>
#include <limits>
#include <numbers>
#include <stdexcept>

namespace closerange::classify::projection_parts {

using detail::Hidden;
constexpr double kTwoPi = 2.0 * std::numbers::pi;
constexpr uint16_t kNoRay = 65535;       //!< table value of a pixel without a ray of that kind (neutral for min)
constexpr double kFarPad = 1e-4;         //!< [m] added to a voxel's far value: OctoMap traces rays in float
constexpr double kCrossShrink = 1e-5;    //!< [m] a ray certifying a voxel must cross it shrunk by this much
constexpr double kUvPad = 1e-6;          //!< [rays] before rounding a footprint outward
constexpr double kPlanePad = 1e-9;       //!< [m] a planar scanner's plane counts as touching a cell this close
constexpr int kMaxCrossingChecks = 256;  //!< rays tried when looking for one that crosses a voxel
constexpr int kMaxLevels = 7;            //!< table windows up to 64 rays wide
//! A table whose levels start at min_level ≥ 2 (a camera's, sized to the resolution) stops below level
//! max(min_level + 2, kSizedLevels): wider windows save reads only for footprints wider than 16–32 rays (the top
//! nodes, few), while each level costs a pass of the build and (640×480) 2.5 MB. Measured, callgrind of the bench's
//! camera frame (prepare + P, O, F, box and ball) at 0.10 / 0.05 / 0.02 m (min levels 4 / 3 / 2), levels up to 6:
//! 43.08 / 58.36 / 207.36 M instructions, 10.2 / 12.5 / 14.9 MB; up to 5: 41.59 / 56.93 / 205.96 M; up to 4:
//! 45.85 / 56.14 / 205.32 M; up to 3 (0.02 m): 208.80 M. The same sets.
constexpr int kSizedLevels = 5;
constexpr int kLeafExtent = 2;
constexpr int kMaxRowLevel = 5;  //!< row tables (lidars) up to 32 columns wide           //!< nodes of at most this
                                 //!< many cells per axis are classified voxel by voxel

//! f in whole millimetres, rounded down (conservative for O, R, U and for F), clamped to [0, 65534].
inline uint16_t quantize(double f) {
  if (!(f > 0.0)) return 0;
  const double mm = f * 1000.0;
  return mm >= 65534.0 ? uint16_t(65534) : static_cast<uint16_t>(mm);  // truncation = floor for mm > 0
}

//! What a rectangle of rays tells: lanes 0..2 the min f [mm] of its rays of each Hidden kind (kNoRay: none),
//! lane 3 is 65535 − the max f [mm] over all its rays (so that every lane combines by min).
struct Lanes {
  std::array<uint16_t, 4> v{kNoRay, kNoRay, kNoRay, kNoRay};
  void take_min(const int16_t* p) {
    for (int c = 0; c < 4; ++c) v[c] = std::min<uint16_t>(v[c], static_cast<uint16_t>(p[c] + 32768));
  }
  //! From the kind lanes: every ray has its f ≤ 65534 in one of them. (Not lane 3: a ray whose free end floors to
  //! 0 mm, a return within the noise margin of the sensor, stores 65535 − 0 = kNoRay there.)
  bool any_ray() const { return min_all() != kNoRay; }
  uint16_t min_all() const { return std::min({v[0], v[1], v[2]}); }
  uint16_t max_all() const { return static_cast<uint16_t>(65535 - v[3]); }
};

//! Table entries are stored as int16 = value − 32768 (order-preserving), so that the min vectorizes with SSE2.
constexpr int16_t kNoRayEntry = 32767;

//! Min sparse table of the four lanes per ray, interleaved (one cache line access yields all four).
//! Level k holds the min over the window of 2^k × 2^min(k, kv) rays starting at each ray, kv = floor(log2 height),
//! so a one-row laser scan gets wide windows too. Level 0 (the rays themselves) is always stored; above it only
//! the levels from `min_level` on (PreparedTable::min_level: a camera's footprints at the lattice's resolution
//! never need narrower windows), up to kMaxLevels − 1 or, from a min_level ≥ 2, below max(min_level + 2,
//! kSizedLevels) (wider footprints read more windows of the top level), each padded with pad = 2^min_level − 1 window
//! starts before the grid's first column and row, and each window clipped to the grid: a footprint clamped at the
//! grid's edge and narrower than 2^min_level is read as a window of that width reaching past the edge, over exactly its
//! rays.
class RayTable {
 public:
  //! The shape of a table for a grid of width × height rays whose levels above 0 start at `min_level` (≥ 1,
  //! clamped to the top level).
  RayTable(int width, int height, int min_level, const int16_t* data) : width_(width), height_(height), data_(data) {
    kv_ = static_cast<int>(std::bit_width(static_cast<unsigned>(height))) - 1;
    levels_ = 1;
    while (levels_ < kMaxLevels && (1 << levels_) <= width) ++levels_;
    if (min_level >= 2) levels_ = std::min(levels_, std::max(min_level + 2, kSizedLevels));
    min_level_ = std::clamp(min_level, 1, std::max(1, levels_ - 1));
    pad_ = (1 << min_level_) - 1;
    stride_ = width + pad_;
    level0_size_ = 4 * std::size_t(width) * height;
    level_size_ = 4 * std::size_t(stride_) * (height + pad_);
  }

  //! The table's size in entries.
  std::size_t storage_size() const {
    return level0_size_ + (levels_ > min_level_ ? level_size_ * std::size_t(levels_ - min_level_) : 0);
  }
  int min_level() const { return min_level_; }

  //! Fills the levels above 0 of `storage` (storage_size() entries), whose [0, 4·width·height) holds level 0. The
  //! levels below min_level are made on the way, in the storage of levels min_level and min_level + 1 (or in
  //! `scratch` when min_level is the top level).
  void build(int16_t* storage, std::vector<int16_t>& scratch) const;

  //! Combines rays [u0, u1] × [v0, v1] (inclusive, non-empty, inside the grid) into `lanes`.
  void query(int u0, int u1, int v0, int v1, Lanes& lanes) const {
    const int narrow = 1 << min_level_, narrow_v = window_height(min_level_);
    if (u1 - u0 + 1 < narrow || v1 - v0 + 1 < narrow_v) {
      // Narrower than the stored windows: at the grid's edge the rect reaches past it (clipped windows), else (a
      // footprint that the min level's bound did not foresee, e.g. a frame placed farther from the box) the rays.
      int a0 = u0, a1 = u1, b0 = v0, b1 = v1;
      if (a1 - a0 + 1 < narrow) {
        if (a0 == 0)
          a0 = a1 - narrow + 1;
        else if (a1 == width_ - 1)
          a1 = a0 + narrow - 1;
      }
      if (b1 - b0 + 1 < narrow_v) {
        if (b0 == 0)
          b0 = b1 - narrow_v + 1;
        else if (b1 == height_ - 1)
          b1 = b0 + narrow_v - 1;
      }
      if (a1 - a0 + 1 < narrow || b1 - b0 + 1 < narrow_v) {
        query_rays(u0, u1, v0, v1, lanes);
        return;
      }
      u0 = a0, u1 = a1, v0 = b0, v1 = b1;
    }
    int k = std::min(static_cast<int>(std::bit_width(static_cast<unsigned>(u1 - u0 + 1))) - 1, levels_ - 1);
    const int kev = static_cast<int>(std::bit_width(static_cast<unsigned>(v1 - v0 + 1))) - 1;
    if (kev < kv_) k = std::min(k, kev);
    const int su = 1 << k, sv = window_height(k);
    // Window (u, v) of level k at 4·((v + pad)·stride + u + pad) of its storage.
    const int16_t* level =
        data_ + level0_size_ + std::size_t(k - min_level_) * level_size_ + 4 * (std::size_t(pad_) * stride_ + pad_);
    const std::ptrdiff_t row_len = 4 * std::ptrdiff_t(stride_);
#if defined(__SSE2__)
    // The four lanes of each window in one SSE2 min, combined into `lanes` at the end.
    __m128i m = _mm_set1_epi16(kNoRayEntry);
    for (int v = v0;; v += sv) {
      const int16_t* row = level + std::min(v, v1 - sv + 1) * row_len;
      for (int u = u0;; u += su) {
        const int16_t* p = row + 4 * std::ptrdiff_t(std::min(u, u1 - su + 1));
        m = _mm_min_epi16(m, _mm_loadl_epi64(reinterpret_cast<const __m128i*>(p)));
        if (u + su > u1) break;
      }
      if (v + sv > v1) break;
    }
    alignas(16) std::array<int16_t, 8> out;
    _mm_store_si128(reinterpret_cast<__m128i*>(out.data()), m);
    lanes.take_min(out.data());
#else
    for (int v = v0;; v += sv) {
      const int16_t* row = level + std::min(v, v1 - sv + 1) * row_len;
      for (int u = u0;; u += su) {
        lanes.take_min(row + 4 * std::ptrdiff_t(std::min(u, u1 - su + 1)));
        if (u + su > u1) break;
      }
      if (v + sv > v1) break;
    }
#endif
  }

 private:
  //! The rays [u0, u1] × [v0, v1] one by one, from level 0.
  void query_rays(int u0, int u1, int v0, int v1, Lanes& lanes) const {
    for (int v = v0; v <= v1; ++v)
      for (int u = u0; u <= u1; ++u) lanes.take_min(data_ + 4 * (std::size_t(v) * width_ + u));
  }
  int window_height(int k) const { return 1 << std::min(k, kv_); }
  int width_, height_;
  int kv_ = 0;
  int levels_ = 1;
  int min_level_ = 1;
  int pad_ = 1;
  int stride_ = 0;
  std::size_t level0_size_ = 0, level_size_ = 0;
  const int16_t* data_ = nullptr;
};

//! A rectangle of rays, inclusive.
struct Rect {
  int u0, u1, v0, v1;
  bool empty() const { return u0 > u1 || v0 > v1; }
};

//! The output sets as bit words (fuse::CellBits: cell k is bit k % 64 of word k / 64), all zero at the start;
//! the classifiers only set bits, each cell's verdict written once (null: not computed, Config::outputs).
struct Out {
  uint64_t *P, *O, *R, *U, *F, *V;
};

//! Sets bit i of `words` when `member`.
inline void put_bit(uint64_t* words, std::size_t i, bool member) {
  words[i >> 6] |= static_cast<uint64_t>(member) << (i & 63);
}

//! Config::restrict_to or Config::restrict_bits, whichever is given: whether a cell is a member (every cell when
//! neither is).
struct Members {
  const uint8_t* bytes = nullptr;
  const uint64_t* bits = nullptr;

  explicit Members(const Config& config)
      : bytes(config.restrict_to.empty() ? nullptr : config.restrict_to.data()),
        bits(config.restrict_bits ? config.restrict_bits->words() : nullptr) {}
  bool all() const { return bytes == nullptr && bits == nullptr; }
  bool operator()(std::size_t i) const {
    return bytes ? bytes[i] != 0 : bits ? ((bits[i >> 6] >> (i & 63)) & 1) != 0 : true;
  }
  //! Bit k set where cell i + k is a member, for k < count ≤ 64, when the cells lie in one word (i % 64 + count ≤ 64).
  uint64_t run(std::size_t i, std::size_t count) const {
    const uint64_t low = count == 64 ? ~uint64_t{0} : (uint64_t{1} << count) - 1;
    if (bits) return (bits[i >> 6] >> (i & 63)) & low;
    if (bytes == nullptr) return low;
    uint64_t in = 0;
    for (std::size_t k = 0; k < count; ++k) in |= static_cast<uint64_t>(bytes[i + k] != 0) << k;
    return in;
  }
};

//! Where the restriction (Members) has members within a window of cells (the ones the sensor's rays can reach): per
//! block of 8³ cells whether it holds one there (conservative for nodes inside the window), and the bounding box of
//! those members (and maybe of a few more in the window's x range rounded out to 8). Only the window's rows are read.
//! No restriction: everything.
struct Restriction {
  static constexpr int kShift = 3;
  Members members;
  Vec3i block_dims = Vec3i::Zero();
  std::vector<uint8_t> block;
  Vec3i lo = Vec3i::Zero(), hi = -Vec3i::Ones();  //!< bounding box of the members, relative cells (inclusive)

  //! `from`, `to`: the window, relative cells (inclusive).
  Restriction(const Lattice& lattice, const Members& restriction, const Vec3i& from, const Vec3i& to)
      : members(restriction) {
    if (members.all()) return;
    const Vec3i d = lattice.dims();
    block_dims = (d.array() + 7).matrix() / 8;
    block.assign(static_cast<std::size_t>(block_dims.prod()), 0);
    lo = d;
    for (int z = std::max(from.z(), 0); z <= std::min(to.z(), d.z() - 1); ++z)
      for (int y = std::max(from.y(), 0); y <= std::min(to.y(), d.y() - 1); ++y) {
        const std::size_t row = (static_cast<std::size_t>(z) * d.y() + y) * d.x();
        uint8_t* brow =
            block.data() + (static_cast<std::size_t>(z >> kShift) * block_dims.y() + (y >> kShift)) * block_dims.x();
        int first_x = -1, last_x = -1;  // the row's first and last block with a member (the box widened once a row)
        const int x_begin = std::max(from.x(), 0) & ~7, x_last = std::min(to.x(), d.x() - 1);
        const int x_end = std::min(d.x(), x_begin + 8 * ((x_last - x_begin) / 8 + 1));  // past the last block read
        for (int x = x_begin; x <= x_last; x += 8) {
          const int len = std::min(8, d.x() - x);
          bool any = false;
          if (members.bits != nullptr) {  // 64 cells' bits at a time: which of their 8 blocks hold a member
            const uint64_t groups = block_groups(members.bits, row + static_cast<std::size_t>(x),
                                                 static_cast<std::size_t>(std::min(64, x_end - x)));
            for (uint64_t g = groups; g != 0; g &= g - 1) {
              const int gx = x + (std::countr_zero(g) & ~7);
              brow[gx >> kShift] = 1;
              if (first_x < 0) first_x = gx;
              last_x = std::min(gx + 8, x_end) - 1;
            }
            x += 56;  // with the loop's 8: the next 64 cells
            continue;
          }
          if (len == 8) {  // 8 mask bytes in one load
            uint64_t word = 0;
            std::memcpy(&word, members.bytes + row + static_cast<std::size_t>(x), 8);
            any = word != 0;
          } else {
            for (int k = 0; k < len; ++k) any = any || members.bytes[row + static_cast<std::size_t>(x + k)] != 0;
          }
          if (!any) continue;
          brow[x >> kShift] = 1;
          if (first_x < 0) first_x = x;
          last_x = x + len - 1;
        }
        if (first_x >= 0) lo = lo.cwiseMin(Vec3i(first_x, y, z)), hi = hi.cwiseMax(Vec3i(last_x, y, z));
      }
  }
  //! Bit 8g of the result set when cells [i + 8g, i + 8g + 8) ∩ [i, i + count) hold a member of `bits`, count ≤ 64.
  static uint64_t block_groups(const uint64_t* bits, std::size_t i, std::size_t count) {
    const std::size_t w = i >> 6, off = i & 63;
    uint64_t cells = bits[w] >> off;
    if (off != 0 && off + count > 64) cells |= bits[w + 1] << (64 - off);  // (only a word the cells reach)
    if (count < 64) cells &= (uint64_t{1} << count) - 1;
    cells |= cells >> 4, cells |= cells >> 2, cells |= cells >> 1;  // bit 8g: the OR of bits 8g .. 8g + 7
    return cells & 0x0101010101010101ULL;
  }
  bool empty_region() const { return !members.all() && (hi.array() < lo.array()).any(); }
  //! Whether relative cells [a, b] may hold a member: exactly for small nodes, by blocks for large ones.
  bool may_hold(const Lattice& lattice, const Vec3i& a, const Vec3i& b) const {
    if (members.all()) return true;
    const Vec3i e = b - a + Vec3i::Ones();
    if (e.prod() <= 64) {
      for (int z = a.z(); z <= b.z(); ++z)
        for (int y = a.y(); y <= b.y(); ++y) {
          const std::size_t row = (static_cast<std::size_t>(z) * lattice.dims().y() + y) * lattice.dims().x();
          for (int x = a.x(); x <= b.x(); ++x)
            if (members(row + static_cast<std::size_t>(x))) return true;
        }
      return false;
    }
    const Vec3i ba(a.x() >> kShift, a.y() >> kShift, a.z() >> kShift),
        bb(b.x() >> kShift, b.y() >> kShift, b.z() >> kShift);
    for (int z = ba.z(); z <= bb.z(); ++z)
      for (int y = ba.y(); y <= bb.y(); ++y) {
        const uint8_t* brow = block.data() + (static_cast<std::size_t>(z) * block_dims.y() + y) * block_dims.x();
        for (int x = ba.x(); x <= bb.x(); ++x)
          if (brow[x]) return true;
      }
    return false;
  }
};

//! Everything a voxel classifier needs of the frame.
struct Frame {
  const Lattice& lattice;
  const sensor::Sensor& sensor;
  const Isometry3& T_base_sensor;
  const Config& config;
  int width, height;
  double range_min, range_max;
  RayTable table;
  Vec3 origin_base;
  Isometry3 T_sensor_base;
  const sensor::DepthCamera* camera;  //!< null for scanners
  bool planar;                        //!< a LaserScanner: rays only in the sensor's z = 0 plane
  //! [m] a voxel inside the grid whose corners all lie nearer than this to the origin is crossed by the ray
  //! nearest its centre's projection (the voxel's inscribed ball is wider than the ray spacing there); 0: never.
  double cross_distance;
  const Restriction& restriction;
  //! A scanner whose z axis is B's z axis exactly (see upright()): points that differ in B's z only have the same
  //! x and y in the sensor frame, bit for bit, so the same azimuth.
  bool upright;
  //! Scanners that may certify free space: bit Lattice::index of every cell some ray crosses (ray_crosses) before
  //! its free end; null for cameras (their voxels are crossed surely, see cross_distance, or searched).
  const uint64_t* crossed;
  //! False: no node settled whole, every voxel classified on its own (the reference settle_node is tested against).
  bool settle = true;
  //! Only O is left to find (P is binned apart): P, O, F asked for of a planar scanner that may not free space.
  bool only_obstacles = false;
};

inline bool crossed_bit(const uint64_t* bits, std::size_t index) { return (bits[index >> 6] >> (index & 63)) & 1; }

//! The rays that a box may meet, and its interval of ray parameter.
struct Footprint {
  std::array<Rect, 2> rects{Rect{0, -1, 0, -1}, Rect{0, -1, 0, -1}};  //!< the second for azimuth wrap-around
  bool unclamped = false;        //!< its footprint needed no clamping to the grid: every part of the box has rays
  bool inside_grid = false;      //!< bracketed by rays of the grid on every side (strict free space)
  double near = 0.0, far = 0.0;  //!< the box's interval of ray parameter (z or distance) [m]
};

//! True when ray (u, v) crosses the cell (shrunk) past range_min; the ray's free end is beyond the cell.
inline bool ray_crosses(const Frame& frame, const Box& cell_box, int u, int v) {
  const Vec3 dir = frame.T_base_sensor.linear() * detail::ray_direction(frame.sensor.model, u, v);
  const Box shrunk{cell_box.min.array() + kCrossShrink, cell_box.max.array() - kCrossShrink};
  double t0 = 0.0, t1 = 0.0;
  if (!detail::clip_to_box(frame.origin_base, dir, shrunk, t0, t1)) return false;
  return t1 > t0 && t1 > frame.range_min + kCrossShrink;
}

//! ray_crosses for the ray of direction `dir` in B (of unit length).
inline bool ray_crosses_dir(const Frame& frame, const Box& cell_box, const Vec3& dir) {
  const Box shrunk{cell_box.min.array() + kCrossShrink, cell_box.max.array() - kCrossShrink};
  double t0 = 0.0, t1 = 0.0;
  if (!detail::clip_to_box(frame.origin_base, dir, shrunk, t0, t1)) return false;
  return t1 > t0 && t1 > frame.range_min + kCrossShrink;
}

//! True when the cell, inside the grid and past range_min, is surely crossed (past range_min) by the ray nearest
//! its projected centre.
inline bool surely_crossed(const Frame& frame, const Footprint& fp, const Box& box) {
  return fp.inside_grid && frame.cross_distance > 0.0 && fp.near >= frame.range_min &&
         detail::max_corner_distance(frame.origin_base, box) < frame.cross_distance;
}

//! Finds one ray of the footprint that crosses the cell: first the ray nearest the projected centre.
inline bool some_ray_crosses(const Frame& frame, const Footprint& fp, const Box& cell_box) {
  if (surely_crossed(frame, fp, cell_box)) return true;
  const Vec3 centre_sensor = frame.T_sensor_base * (0.5 * (cell_box.min + cell_box.max));
  if (const auto proj = std::visit([&](const auto& m) { return m.project(centre_sensor); }, frame.sensor.model)) {
    int u = static_cast<int>(std::lround(proj->u)), v = static_cast<int>(std::lround(proj->v));
    if (std::holds_alternative<sensor::Lidar>(frame.sensor.model)) u = ((u % frame.width) + frame.width) % frame.width;
    if (u >= 0 && u < frame.width && v >= 0 && v < frame.height && ray_crosses(frame, cell_box, u, v)) return true;
  }
  int checks = 0;
  for (const Rect& r : fp.rects) {
    for (int v = r.v0; v <= r.v1; ++v)
      for (int u = r.u0; u <= r.u1; ++u) {
        if (ray_crosses(frame, cell_box, u, v)) return true;
        if (++checks >= kMaxCrossingChecks) return false;  // give up: not free (conservative)
      }
  }
  return false;
}

//! The lanes of the footprint's rectangles; any_ray() is false when it has none.
inline Lanes query_footprint(const Frame& frame, const Footprint& fp) {
  Lanes lanes;
  for (const Rect& r : fp.rects) {
    if (!r.empty()) frame.table.query(r.u0, r.u1, r.v0, r.v1, lanes);
  }
  return lanes;
}

//! Whether `bound`, the lanes of a camera footprint that holds fp's (an enclosing node's: its rays a superset, each
//! kind's min a lower bound, the max an upper bound), tells what fp's own lanes would: then fp's query is saved.
//! With fp's rectangle non-empty (it has rays, of the bound's kinds only), classify_voxel's tests `v[c] ≤ far` are
//! decided when the bound's v[c] exceeds far (false), or when the bound holds one kind only whose max is at most
//! far (true; the other lanes hold no ray).
inline bool bound_decides(const Lanes& bound, const Footprint& fp, double far_mm) {
  if (fp.rects[0].empty()) return false;
  if (bound.min_all() > far_mm) return true;  // every ray passes beyond: o, r, u false
  int kinds = 0;
  for (int h = 0; h < 3; ++h) kinds += bound.v[h] != kNoRay;
  return kinds == 1 && bound.max_all() <= far_mm && far_mm < kNoRay;  // one kind, all of it ends before the far
}

//! Classifies one voxel, `cell`, given its footprint; writes its sets. (Its box only made when F needs it.)
//! `bound`: an enclosing node's lanes (null: none), used instead of the voxel's own when they decide alike
//! (bound_decides).
inline void classify_voxel(const Frame& frame, const Footprint& fp, const Vec3i& cell, std::size_t index,
                           const Out& out, const Lanes* bound = nullptr) {
  const double far_mm = (fp.far + kFarPad) * 1000.0;
  const Lanes q = bound != nullptr && bound_decides(*bound, fp, far_mm) ? *bound : query_footprint(frame, fp);
  if (!q.any_ray()) return;
  const bool o = q.v[0] <= far_mm, r = q.v[1] <= far_mm, u = q.v[2] <= far_mm;
  const bool in_view = fp.far >= frame.range_min - kFarPad && fp.near <= frame.range_max + kFarPad;
  put_bit(out.O, index, o);
  if (out.R) put_bit(out.R, index, r), put_bit(out.U, index, u), put_bit(out.V, index, in_view);
  if (o || r || u || !in_view) return;
  if (frame.config.free_space == FreeSpace::strict) {
    if (!fp.inside_grid || fp.near < frame.range_min || fp.far > frame.range_max) return;
  }
  // Every ray of the rectangles passes beyond the voxel: it is free if one of them crosses it.
  if (frame.crossed ? crossed_bit(frame.crossed, index) : some_ray_crosses(frame, fp, frame.lattice.cell_box(cell)))
    put_bit(out.F, index, true);
}

//! Inclusive ray range [floor(lo), ceil(hi)] clamped to [0, n − 1]; `inside` tells whether it needed no clamping.
//! The bounds are clamped to [−1, n] before the conversion to int: a camera corner just above its image plane
//! projects to a huge (or infinite) u, whose conversion would be undefined and could give an empty range (no sets,
//! not even O); NaN widens to the whole range.
inline std::pair<int, int> bracket(double lo, double hi, int n, bool& inside) {
  const double lo_c = lo - kUvPad > -1.0 ? std::min(lo - kUvPad, double(n)) : -1.0;       // NaN: −1
  const double hi_c = hi + kUvPad < double(n) ? std::max(hi + kUvPad, -1.0) : double(n);  // NaN: n
  const int a = static_cast<int>(std::floor(lo_c)), b = static_cast<int>(std::ceil(hi_c));
  inside = inside && a >= 0 && b <= n - 1;
  return {std::max(a, 0), std::min(b, n - 1)};
}

// ---- per model: the footprint of a box from its 8 corners in the sensor frame ----

//! A corner in the sensor frame, with what the footprints need of it.
struct Corner {
  Vec3 p;               //!< position in the sensor frame [m]
  double u = 0, v = 0;  //!< camera: pixel coordinates (NaN at z ≤ 0); scanners: u = azimuth atan2(y, x) [rad]
};

inline Corner make_corner(const Frame& frame, const Vec3& p_sensor) {
  Corner c{p_sensor};
  if (const auto* camera = frame.camera) {
    if (p_sensor.z() > 1e-9) {
      const double inv_z = 1.0 / p_sensor.z();
      c.u = camera->fx * p_sensor.x() * inv_z + camera->cx, c.v = camera->fy * p_sensor.y() * inv_z + camera->cy;
    } else {
      c.u = c.v = std::numeric_limits<double>::quiet_NaN();
    }
  } else {
    c.u = std::atan2(p_sensor.y(), p_sensor.x());
  }
  return c;
}

//! A camera's footprint of a box whose corners have depths in [zmin, zmax] and pixel coordinates in [umin, umax] ×
//! [vmin, vmax] (those only read when zmin > 1e-9).
inline Footprint camera_footprint_of(const Frame& frame, double zmin, double zmax, double umin, double umax,
                                     double vmin, double vmax) {
  Footprint fp;
  fp.near = std::max(zmin, 0.0), fp.far = zmax;
  if (zmax <= 0.0) return fp;  // behind the camera: no ray reaches it
  if (zmin <= 1e-9) {          // crosses the camera plane: any ray might cross it, never free
    fp.rects[0] = Rect{0, frame.width - 1, 0, frame.height - 1};
    return fp;
  }
  fp.inside_grid = true;
  const auto [u0, u1] = bracket(umin, umax, frame.width, fp.inside_grid);
  const auto [v0, v1] = bracket(vmin, vmax, frame.height, fp.inside_grid);
  fp.rects[0] = Rect{u0, u1, v0, v1};
  fp.unclamped = fp.inside_grid;
  return fp;
}

//! camera_footprint_of the corners c[at[0..7]] (`at` null: c[0..7]), read in place.
inline Footprint camera_footprint_at(const Frame& frame, const Corner* c, const int* at) {
  const auto k = [&](int i) -> const Corner& { return at ? c[at[i]] : c[i]; };
  double zmin = k(0).p.z(), zmax = zmin;
  for (int i = 1; i < 8; ++i) zmin = std::min(zmin, k(i).p.z()), zmax = std::max(zmax, k(i).p.z());
  double umin = k(0).u, umax = umin, vmin = k(0).v, vmax = vmin;
  if (zmin > 1e-9) {
#if defined(__SSE2__)
    // u and v side by side in one min and one max per corner (Corner keeps them adjacent). No NaN here (z > 0), so
    // minpd / maxpd pick the same values as std::min / std::max, up to the sign of a zero, which the bracket's floor
    // and ceil (of ±0 ∓ kUvPad) do not see.
    static_assert(offsetof(Corner, v) == offsetof(Corner, u) + sizeof(double));
    __m128d lo = _mm_loadu_pd(&k(0).u), hi = lo;
    for (int i = 1; i < 8; ++i) {
      const __m128d x = _mm_loadu_pd(&k(i).u);
      lo = _mm_min_pd(lo, x), hi = _mm_max_pd(hi, x);
    }
    umin = _mm_cvtsd_f64(lo), vmin = _mm_cvtsd_f64(_mm_unpackhi_pd(lo, lo));
    umax = _mm_cvtsd_f64(hi), vmax = _mm_cvtsd_f64(_mm_unpackhi_pd(hi, hi));
#else
    for (int i = 1; i < 8; ++i) {
      umin = std::min(umin, k(i).u), umax = std::max(umax, k(i).u);
      vmin = std::min(vmin, k(i).v), vmax = std::max(vmax, k(i).v);
    }
#endif
  }
  return camera_footprint_of(frame, zmin, zmax, umin, umax, vmin, vmax);
}

inline Footprint camera_footprint(const Frame& frame, const std::array<Corner, 8>& c) {
  return camera_footprint_at(frame, c.data(), nullptr);
}

//! std::fmod(x, 2π) bit for bit, cheaply for x in [−2π, 4π) (fmod is exact; so is x − 2π there, by Sterbenz).
inline double fmod_two_pi(double x) {
  if (x >= 0.0 && x < kTwoPi) return x;
  if (x >= kTwoPi && x < 2.0 * kTwoPi) return x - kTwoPi;
  if (x < 0.0 && x > -kTwoPi) return x;
  return std::fmod(x, kTwoPi);
}

inline double wrap_pi(double a) {  // into [-π, π)
  a = fmod_two_pi(a + std::numbers::pi);
  if (a < 0) a += kTwoPi;
  return a - std::numbers::pi;
}

//! Azimuth columns of the footprint (with wrap-around), for grids of `count` columns from `a_min` by `inc`.
//! Sets fp.unclamped when the columns needed no clamping.
//! `rho_c`: the distance of the box's centre from the sensor's z axis, std::hypot of its x and y.
template <std::size_t N>
void azimuth_rects(const std::array<Corner, N>& c, double rho_c, double half_diagonal, double a_min, double inc,
                   int count, int v0, int v1, Footprint& fp) {
  fp.unclamped = false;
  if (rho_c <= half_diagonal + 1e-9) {  // the z axis may pass through the box: all azimuths
    fp.inside_grid = false;
    fp.rects[0] = Rect{0, count - 1, v0, v1};
    return;
  }
  // The box does not meet the z axis, so it spans less than π of azimuth: relative to corner 0, every corner's
  // azimuth lies in (−π, π) and their min and max bound the box's azimuths.
  const double a_ref = c[0].u;
  double dlo = 0.0, dhi = 0.0;
  for (const Corner& k : c) {
    const double d = wrap_pi(k.u - a_ref);
    dlo = std::min(dlo, d), dhi = std::max(dhi, d);
  }
  double start = fmod_two_pi(a_ref + dlo - a_min);
  if (start < 0) start += kTwoPi;
  const double u_lo = start / inc, u_hi = (start + dhi - dlo) / inc;
  const double period = kTwoPi / inc;
  const int a = static_cast<int>(std::floor(u_lo - kUvPad)), b = static_cast<int>(std::ceil(u_hi + kUvPad));
  // Columns all round (a 360° lidar): a footprint across the seam is bracketed by the columns on both sides of it.
  const bool full_turn = count * inc >= kTwoPi - 1e-9;
  const bool columns_inside = full_turn || (a >= 0 && b <= count - 1);
  fp.inside_grid = fp.inside_grid && columns_inside;
  fp.rects[0] = Rect{std::max(a, 0), std::min(b, count - 1), v0, v1};
  if (b > period - 1.0) {  // reaches past a full turn: the grid's first columns
    fp.rects[1] = Rect{std::max(0, static_cast<int>(std::floor(u_lo - period - kUvPad))),
                       std::min(count - 1, static_cast<int>(std::ceil(u_hi - period + kUvPad))), v0, v1};
  } else if (a < 0) {  // starts before the first column: the last columns, one turn on
    fp.rects[1] = Rect{std::max(0, static_cast<int>(std::floor(u_lo + period - kUvPad))), count - 1, v0, v1};
  }
  fp.unclamped = columns_inside && (full_turn || fp.rects[1].empty());
}

inline double distance_to_box(const Vec3& p, const Box& box) {
  return (p.cwiseMax(box.min).cwiseMin(box.max) - p).norm();
}

//! The elevations (least, greatest) of a box of heights [zmin, zmax] whose horizontal distance from a lidar's
//! axis lies in [rho_lo, rho_max]: atan2 at its extreme corners.
inline std::pair<double, double> elevation_range(double zmin, double zmax, double rho_lo, double rho_max) {
  return {zmin <= 0.0 ? std::atan2(zmin, rho_lo) : std::atan2(zmin, rho_max),
          zmax >= 0.0 ? std::atan2(zmax, rho_lo) : std::atan2(zmax, rho_max)};
}

//! The rows (first, last; unclamped) that a box of heights [zmin, zmax] and horizontal distances [rho_lo,
//! rho_max] from a lidar's axis can meet, padded by kUvPad: the bracket for a box that may hold the axis
//! (rho_lo = 0), where ElevationRows' thresholds do not apply.
inline void atan2_rows(double zmin, double zmax, double rho_lo, double rho_max, double e_min, double e_inc, int& first,
                       int& last) {
  const auto [e_lo, e_hi] = elevation_range(zmin, zmax, rho_lo, rho_max);
  first = static_cast<int>(std::floor((e_lo - e_min) / e_inc - kUvPad));
  last = static_cast<int>(std::ceil((e_hi - e_min) / e_inc + kUvPad));
}

//! `half_diagonal`: half the box's diagonal [m].
inline Footprint scanner_footprint(const Frame& frame, const std::array<Corner, 8>& c, const Box& box,
                                   double half_diagonal) {
  Footprint fp;
  double zmin = c[0].p.z(), zmax = c[0].p.z();
  for (const Corner& k : c) zmin = std::min(zmin, k.p.z()), zmax = std::max(zmax, k.p.z());
  if (frame.planar && (zmin > kPlanePad || zmax < -kPlanePad)) return fp;  // off the scan plane
  double dfar = 0.0, rho_max = 0.0;
  Vec3 centre = Vec3::Zero();
  for (const Corner& k : c) {
    dfar = std::max(dfar, k.p.squaredNorm());
    rho_max = std::max(rho_max, k.p.x() * k.p.x() + k.p.y() * k.p.y());
    centre += k.p;
  }
  rho_max = std::sqrt(rho_max);
  centre /= 8.0;
  fp.far = std::sqrt(dfar);
  fp.near = distance_to_box(frame.origin_base, box);
  const double rho_c = std::hypot(centre.x(), centre.y());
  if (frame.planar) {
    const auto& laser = std::get<sensor::LaserScanner>(frame.sensor.model);
    azimuth_rects(c, rho_c, half_diagonal, laser.angle_min, laser.angle_increment, laser.count, 0, 0, fp);
    fp.inside_grid = false;  // a plane of rays never covers a voxel
    return fp;
  }
  const auto& lidar = std::get<sensor::Lidar>(frame.sensor.model);
  // Elevation bounds: z is exact at the corners; the distance from the z axis is bounded below via the centre.
  const double rho_lo = std::max(0.0, rho_c - half_diagonal);
  const auto [e_lo, e_hi] = elevation_range(zmin, zmax, rho_lo, rho_max);
  bool rows_inside = true;
  const auto [v0, v1] =
      bracket((e_lo - lidar.elevation_min) / lidar.elevation_increment,
              (e_hi - lidar.elevation_min) / lidar.elevation_increment, lidar.elevation_count, rows_inside);
  if (v0 > v1) return fp;
  fp.inside_grid = rows_inside;
  azimuth_rects(c, rho_c, half_diagonal, lidar.azimuth_min, lidar.azimuth_increment, lidar.azimuth_count, v0, v1, fp);
  fp.unclamped = fp.unclamped && rows_inside;
  return fp;
}

inline Footprint footprint(const Frame& frame, const std::array<Corner, 8>& c, const Box& box) {
  if (frame.camera) return camera_footprint(frame, c);
  return scanner_footprint(frame, c, box, 0.5 * (box.max - box.min).norm());
}

// ---- the hierarchy: nodes of cells [a, b] settled whole when their footprint decides every voxel alike ----

inline Box cells_box(const Lattice& lattice, const Vec3i& a, const Vec3i& b) {
  const double r = lattice.resolution();
  return Box{a.cast<double>() * r, (b + Vec3i::Ones()).cast<double>() * r};
}

//! False when the node's cells surely hold no member of config.restrict_to (never when it is empty).
inline bool has_member(const Frame& frame, const Vec3i& a, const Vec3i& b) {
  return frame.restriction.may_hold(frame.lattice, a - frame.lattice.min_cell(), b - frame.lattice.min_cell());
}

// ---- defined in projection_nodes.cpp and projection_lidar.cpp ----

//! Settles the node [a, b] whole when its footprint decides every one of its voxels as classify_voxel would
//! (up to that voxel's own, narrower footprint, which can only be more decided). Returns false otherwise.
bool settle_node(const Frame& frame, const Footprint& fp, const Lanes& q, const Vec3i& a, const Vec3i& b,
                 const Box& box, const Out& out);
//! Classifies the cells [a, b]: settled whole when the node's lanes decide them alike, else split. `bound`: the lanes
//! of the enclosing node (cameras only; null: none), which may decide without the node's own query (bound_decides).
void classify_node(const Frame& frame, const Vec3i& a, const Vec3i& b, const Out& out, const Lanes* bound = nullptr);
//! Whether the lidar's z axis is B's z axis exactly (its pose rotates about z only).
bool upright(const Isometry3& T_base_sensor);
//! An upright lidar's sets, column by column of the cells [lo, hi].
void classify_lidar_columns(const Frame& frame, const PreparedTable& table, const Vec3i& lo, const Vec3i& hi,
                            const Out& out);
//! A lidar that is not upright, by blocks of 4³ cells over [lo, hi], then voxel by voxel.
void classify_lidar_voxels(const Frame& frame, const PreparedTable& table, const Vec3i& lo, const Vec3i& hi,
                           const Out& out);

}  // namespace closerange::classify::projection_parts
