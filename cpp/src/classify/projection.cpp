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

namespace closerange::classify {
namespace {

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
uint16_t quantize(double f) {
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

//! out[i] = min(a[i], b[i], c[i], d[i]) for i < n (one row of a table level).
CLOSERANGE_SIMD_CLONES
void min4(int16_t* __restrict out, const int16_t* __restrict a, const int16_t* __restrict b,
          const int16_t* __restrict c, const int16_t* __restrict d, std::size_t n) {
  for (std::size_t i = 0; i < n; ++i) out[i] = std::min(std::min(a[i], b[i]), std::min(c[i], d[i]));
}

//! One row of a table level from two rows of the level below (RayTable::build): out[i] for i in [0, n) is the min
//! of the windows a, b (row a, `shift` entries on) and c, d (row c, the same), each where it exists. Entry i of
//! the output is entry i − lead of rows a and c; b and d exist from i = lead − shift on, and until i = mid.
void double_row(int16_t* out, const int16_t* a, const int16_t* c, std::size_t shift, std::size_t lead, std::size_t mid,
                std::size_t n) {
  const std::size_t from_b = lead > shift ? lead - shift : 0;
  std::fill(out, out + from_b, kNoRayEntry);  // every window there lies before the grid
  if (lead > from_b) {                        // only b and d
    const std::size_t j = from_b + shift - lead;
    min4(out + from_b, a + j, c + j, a + j, c + j, lead - from_b);
  }
  if (mid > lead) min4(out + lead, a, a + shift, c, c + shift, mid - lead);
  if (n > mid) min4(out + mid, a + (mid - lead), c + (mid - lead), a + (mid - lead), c + (mid - lead), n - mid);
}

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
  void build(int16_t* storage, std::vector<int16_t>& scratch) const {
    if (levels_ <= 1) return;
    int16_t* slot_a = storage + level0_size_;  // level min_level
    int16_t* slot_b = nullptr;                 // level min_level + 1, or scratch
    if (levels_ > min_level_ + 1) {
      slot_b = slot_a + level_size_;
    } else if (min_level_ > 1) {
      scratch.resize(level_size_);
      slot_b = scratch.data();
    }
    // The level below k's slot: level j lives in slot_a when min_level − j is even, else in slot_b (so that
    // min_level lands in slot_a); levels above min_level in their own slots.
    auto slot = [&](int j) -> int16_t* {
      if (j > min_level_) return slot_a + std::size_t(j - min_level_) * level_size_;
      return (min_level_ - j) % 2 == 0 ? slot_a : slot_b;
    };
    const std::size_t row = 4 * std::size_t(stride_), n = row;
    const std::vector<int16_t> neutral(row, kNoRayEntry);  // a row of the level below outside the grid
    for (int k = 1; k < levels_; ++k) {
      const int su = 1 << (k - 1), sv = k <= kv_ ? 1 << (k - 1) : 0;
      int16_t* next = slot(k);
      // The level below: level 0 unpadded (its rows 4·width entries, windows from column 0), else padded.
      const int16_t* prev = k == 1 ? storage : slot(k - 1);
      const int prev_pad = k == 1 ? 0 : pad_;
      const std::size_t prev_row = k == 1 ? 4 * std::size_t(width_) : row;
      // Output column u at entry 4·(u + pad); the level below's from u = −prev_pad (its entry 0). b and d (at
      // u + su) lie inside the grid up to u = width − 1 − su.
      const std::size_t lead = 4 * std::size_t(pad_ - prev_pad);
      const std::size_t mid = std::max(lead, 4 * std::size_t(std::max(0, pad_ + width_ - su)));
      auto prev_at = [&](int v) -> const int16_t* {
        if (v < -prev_pad || v >= height_) return neutral.data();  // a window wholly outside the grid
        return prev + std::size_t(v + prev_pad) * prev_row;
      };
      for (int v = -pad_; v < height_; ++v) {
        double_row(next + std::size_t(v + pad_) * row, prev_at(v), prev_at(v + sv), 4 * std::size_t(su), lead, mid, n);
      }
    }
  }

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

//! Level 0 of the table: per ray its free end f floored to whole millimetres in the lane of its hidden kind, and
//! 65535 − f in lane 3 (detail::ray_span's semantics, computed branch-free in two passes that vectorise). On the
//! way, the frame's obstacle points as detail::obstacle_points makes them (their rays ascending and values, from
//! the same comparisons), appended to `point_ray` and `point_value` chunk by chunk (no zero-filled room for them, no
//! count of the obstacle rays beforehand: a recycled table's vectors keep their capacity).
CLOSERANGE_SIMD_CLONES
void fill_level0(const filter::LabelledRays& rays, double rmin, double rmax, sensor::InvalidPolicy policy,
                 const sensor::NoiseModel& noise, int16_t* table, std::vector<uint32_t>& point_ray,
                 std::vector<double>& point_value) {
  // A no return's span depends on the policy alone: made once.
  const detail::RaySpan no_return =
      detail::ray_span(filter::RayLabel::none, std::numeric_limits<float>::quiet_NaN(), rmin, rmax, policy, noise);
  const int32_t no_return_f = quantize(no_return.free_end);
  const auto no_return_kind = static_cast<int32_t>(no_return.hidden);
  const std::size_t n = rays.label.size();
  constexpr double kLowest = std::numeric_limits<double>::lowest();
  const double nk = noise.k, s0 = noise.s0, s1 = noise.s1, s2 = noise.s2;
  constexpr std::size_t kChunk = 512;
  alignas(32) std::array<int32_t, kChunk> f, kind;
  alignas(32) std::array<int16_t, kChunk> lane0, lane1, lane2, lane3;
  alignas(32) std::array<double, kChunk> value_used;
  alignas(32) std::array<uint8_t, kChunk> point;
  std::array<uint32_t, kChunk + 1> chunk_ray;  // the chunk's points, and the spare place
  std::array<double, kChunk + 1> chunk_value;
  constexpr auto kObstacle = static_cast<uint8_t>(filter::RayLabel::obstacle);
  for (std::size_t begin = 0; begin < n; begin += kChunk) {
    const std::size_t len = std::min(kChunk, n - begin);
    const float* __restrict raw = rays.range.value.data() + begin;
    const auto* __restrict label = reinterpret_cast<const uint8_t*>(rays.label.data() + begin);
    for (std::size_t i = 0; i < len; ++i) {
      // As ray_span: a measured ray's value clamped to range_min, its free end the noise margin before it.
      const double value = raw[i];
      // finite and within range_max (NaN fails both comparisons, ±∞ one of them)
      const bool measured = (label[i] != 0) & (value <= rmax) & (value >= kLowest);
      // std::max(value, rmin) and NoiseModel::margin spelled out (calls would not inline into this clone)
      const double m = value < rmin ? rmin : value;
      const double fe = m - nk * (s0 + s1 * m + s2 * m * m);
      // quantize(), branch-free: NaN and f ≤ 0 give 0, truncation = floor for f > 0.
      double mm = fe * 1000.0;
      mm = mm > 0.0 ? mm : 0.0;
      mm = mm < 65534.0 ? mm : 65534.0;
      f[i] = measured ? static_cast<int32_t>(mm) : no_return_f;
      // The lane of the hidden kind: obstacle (1) → 0, robot (2) → 1, floor (3) and anything else → 2.
      int32_t lab = label[i];
      lab = lab < 3 ? lab : 3;
      kind[i] = measured ? lab - 1 : no_return_kind;
      // An obstacle point (detail::obstacle_points): labelled obstacle, finite, within range_max; its value m.
      value_used[i] = m;
      point[i] = static_cast<uint8_t>(measured & (label[i] == kObstacle));
    }
    // Compacted: every ray labelled obstacle written at the next free place, kept when it is a point (at most one
    // write past the points, into the spare place). Labels come in runs (surfaces): the test predicts well.
    std::size_t points = 0;
    for (std::size_t i = 0; i < len; ++i) {
      if (label[i] != kObstacle) continue;
      chunk_ray[points] = static_cast<uint32_t>(begin + i);
      chunk_value[points] = value_used[i];
      points += point[i];
    }
    point_ray.insert(point_ray.end(), chunk_ray.data(), chunk_ray.data() + points);
    point_value.insert(point_value.end(), chunk_value.data(), chunk_value.data() + points);
    for (std::size_t i = 0; i < len; ++i) {
      const int32_t entry = f[i] - 32768, k = kind[i];
      lane0[i] = static_cast<int16_t>(k == 0 ? entry : int32_t{kNoRayEntry});
      lane1[i] = static_cast<int16_t>(k == 1 ? entry : int32_t{kNoRayEntry});
      lane2[i] = static_cast<int16_t>(k == 2 ? entry : int32_t{kNoRayEntry});
      lane3[i] = static_cast<int16_t>(32767 - f[i]);
    }
    int16_t* __restrict out = table + 4 * begin;
    for (std::size_t i = 0; i < len; ++i) {
      out[4 * i + 0] = lane0[i], out[4 * i + 1] = lane1[i], out[4 * i + 2] = lane2[i], out[4 * i + 3] = lane3[i];
    }
  }
}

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

bool crossed_bit(const uint64_t* bits, std::size_t index) { return (bits[index >> 6] >> (index & 63)) & 1; }

//! The rays that a box may meet, and its interval of ray parameter.
struct Footprint {
  std::array<Rect, 2> rects{Rect{0, -1, 0, -1}, Rect{0, -1, 0, -1}};  //!< the second for azimuth wrap-around
  bool unclamped = false;        //!< its footprint needed no clamping to the grid: every part of the box has rays
  bool inside_grid = false;      //!< bracketed by rays of the grid on every side (strict free space)
  double near = 0.0, far = 0.0;  //!< the box's interval of ray parameter (z or distance) [m]
};

//! True when ray (u, v) crosses the cell (shrunk) past range_min; the ray's free end is beyond the cell.
bool ray_crosses(const Frame& frame, const Box& cell_box, int u, int v) {
  const Vec3 dir = frame.T_base_sensor.linear() * detail::ray_direction(frame.sensor.model, u, v);
  const Box shrunk{cell_box.min.array() + kCrossShrink, cell_box.max.array() - kCrossShrink};
  double t0 = 0.0, t1 = 0.0;
  if (!detail::clip_to_box(frame.origin_base, dir, shrunk, t0, t1)) return false;
  return t1 > t0 && t1 > frame.range_min + kCrossShrink;
}

//! ray_crosses for the ray of direction `dir` in B (of unit length).
bool ray_crosses_dir(const Frame& frame, const Box& cell_box, const Vec3& dir) {
  const Box shrunk{cell_box.min.array() + kCrossShrink, cell_box.max.array() - kCrossShrink};
  double t0 = 0.0, t1 = 0.0;
  if (!detail::clip_to_box(frame.origin_base, dir, shrunk, t0, t1)) return false;
  return t1 > t0 && t1 > frame.range_min + kCrossShrink;
}

//! True when the cell, inside the grid and past range_min, is surely crossed (past range_min) by the ray nearest
//! its projected centre.
bool surely_crossed(const Frame& frame, const Footprint& fp, const Box& box) {
  return fp.inside_grid && frame.cross_distance > 0.0 && fp.near >= frame.range_min &&
         detail::max_corner_distance(frame.origin_base, box) < frame.cross_distance;
}

//! Finds one ray of the footprint that crosses the cell: first the ray nearest the projected centre.
bool some_ray_crosses(const Frame& frame, const Footprint& fp, const Box& cell_box) {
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
Lanes query_footprint(const Frame& frame, const Footprint& fp) {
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
bool bound_decides(const Lanes& bound, const Footprint& fp, double far_mm) {
  if (fp.rects[0].empty()) return false;
  if (bound.min_all() > far_mm) return true;  // every ray passes beyond: o, r, u false
  int kinds = 0;
  for (int h = 0; h < 3; ++h) kinds += bound.v[h] != kNoRay;
  return kinds == 1 && bound.max_all() <= far_mm && far_mm < kNoRay;  // one kind, all of it ends before the far
}

//! Classifies one voxel, `cell`, given its footprint; writes its sets. (Its box only made when F needs it.)
//! `bound`: an enclosing node's lanes (null: none), used instead of the voxel's own when they decide alike
//! (bound_decides).
void classify_voxel(const Frame& frame, const Footprint& fp, const Vec3i& cell, std::size_t index, const Out& out,
                    const Lanes* bound = nullptr) {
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
std::pair<int, int> bracket(double lo, double hi, int n, bool& inside) {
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

Corner make_corner(const Frame& frame, const Vec3& p_sensor) {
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
Footprint camera_footprint_of(const Frame& frame, double zmin, double zmax, double umin, double umax, double vmin,
                              double vmax) {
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
Footprint camera_footprint_at(const Frame& frame, const Corner* c, const int* at) {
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

Footprint camera_footprint(const Frame& frame, const std::array<Corner, 8>& c) {
  return camera_footprint_at(frame, c.data(), nullptr);
}

//! std::fmod(x, 2π) bit for bit, cheaply for x in [−2π, 4π) (fmod is exact; so is x − 2π there, by Sterbenz).
double fmod_two_pi(double x) {
  if (x >= 0.0 && x < kTwoPi) return x;
  if (x >= kTwoPi && x < 2.0 * kTwoPi) return x - kTwoPi;
  if (x < 0.0 && x > -kTwoPi) return x;
  return std::fmod(x, kTwoPi);
}

double wrap_pi(double a) {  // into [-π, π)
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

double distance_to_box(const Vec3& p, const Box& box) { return (p.cwiseMax(box.min).cwiseMin(box.max) - p).norm(); }

//! The elevations (least, greatest) of a box of heights [zmin, zmax] whose horizontal distance from a lidar's
//! axis lies in [rho_lo, rho_max]: atan2 at its extreme corners.
std::pair<double, double> elevation_range(double zmin, double zmax, double rho_lo, double rho_max) {
  return {zmin <= 0.0 ? std::atan2(zmin, rho_lo) : std::atan2(zmin, rho_max),
          zmax >= 0.0 ? std::atan2(zmax, rho_lo) : std::atan2(zmax, rho_max)};
}

//! The rows (first, last; unclamped) that a box of heights [zmin, zmax] and horizontal distances [rho_lo,
//! rho_max] from a lidar's axis can meet, padded by kUvPad: the bracket for a box that may hold the axis
//! (rho_lo = 0), where ElevationRows' thresholds do not apply.
void atan2_rows(double zmin, double zmax, double rho_lo, double rho_max, double e_min, double e_inc, int& first,
                int& last) {
  const auto [e_lo, e_hi] = elevation_range(zmin, zmax, rho_lo, rho_max);
  first = static_cast<int>(std::floor((e_lo - e_min) / e_inc - kUvPad));
  last = static_cast<int>(std::ceil((e_hi - e_min) / e_inc + kUvPad));
}

//! `half_diagonal`: half the box's diagonal [m].
Footprint scanner_footprint(const Frame& frame, const std::array<Corner, 8>& c, const Box& box, double half_diagonal) {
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

Footprint footprint(const Frame& frame, const std::array<Corner, 8>& c, const Box& box) {
  if (frame.camera) return camera_footprint(frame, c);
  return scanner_footprint(frame, c, box, 0.5 * (box.max - box.min).norm());
}

// ---- the hierarchy: nodes of cells [a, b] settled whole when their footprint decides every voxel alike ----

Box cells_box(const Lattice& lattice, const Vec3i& a, const Vec3i& b) {
  const double r = lattice.resolution();
  return Box{a.cast<double>() * r, (b + Vec3i::Ones()).cast<double>() * r};
}

//! False when the node's cells surely hold no member of config.restrict_to (never when it is empty).
bool has_member(const Frame& frame, const Vec3i& a, const Vec3i& b) {
  return frame.restriction.may_hold(frame.lattice, a - frame.lattice.min_cell(), b - frame.lattice.min_cell());
}

//! A camera's nodes of at most this many cells per axis are classified voxel by voxel (after the node's own try),
//! sharing their vertices: wider than a scanner's kLeafExtent, since a camera voxel's footprint is cheap and most
//! voxels of a leaf are decided by the leaf's lanes (classify_voxel's bound). Measured, callgrind of the bench's
//! camera frame (box and ball) at 0.10 / 0.05 / 0.02 m: 2 → 4 cells: 11.2 / 30.9 / 201.5 → 10.0 / 25.6 / 174.7 M
//! instructions (6 cells: 10.2 / 26.3 / 167.8, 8: 11.0 / 31.1 / 177.2), the same sets.
constexpr int kCameraLeafExtent = 4;

int leaf_extent(const Frame& frame) { return frame.camera != nullptr ? kCameraLeafExtent : kLeafExtent; }

//! Classifies the cells [a, b] (at most kV − 1 per axis) one by one, sharing their corners. `bound`: the lanes of a
//! node holding them, or null (classify_voxel).
template <int kV>
void classify_cells(const Frame& frame, const Vec3i& a, const Vec3i& b, const Out& out, const Lanes* bound) {
  const Lattice& lattice = frame.lattice;
  const double res = lattice.resolution();
  const Vec3i e = b - a + Vec3i::Ones();
  std::array<Corner, kV * kV * kV> vertex;
  const Vec3 start = frame.T_sensor_base * (a.cast<double>() * res);
  const Vec3 sx = frame.T_sensor_base.linear().col(0) * res, sy = frame.T_sensor_base.linear().col(1) * res,
             sz = frame.T_sensor_base.linear().col(2) * res;
  // Scanners: a vertex's azimuth (an atan2) only once a cell needs it; a planar scanner's cells off its plane, which
  // no ray meets (scanner_footprint's test on the corners' z), need none.
  const bool lazy = frame.camera == nullptr;
  std::array<bool, kV * kV * kV> ready{};
  for (int k = 0; k <= e.z(); ++k)
    for (int j = 0; j <= e.y(); ++j)
      for (int i = 0; i <= e.x(); ++i) {
        const Vec3 p = start + i * sx + j * sy + k * sz;
        vertex[(k * kV + j) * kV + i] = lazy ? Corner{p} : make_corner(frame, p);
      }
  const Members& members = frame.restriction.members;
  std::array<Corner, 8> corners;
  for (int k = 0; k < e.z(); ++k)
    for (int j = 0; j < e.y(); ++j)
      for (int i = 0; i < e.x(); ++i) {
        const Vec3i cell = a + Vec3i(i, j, k);
        const std::size_t index = lattice.index(cell);
        if (!members(index)) continue;
        std::array<int, 8> at;
        for (int c = 0; c < 8; ++c) at[c] = ((k + (c >> 2)) * kV + j + ((c >> 1) & 1)) * kV + i + (c & 1);
        if (frame.camera) {  // the footprint from the shared vertices in place, without copying corners
          classify_voxel(frame, camera_footprint_at(frame, vertex.data(), at.data()), cell, index, out, bound);
          continue;
        }
        if (frame.planar) {
          double zmin = vertex[at[0]].p.z(), zmax = zmin;
          for (int c = 1; c < 8; ++c)
            zmin = std::min(zmin, vertex[at[c]].p.z()), zmax = std::max(zmax, vertex[at[c]].p.z());
          if (zmin > kPlanePad || zmax < -kPlanePad) continue;  // off the scan plane: no ray, no set
        }
        for (int c = 0; c < 8; ++c) {
          if (lazy && !ready[at[c]]) {
            // An upright scanner's vertex above or below one already made has its x, y bit for bit (the z step has
            // zero x and y), so its azimuth.
            const int other = at[c] + ((c >> 2) ? -kV * kV : kV * kV);
            if (frame.upright && ready[other]) {
              vertex[at[c]].u = vertex[other].u;
            } else {
              vertex[at[c]] = make_corner(frame, vertex[at[c]].p);
            }
            ready[at[c]] = true;
          }
          corners[c] = vertex[at[c]];
        }
        const Box cell_box = lattice.cell_box(cell);
        classify_voxel(frame, footprint(frame, corners, cell_box), cell, index, out);
      }
}

//! classify_cells for a camera: each cell's footprint from the min and max of its corners' u, v and z grouped by
//! rows, each vertex's four along a row of cells (its (j, k) square) taken once and two neighbours' combined per
//! cell, instead of eight corners per cell (min and max are exact: the same footprints). Frame::settle false (the
//! reference): camera_footprint_at of each cell's corners.
template <int kV>
void classify_camera_cells(const Frame& frame, const Vec3i& a, const Vec3i& b, const Out& out, const Lanes* bound) {
  if (!frame.settle) {
    classify_cells<kV>(frame, a, b, out, bound);
    return;
  }
  const Lattice& lattice = frame.lattice;
  const double res = lattice.resolution();
  const Vec3i e = b - a + Vec3i::Ones();
  std::array<Corner, kV * kV * kV> vertex;
  const Vec3 start = frame.T_sensor_base * (a.cast<double>() * res);
  const Vec3 sx = frame.T_sensor_base.linear().col(0) * res, sy = frame.T_sensor_base.linear().col(1) * res,
             sz = frame.T_sensor_base.linear().col(2) * res;
  for (int k = 0; k <= e.z(); ++k)
    for (int j = 0; j <= e.y(); ++j)
      for (int i = 0; i <= e.x(); ++i)
        vertex[(k * kV + j) * kV + i] = make_corner(frame, start + i * sx + j * sy + k * sz);
  const Members& members = frame.restriction.members;
  //! Per vertex i of a row: the min and max over its square's 4 vertices. (u, v NaN where z ≤ 1e-9: read only for
  //! cells whose corners all lie in front, whose squares hold no such vertex.)
  struct Square {
    double zlo, zhi, ulo, uhi, vlo, vhi;
  };
  std::array<Square, kV> square;
  for (int k = 0; k < e.z(); ++k)
    for (int j = 0; j < e.y(); ++j) {
      for (int i = 0; i <= e.x(); ++i) {
        const Corner& c0 = vertex[(k * kV + j) * kV + i];
        const Corner& c1 = vertex[(k * kV + j + 1) * kV + i];
        const Corner& c2 = vertex[((k + 1) * kV + j) * kV + i];
        const Corner& c3 = vertex[((k + 1) * kV + j + 1) * kV + i];
        Square& q = square[static_cast<std::size_t>(i)];
        q.zlo = std::min(std::min(c0.p.z(), c1.p.z()), std::min(c2.p.z(), c3.p.z()));
        q.zhi = std::max(std::max(c0.p.z(), c1.p.z()), std::max(c2.p.z(), c3.p.z()));
        q.ulo = std::min(std::min(c0.u, c1.u), std::min(c2.u, c3.u));
        q.uhi = std::max(std::max(c0.u, c1.u), std::max(c2.u, c3.u));
        q.vlo = std::min(std::min(c0.v, c1.v), std::min(c2.v, c3.v));
        q.vhi = std::max(std::max(c0.v, c1.v), std::max(c2.v, c3.v));
      }
      for (int i = 0; i < e.x(); ++i) {
        const Vec3i cell = a + Vec3i(i, j, k);
        const std::size_t index = lattice.index(cell);
        if (!members(index)) continue;
        const Square &l = square[static_cast<std::size_t>(i)], &r = square[static_cast<std::size_t>(i) + 1];
        const Footprint fp =
            camera_footprint_of(frame, std::min(l.zlo, r.zlo), std::max(l.zhi, r.zhi), std::min(l.ulo, r.ulo),
                                std::max(l.uhi, r.uhi), std::min(l.vlo, r.vlo), std::max(l.vhi, r.vhi));
        classify_voxel(frame, fp, cell, index, out, bound);
      }
    }
}

//! classify_cells of the cells [a, b], at most leaf_extent per axis (the vertex arrays sized to it).
void classify_leaf(const Frame& frame, const Vec3i& a, const Vec3i& b, const Out& out, const Lanes* bound = nullptr) {
  if (frame.camera != nullptr) {
    classify_camera_cells<kCameraLeafExtent + 1>(frame, a, b, out, bound);
  } else {
    classify_cells<kLeafExtent + 1>(frame, a, b, out, bound);
  }
}

//! How settle_all writes F.
enum class SettleFree { none, all, crossed };

//! Writes one verdict for every cell of [a, b] (members of restrict_to; for a planar scanner those its plane meets):
//! `hidden` (may be null), V when `in_view`, F per `free` (crossed: where Frame::crossed has the cell's bit).
void settle_all(const Frame& frame, const Vec3i& a, const Vec3i& b, uint64_t* hidden, bool in_view, SettleFree free,
                const Out& out) {
  const Lattice& lattice = frame.lattice;
  const Members& members = frame.restriction.members;
  const double res = lattice.resolution();
  uint64_t* V = in_view ? out.V : nullptr;
  uint64_t* F = free == SettleFree::all ? out.F : nullptr;
  const std::size_t len = static_cast<std::size_t>(b.x() - a.x() + 1);
  // Planar scanner: the cell of centre c meets the plane z = 0 (sensor frame) when |z(c)| ≤ (r/2)·|n|₁.
  const Vec3 n = frame.T_sensor_base.linear().row(2).transpose();
  const double reach = 0.5 * res * n.cwiseAbs().sum() + kPlanePad;
  const double z0 = frame.T_sensor_base.translation().z();
  for (int z = a.z(); z <= b.z(); ++z)
    for (int y = a.y(); y <= b.y(); ++y) {
      const std::size_t i0 = lattice.index(Vec3i(a.x(), y, z));
      // The row's cells [i0, i0 + len) a word at a time: the bits of its cells that get the verdict.
      for (std::size_t x = 0; x < len;) {
        const std::size_t i = i0 + x, w = i >> 6, off = i & 63, count = std::min<std::size_t>(64 - off, len - x);
        uint64_t bits = members.run(i, count);
        if (frame.planar) {
          uint64_t meets = 0;
          for (std::size_t k = 0; k < count; ++k) {
            const Vec3 c = Vec3(static_cast<double>(a.x() + static_cast<int>(x + k)) + 0.5, y + 0.5, z + 0.5) * res;
            meets |= static_cast<uint64_t>(std::abs(n.dot(c) + z0) <= reach) << k;
          }
          bits &= meets;
        }
        bits <<= off;
        if (hidden) hidden[w] |= bits;
        if (V) V[w] |= bits;
        if (F) F[w] |= bits;
        if (free == SettleFree::crossed) out.F[w] |= bits & frame.crossed[w];
        x += count;
      }
    }
}

//! Settles the node [a, b] whole when its footprint decides every one of its voxels as classify_voxel would
//! (up to that voxel's own, narrower footprint, which can only be more decided). Returns false otherwise.
bool settle_node(const Frame& frame, const Footprint& fp, const Lanes& q, const Vec3i& a, const Vec3i& b,
                 const Box& box, const Out& out) {
  if (!fp.unclamped) return false;  // some voxels may have no rays at all
  // V: alike when the node lies wholly inside or wholly outside [range_min, range_max].
  bool in_view;
  if (fp.near >= frame.range_min - kFarPad && fp.far <= frame.range_max + kFarPad) {
    in_view = true;
  } else if (fp.far < frame.range_min - kFarPad || fp.near > frame.range_max + kFarPad) {
    in_view = false;
  } else {
    return false;
  }
  // Hidden: every ray of the footprint is of one kind and ends its free part before the node's nearest point,
  // so that every voxel's rays (some, all of that kind) reach it.
  int kinds = 0, kind = 0;
  for (int h = 0; h < 3; ++h)
    if (q.v[h] != kNoRay) ++kinds, kind = h;
  if (kinds == 1 && q.max_all() <= fp.near * 1000.0) {
    uint64_t* hidden = kind == 0 ? out.O : kind == 1 ? out.R : out.U;
    settle_all(frame, a, b, hidden, in_view, SettleFree::none, out);
    return true;
  }
  // Free: every ray of the footprint passes beyond the node's farthest point.
  if (q.min_all() > (fp.far + kFarPad) * 1000.0) {
    SettleFree free = SettleFree::none;
    if (in_view) {
      const bool strict = frame.config.free_space == FreeSpace::strict;
      const bool may_free = !frame.planar || !strict;
      if (may_free) {
        // Every voxel is then free exactly when a ray crosses it: settle when that is sure for all, or (scanners)
        // known cell by cell. The node inside the grid and the range: so is each of its voxels.
        const bool ranged = !strict || (fp.near >= frame.range_min && fp.far <= frame.range_max);
        if (!ranged) return false;
        if (frame.crossed != nullptr) {
          if (strict && !fp.inside_grid) return false;
          free = SettleFree::crossed;
        } else {
          if (!surely_crossed(frame, fp, box)) return false;
          free = SettleFree::all;
        }
      }
    }
    settle_all(frame, a, b, nullptr, in_view, free, out);
    return true;
  }
  return false;
}

//! Classifies the cells [a, b]: settled whole when the node's lanes decide them alike, else split. `bound`: the lanes
//! of the enclosing node (cameras only; null: none), which may decide without the node's own query (bound_decides).
void classify_node(const Frame& frame, const Vec3i& a, const Vec3i& b, const Out& out, const Lanes* bound = nullptr) {
  if (!has_member(frame, a, b)) return;
  const Vec3i e = b - a + Vec3i::Ones();
  if (e.prod() == 1 || (e.maxCoeff() <= leaf_extent(frame) && (frame.camera == nullptr || !frame.settle))) {
    classify_leaf(frame, a, b, out, bound);
    return;
  }
  const Box box = cells_box(frame.lattice, a, b);
  std::array<Vec3, 8> p_sensor;
  for (int c = 0; c < 8; ++c) {
    const Vec3 p((c & 1 ? box.max : box.min).x(), ((c >> 1) & 1 ? box.max : box.min).y(),
                 (c >> 2 ? box.max : box.min).z());
    p_sensor[c] = frame.T_sensor_base * p;
  }
  if (frame.planar) {  // off the scan plane (scanner_footprint's test): no ray meets the node, before any atan2
    double zmin = p_sensor[0].z(), zmax = zmin;
    for (const Vec3& p : p_sensor) zmin = std::min(zmin, p.z()), zmax = std::max(zmax, p.z());
    if (zmin > kPlanePad || zmax < -kPlanePad) return;
  }
  std::array<Corner, 8> corners;
  for (int c = 0; c < 8; ++c) {
    // An upright scanner's upper corners have the lower ones' x, y bit for bit (the box's corners differ in B's z
    // only, whose sensor frame image has zero x and y), so their azimuths.
    if (frame.upright && c >= 4) {
      corners[c] = Corner{p_sensor[c], corners[c - 4].u, corners[c - 4].v};
    } else {
      corners[c] = make_corner(frame, p_sensor[c]);
    }
  }
  const Footprint fp = footprint(frame, corners, box);
  // The enclosing node's lanes first (a camera's node with rays): when they settle the node, or put every ray
  // beyond it (then its own lanes would not settle it either, and they serve its cells as well), no query.
  Lanes q;
  bool bounded = false;
  if (bound != nullptr && !fp.rects[0].empty()) {
    if (fp.unclamped && settle_node(frame, fp, *bound, a, b, box, out)) return;
    bounded = bound->min_all() > (fp.far + kFarPad) * 1000.0;
    if (bounded) q = *bound;
  }
  if (!bounded) {
    q = query_footprint(frame, fp);
    if (!q.any_ray()) return;  // no ray meets the node (behind, outside the view, off the plane)
    // Only O to find: a node whose obstacle rays all end their free part beyond it holds none (each voxel's rays
    // are among the node's, its far value at most the node's; a millimetre spare for rounding).
    if (frame.only_obstacles && frame.settle && q.v[0] > (fp.far + kFarPad) * 1000.0 + 1.0) return;
    if (frame.settle && settle_node(frame, fp, q, a, b, box, out)) return;
  }
  const Lanes* inner = frame.camera != nullptr && frame.settle ? &q : nullptr;  // the bound of its cells
  // A camera's leaf, tried whole first: many settle, saving their voxels' queries.
  if (e.maxCoeff() <= leaf_extent(frame)) {
    classify_leaf(frame, a, b, out, inner);
    return;
  }
  // Split every axis longer than one cell in halves; a camera's only those longer than half the longest, so
  // that its nodes stay near cubes down to the leaves (a box 2.2 m high and 5 m wide split on every axis gave leaves
  // of 4 × 4 × 1–2 cells, 12.5 voxels on average at 0.02 m: more vertices and footprints per voxel). Measured,
  // callgrind of the bench's camera frame (box and ball): 41.59 / 56.14 / 205.32 → 41.75 / 56.49 / 191.58 M
  // instructions at 0.10 / 0.05 / 0.02 m, the same sets (the verdicts do not depend on the nodes' shape).
  const Vec3i half = (e.array() / 2).matrix();
  const int longest = e.maxCoeff();
  for (int c = 0; c < 8; ++c) {
    Vec3i lo = a, hi = b;
    bool skip = false;
    for (int axis = 0; axis < 3; ++axis) {
      const bool upper = (c >> axis) & 1;
      if (e[axis] == 1 || (frame.camera != nullptr && 2 * e[axis] <= longest)) {
        skip = skip || upper;
      } else if (upper) {
        lo[axis] = a[axis] + half[axis];
      } else {
        hi[axis] = a[axis] + half[axis] - 1;
      }
    }
    if (!skip) classify_node(frame, lo, hi, out, inner);
  }
}

// ---- an upright lidar, column by column ----

//! m[c] = min(m[c], p[c]) for the 4 lanes of a table entry.
inline void min_lanes(int16_t* m, const int16_t* p) {
#if defined(__SSE2__)
  const __m128i a = _mm_loadl_epi64(reinterpret_cast<const __m128i*>(m));
  const __m128i b = _mm_loadl_epi64(reinterpret_cast<const __m128i*>(p));
  _mm_storel_epi64(reinterpret_cast<__m128i*>(m), _mm_min_epi16(a, b));
#else
  for (int c = 0; c < 4; ++c) m[c] = std::min(m[c], p[c]);
#endif
}

//! m[i] = min(m[i], p[i]) for i < n (vectorises; inlined, no clones: n is a few dozen).
inline void min_into(int16_t* __restrict m, const int16_t* __restrict p, std::size_t n) {
  for (std::size_t i = 0; i < n; ++i) m[i] = std::min(m[i], p[i]);
}

//! Whether the lidar's z axis is B's z axis exactly (its pose rotates about z only, as a mast-mounted lidar's and
//! odometry's do): a voxel's azimuths then depend on its (x, y) column alone, its elevations on that column's
//! distances from the axis and on its z.
bool upright(const Isometry3& T_base_sensor) {
  const auto& L = T_base_sensor.linear();
  return L(0, 2) == 0.0 && L(1, 2) == 0.0 && L(2, 0) == 0.0 && L(2, 1) == 0.0 && L(2, 2) == 1.0;
}

//! Conservative elevation rows of an upright lidar without atan2: row a's elevation θ_a = min + a·inc, and an
//! elevation e = atan2(z, ρ) (ρ > 0) lies at or above θ_a + δ exactly when ρ·tan(θ_a + δ) ≤ z. With δ at least
//! the footprint's pad (kUvPad rows) and far above the rounding of these products, the bracket [first, last] found
//! holds the rows that floor / ceil of (e − min) / inc with that pad would give (today's bracket), and may be wider.
class ElevationRows {
 public:
  explicit ElevationRows(const sensor::Lidar& lidar) : n_(lidar.elevation_count) {
    const double delta = 1e-6 * std::max(1.0, lidar.elevation_increment);
    constexpr double kInf = std::numeric_limits<double>::infinity();
    constexpr double kHalfPi = 0.5 * std::numbers::pi;
    up_.resize(static_cast<std::size_t>(n_) + 2), down_.resize(static_cast<std::size_t>(n_) + 2);
    for (int a = -1; a <= n_; ++a) {
      const double theta = lidar.elevation_min + a * lidar.elevation_increment;
      const double t_up = theta + delta, t_down = theta - delta;
      // Beyond ±π/2 (no elevation lies there): a test that never holds where holding would narrow the bracket.
      up_[static_cast<std::size_t>(a + 1)] = t_up >= kHalfPi ? kInf : t_up <= -kHalfPi ? -kInf : std::tan(t_up);
      down_[static_cast<std::size_t>(a + 1)] = t_down >= kHalfPi ? kInf : t_down <= -kHalfPi ? -kInf : std::tan(t_down);
    }
  }
  //! The largest row a in [−1, n] with θ_a + δ ≤ atan2(z, ρ) (−2: none), for ρ > 0; `a` is a starting guess.
  int floor_row(double z, double rho, int a) const {
    while (a + 1 <= n_ && rho * up_[static_cast<std::size_t>(a + 2)] <= z) ++a;
    while (a >= -1 && !(rho * up_[static_cast<std::size_t>(a + 1)] <= z)) --a;
    return a;
  }
  //! ceil_row(z, ρ, ·) == −1: the elevation lies below every row by δ.
  bool below_all(double z, double rho) const { return rho * down_[0] >= z; }
  //! floor_row(z, ρ, ·) == n: the elevation lies above every row by δ.
  bool above_all(double z, double rho) const { return rho * up_[static_cast<std::size_t>(n_) + 1] <= z; }
  //! The smallest row b in [−1, n] with θ_b − δ ≥ atan2(z, ρ) (n + 1: none), for ρ > 0; `b` is a starting guess.
  int ceil_row(double z, double rho, int b) const {
    while (b - 1 >= -1 && rho * down_[static_cast<std::size_t>(b)] >= z) --b;
    while (b <= n_ && !(rho * down_[static_cast<std::size_t>(b + 1)] >= z)) ++b;
    return b;
  }

  //! The thresholds of floor_row and ceil_row at distance ρ > 0 along a column: up[a + 1] = ρ·tan(θ_a + δ) and
  //! down[b + 1] = ρ·tan(θ_b − δ) for a, b in [−1, n], padded with +∞ (tests that do not hold) to n + 6 entries.
  void thresholds(double rho, double* up, double* down) const {
    for (std::size_t i = 0; i < up_.size(); ++i) up[i] = rho * up_[i], down[i] = rho * down_[i];
    for (std::size_t i = up_.size(); i < up_.size() + 4; ++i) up[i] = down[i] = kPadInf;
  }
  //! floor_row(z, ρ, a) for a at most the answer, on thresholds(ρ)'s `up`: three steps branch-free, then in turn.
  static int advance_floor(const double* up, double z, int a) {
    const auto at = [&](int row) { return up[static_cast<std::size_t>(row + 1)]; };
    const int c = int(at(a + 1) <= z) + int(at(a + 2) <= z) + int(at(a + 3) <= z);
    a += c;
    if (c == 3) {
      while (at(a + 1) <= z) ++a;  // +∞ past row n stops it
    }
    return a;
  }
  //! ceil_row(z, ρ, b) for b at most the answer, on thresholds(ρ)'s `down`.
  static int advance_ceil(const double* down, double z, int b) {
    const auto at = [&](int row) { return down[static_cast<std::size_t>(row + 1)]; };
    const int c = int(at(b) < z) + int(at(b + 1) < z) + int(at(b + 2) < z);
    b += c;
    if (c == 3) {
      while (at(b) < z) ++b;  // +∞ past row n stops it at n + 1
    }
    return b;
  }
  std::size_t threshold_size() const { return up_.size() + 4; }

 private:
  static constexpr double kPadInf = std::numeric_limits<double>::infinity();
  int n_;
  std::vector<double> up_, down_;  //!< tan(θ_a ± δ) at [a + 1]
};

//! An upright lidar's sets, column by column of the cells [lo, hi]: per (x, y) column its azimuth columns (as
//! azimuth_rects makes them from the column's corners, which every voxel of it shares) and per ray row the min of
//! the table's level 0 over them (PreparedTable::row_table); per voxel its rows from ElevationRows (atan2 on the
//! columns that may hold the axis), then what classify_voxel decides from the combined lanes. Conservative as
//! classify_voxel: the bracket holds every ray that may cross the voxel (its rows at least scanner_footprint's). F:
//! where the voxel is surely crossed (Frame::cross_distance), or else where one of the bracket's rays (each passing
//! beyond the voxel) crosses it shrunk past range_min, as ray_crosses tells — found from the column's horizontal
//! spans per azimuth column, not by walking every ray (crossed_cells) as the node hierarchy does for scanners.
//! Against the node hierarchy on the same frame: O, R, U, V contain its sets, F is contained in its F (tested).
void classify_lidar_columns(const Frame& frame, const PreparedTable& table, const Vec3i& lo, const Vec3i& hi,
                            const Out& out) {
  const std::size_t level_size = 4 * static_cast<std::size_t>(frame.width) * frame.height;
  const std::size_t column_size = 4 * static_cast<std::size_t>(frame.height);
  const auto& lidar = std::get<sensor::Lidar>(frame.sensor.model);
  const Lattice& lattice = frame.lattice;
  const double res = lattice.resolution();
  const int rows = lidar.elevation_count, width = frame.width;
  const Vec3i ext = hi - lo + Vec3i::Ones();
  const Isometry3& T = frame.T_sensor_base;
  const std::size_t vx = static_cast<std::size_t>(ext.x()) + 1;
  // The (x, y) vertices in the sensor frame, with their azimuths (shared by the columns around them).
  std::vector<Corner> vertex(vx * (static_cast<std::size_t>(ext.y()) + 1));
  for (int j = 0; j <= ext.y(); ++j)
    for (int i = 0; i <= ext.x(); ++i) {
      vertex[static_cast<std::size_t>(j) * vx + i] =
          make_corner(frame, T * Vec3((lo.x() + i) * res, (lo.y() + j) * res, 0.0));
    }
  // The cells' z planes in the sensor frame.
  std::vector<double> zs(static_cast<std::size_t>(ext.z()) + 1);
  for (int k = 0; k <= ext.z(); ++k) zs[static_cast<std::size_t>(k)] = (lo.z() + k) * res + T.translation().z();
  // Per plane of cells: the square of its farthest z from the sensor (of its two faces) and of its gap to the origin.
  std::vector<double> far_z2(static_cast<std::size_t>(ext.z())), near_z2(far_z2.size());
  for (int k = 0; k < ext.z(); ++k) {
    const auto sk = static_cast<std::size_t>(k);
    const int z = lo.z() + k;
    far_z2[sk] = std::max(zs[sk] * zs[sk], zs[sk + 1] * zs[sk + 1]);
    const double gz = std::max({0.0, z * res - frame.origin_base.z(), frame.origin_base.z() - (z + 1) * res});
    near_z2[sk] = gz * gz;
  }
  const ElevationRows elevation(lidar);
  std::vector<double> up_lo(elevation.threshold_size()), down_lo(up_lo.size()), up_max(up_lo.size()),
      down_max(up_lo.size());
  const double half_diagonal = 0.5 * std::sqrt(3.0) * res;  // as scanner_footprint's, of the voxel
  const double e_min = lidar.elevation_min, e_inc = lidar.elevation_increment;
  const Vec3 o = frame.origin_base;
  const Members& members = frame.restriction.members;
  const bool strict = frame.config.free_space == FreeSpace::strict;
  const Vec3i first = lattice.min_cell();
  const Vec3i& dims = lattice.dims();
  const std::size_t plane = static_cast<std::size_t>(dims.x()) * dims.y();
  std::vector<int16_t> row_lanes(4 * static_cast<std::size_t>(rows));  // per ray row its 4 lanes
  std::vector<int> v_lo(static_cast<std::size_t>(ext.z())), v_hi(static_cast<std::size_t>(ext.z()));
  std::vector<uint8_t> rows_inside(static_cast<std::size_t>(ext.z()));
  // The rays' directions in B, as ray_crosses makes them (Lidar::ray from per-column and per-row sines and cosines).
  std::vector<double> cos_a(static_cast<std::size_t>(width)), sin_a(cos_a.size()),
      cos_e(static_cast<std::size_t>(rows)), sin_e(cos_e.size());
  for (int u = 0; u < width; ++u) {
    const double a = lidar.azimuth_min + u * lidar.azimuth_increment;
    cos_a[static_cast<std::size_t>(u)] = std::cos(a), sin_a[static_cast<std::size_t>(u)] = std::sin(a);
  }
  for (int v = 0; v < rows; ++v) {
    const double e = e_min + v * e_inc;
    cos_e[static_cast<std::size_t>(v)] = std::cos(e), sin_e[static_cast<std::size_t>(v)] = std::sin(e);
  }
  const Eigen::Matrix3d R = frame.T_base_sensor.linear();
  auto dir = [&](int u, int v) {
    const auto su = static_cast<std::size_t>(u), sv = static_cast<std::size_t>(v);
    return Vec3(R * Vec3(cos_e[sv] * cos_a[su], cos_e[sv] * sin_a[su], sin_e[sv]));
  };
  // Per azimuth column its rays' horizontal direction in B (unit), per row tan(elevation).
  std::vector<Eigen::Vector2d> horizontal(static_cast<std::size_t>(width));
  for (std::size_t u = 0; u < horizontal.size(); ++u) {
    horizontal[u] = (R.topLeftCorner<2, 2>() * Eigen::Vector2d(cos_a[u], sin_a[u])).normalized();
  }
  std::vector<double> tan_e(static_cast<std::size_t>(rows)), inv_tan_e(tan_e.size());
  for (std::size_t v = 0; v < tan_e.size(); ++v) tan_e[v] = sin_e[v] / cos_e[v], inv_tan_e[v] = 1.0 / tan_e[v];
  std::vector<Eigen::Vector2d> inv_horizontal(horizontal.size());
  for (std::size_t u = 0; u < horizontal.size(); ++u) inv_horizontal[u] = horizontal[u].cwiseInverse();
  std::vector<std::pair<double, double>> span(static_cast<std::size_t>(width));
  std::array<Corner, 4> corners;  // a voxel's 8 corners have these 4 positions in x and y, the same azimuths
  for (int j = 0; j < ext.y(); ++j)
    for (int i = 0; i < ext.x(); ++i) {
      const int x = lo.x() + i, y = lo.y() + j;
      // The column's azimuth columns and distances from the axis, as scanner_footprint makes them.
      for (int c = 0; c < 4; ++c) corners[c] = vertex[static_cast<std::size_t>(j + (c >> 1)) * vx + i + (c & 1)];
      double cx = 0.0, cy = 0.0, rho_max2 = 0.0;
      for (int c = 0; c < 4; ++c) {
        const Vec3& p = corners[c].p;
        cx += p.x(), cy += p.y(), rho_max2 = std::max(rho_max2, p.x() * p.x() + p.y() * p.y());
      }
      // (sqrt rather than hypot: within an ulp, far inside ElevationRows' δ and azimuth_rects' axis margin)
      const double rho_c = std::sqrt(0.0625 * (cx * cx + cy * cy)), rho_max = std::sqrt(rho_max2);
      const double rho_lo = std::max(0.0, rho_c - half_diagonal);
      Footprint fp;
      fp.inside_grid = true;
      azimuth_rects(corners, rho_c, half_diagonal, lidar.azimuth_min, lidar.azimuth_increment, lidar.azimuth_count, 0,
                    rows - 1, fp);
      const bool columns_inside = fp.inside_grid;
      bool spans_ready = false;  // span[u] for this column's azimuth columns, when a voxel needs them
      // Per voxel its rows; the rows any voxel of the column needs.
      int a = -1, b = rows;
      int need_lo = rows, need_hi = -1;
      // The voxels below the lowest row (their top's ceil_row is −1) and above the highest (their bottom's floor_row
      // is n) are a prefix and a suffix of the column (both rows are monotone in z): found by bisection, skipped.
      int k_begin = 0, k_end = ext.z();
      if (rho_lo > 0.0) {
        auto below = [&](int k) {
          const double zt = zs[static_cast<std::size_t>(k) + 1];
          return elevation.below_all(zt, zt >= 0.0 ? rho_lo : rho_max);
        };
        auto above = [&](int k) {
          const double zb = zs[static_cast<std::size_t>(k)];
          return elevation.above_all(zb, zb <= 0.0 ? rho_lo : rho_max);
        };
        int lo_k = 0, hi_k = ext.z();  // first k not below
        while (lo_k < hi_k) {
          const int mid = (lo_k + hi_k) / 2;
          if (below(mid))
            lo_k = mid + 1;
          else
            hi_k = mid;
        }
        k_begin = lo_k;
        lo_k = k_begin, hi_k = ext.z();  // first k above
        while (lo_k < hi_k) {
          const int mid = (lo_k + hi_k) / 2;
          if (above(mid))
            hi_k = mid;
          else
            lo_k = mid + 1;
        }
        k_end = lo_k;
        for (int k = 0; k < k_begin; ++k) v_lo[static_cast<std::size_t>(k)] = 1, v_hi[static_cast<std::size_t>(k)] = 0;
        for (int k = k_end; k < ext.z(); ++k)
          v_lo[static_cast<std::size_t>(k)] = 1, v_hi[static_cast<std::size_t>(k)] = 0;
      }
      if (rho_lo > 0.0) {
        // Both rows are monotone in z across the sign change of ρ's choice too, so each search goes on from the
        // last plane's answer (a below the first, b = −1 not below it: the voxel k_begin is not below every row).
        elevation.thresholds(rho_lo, up_lo.data(), down_lo.data());
        elevation.thresholds(rho_max, up_max.data(), down_max.data());
        a = -2, b = -1;
      }
      for (int k = k_begin; k < k_end; ++k) {
        const double zmin = zs[static_cast<std::size_t>(k)], zmax = zs[static_cast<std::size_t>(k) + 1];
        int first_row = 0, last_row = 0;
        if (rho_lo > 0.0) {
          a = ElevationRows::advance_floor(zmin <= 0.0 ? up_lo.data() : up_max.data(), zmin, a);
          b = ElevationRows::advance_ceil(zmax >= 0.0 ? down_lo.data() : down_max.data(), zmax, b);
          first_row = a, last_row = b;
        } else {  // the column may hold the axis: today's bracket with atan2
          atan2_rows(zmin, zmax, rho_lo, rho_max, e_min, e_inc, first_row, last_row);
        }
        rows_inside[static_cast<std::size_t>(k)] = first_row >= 0 && last_row <= rows - 1;
        const int v0 = std::max(first_row, 0), v1 = std::min(last_row, rows - 1);
        v_lo[static_cast<std::size_t>(k)] = v0, v_hi[static_cast<std::size_t>(k)] = v1;
        if (v0 <= v1) need_lo = std::min(need_lo, v0), need_hi = std::max(need_hi, v1);
      }
      if (need_lo > need_hi) continue;  // no voxel of the column meets a row
      // Per needed row: the min of each lane over the column's azimuth columns, all rows at once (the row table holds
      // each azimuth column's rows together).
      const std::size_t need_begin = 4 * static_cast<std::size_t>(need_lo);
      const std::size_t need_len = 4 * static_cast<std::size_t>(need_hi - need_lo + 1);
      std::fill(row_lanes.begin() + static_cast<std::ptrdiff_t>(need_begin),
                row_lanes.begin() + static_cast<std::ptrdiff_t>(need_begin + need_len), kNoRayEntry);
      for (const Rect& r : fp.rects) {
        if (r.u0 > r.u1) continue;
        // As RayTable::query along one row, on the row table's windows of 2^k columns.
        const int k =
            std::min(static_cast<int>(std::bit_width(static_cast<unsigned>(r.u1 - r.u0 + 1))) - 1, table.row_levels);
        const int step = 1 << k;
        const int16_t* level = table.row_table.data() + static_cast<std::size_t>(k) * level_size + need_begin;
        for (int u = r.u0;; u += step) {
          min_into(row_lanes.data() + need_begin,
                   level + column_size * static_cast<std::size_t>(std::min(u, r.u1 - step + 1)), need_len);
          if (u + step > r.u1) break;
        }
      }
      // Distances: per axis the gap from the origin to the cell (x, y fixed along the column).
      const double gx = std::max({0.0, x * res - o.x(), o.x() - (x + 1) * res});
      const double gy = std::max({0.0, y * res - o.y(), o.y() - (y + 1) * res});
      const double gxy2 = gx * gx + gy * gy;
      const std::size_t column = static_cast<std::size_t>(y - first.y()) * dims.x() + (x - first.x());
      for (int k = 0; k < ext.z(); ++k) {
        const int v0 = v_lo[static_cast<std::size_t>(k)], v1 = v_hi[static_cast<std::size_t>(k)];
        if (v0 > v1) continue;
        const int z = lo.z() + k;
        const std::size_t index = static_cast<std::size_t>(z - first.z()) * plane + column;
        if (!members(index)) continue;
        alignas(8) std::array<int16_t, 4> m;
        std::memcpy(m.data(), row_lanes.data() + 4 * static_cast<std::size_t>(v0), sizeof m);
        for (int v = v0 + 1; v <= v1; ++v) min_lanes(m.data(), row_lanes.data() + 4 * static_cast<std::size_t>(v));
        if (std::min({m[0], m[1], m[2]}) == kNoRayEntry) continue;  // no ray (Lanes::any_ray: not from lane 3)
        const double far = std::sqrt(rho_max2 + far_z2[static_cast<std::size_t>(k)]);
        const double near = std::sqrt(gxy2 + near_z2[static_cast<std::size_t>(k)]);
        // classify_voxel, on these lanes: a lane's value is its entry + 32768, exactly (integers in double).
        const double far_entry = (far + kFarPad) * 1000.0 - 32768.0;
        const bool hid_o = m[0] <= far_entry, hid_r = m[1] <= far_entry, hid_u = m[2] <= far_entry;
        const bool in_view = far >= frame.range_min - kFarPad && near <= frame.range_max + kFarPad;
        put_bit(out.O, index, hid_o);
        if (out.R) put_bit(out.R, index, hid_r), put_bit(out.U, index, hid_u), put_bit(out.V, index, in_view);
        if (hid_o || hid_r || hid_u || !in_view) continue;
        const bool inside_grid = columns_inside && rows_inside[static_cast<std::size_t>(k)];
        if (strict && (!inside_grid || near < frame.range_min || far > frame.range_max)) continue;
        const bool surely =
            inside_grid && frame.cross_distance > 0.0 && near >= frame.range_min && far < frame.cross_distance;
        if (surely) {
          put_bit(out.F, index, true);
          continue;
        }
        // Some ray of the bracket (each passes beyond the voxel) crosses it shrunk, past range_min, as ray_crosses
        // tells, on the column's horizontal extents: per azimuth column u the interval [ρ0, ρ1] of horizontal
        // distance where its rays cross the column's square (shrunk); a ray of row v rises tan(e_v) per metre of it.
        if (!spans_ready) {
          spans_ready = true;
          const double sx0 = x * res + kCrossShrink, sx1 = (x + 1) * res - kCrossShrink;
          const double sy0 = y * res + kCrossShrink, sy1 = (y + 1) * res - kCrossShrink;
          for (const Rect& r : fp.rects)
            for (int u = r.u0; u <= r.u1; ++u) {
              const Eigen::Vector2d& d = horizontal[static_cast<std::size_t>(u)];
              double c0 = 0.0, c1 = std::numeric_limits<double>::infinity();
              const std::array<double, 4> bounds{sx0, sx1, sy0, sy1};
              for (int axis = 0; axis < 2; ++axis) {
                const double oa = axis == 0 ? o.x() : o.y(), da = d[axis];
                const double lo_a = bounds[2 * static_cast<std::size_t>(axis)],
                             hi_a = bounds[2 * static_cast<std::size_t>(axis) + 1];
                if (da == 0.0) {
                  if (oa < lo_a || oa > hi_a) c0 = 1.0, c1 = 0.0;
                  continue;
                }
                // (times the inverse: within an ulp or two of the quotient, far inside the shrink)
                const double inv = inv_horizontal[static_cast<std::size_t>(u)][axis];
                double ta = (lo_a - oa) * inv, tb = (hi_a - oa) * inv;
                if (ta > tb) std::swap(ta, tb);
                c0 = std::max(c0, ta), c1 = std::min(c1, tb);
              }
              span[static_cast<std::size_t>(u)] = {c0, c1};
            }
        }
        const double z0 = z * res + kCrossShrink - o.z(), z1 = (z + 1) * res - kCrossShrink - o.z();
        bool crossed = false;
        for (int v = v0; v <= v1 && !crossed; ++v) {
          const auto sv = static_cast<std::size_t>(v);
          const double ce = cos_e[sv], te = tan_e[sv];
          if (!(ce > 1e-6)) {  // (near) vertical rays: the ray's own clip
            const Box cell_box{Vec3(x * res, y * res, z * res), Vec3((x + 1) * res, (y + 1) * res, (z + 1) * res)};
            for (const Rect& r : fp.rects)
              for (int u = r.u0; u <= r.u1 && !crossed; ++u) crossed = ray_crosses_dir(frame, cell_box, dir(u, v));
            continue;
          }
          // The z slab in horizontal distance.
          double zlo = 0.0, zhi = std::numeric_limits<double>::infinity();
          if (te == 0.0) {
            if (z0 > 0.0 || z1 < 0.0) continue;
          } else {
            zlo = z0 * inv_tan_e[sv], zhi = z1 * inv_tan_e[sv];
            if (zlo > zhi) std::swap(zlo, zhi);
          }
          const double past = (frame.range_min + kCrossShrink) * ce;  // t > range_min + shrink, as ρ = t·cos e
          for (const Rect& r : fp.rects)
            for (int u = r.u0; u <= r.u1 && !crossed; ++u) {
              const auto [c0, c1] = span[static_cast<std::size_t>(u)];
              const double enter = std::max(c0, zlo), leave = std::min(c1, zhi);
              crossed = leave > enter && leave > past;
            }
        }
        if (crossed) put_bit(out.F, index, true);
      }
    }
}

// ---- a lidar in any other pose, voxel by voxel ----

//! The diamond angle of (x, y) ≠ 0: in [0, 4) (0 on +x, 1 on +y, 2 on −x, 3 on −y), increasing with the angle
//! atan2(y, x) taken in [0, 2π), for one division instead of an atan2. Half a turn adds exactly 2: two directions
//! less than π apart in angle are less than 2 apart in it. Its slope is 1/(|cos| + |sin|)² ∈ [1/2, 1] per radian.
inline double diamond(double x, double y) {
  if (y >= 0.0) return x >= 0.0 ? y / (x + y) : 1.0 - x / (y - x);
  return x < 0.0 ? 2.0 - y / (-x - y) : 3.0 + x / (x - y);
}

//! A lidar's azimuth columns of a box from its corners' diamond angles, measured from azimuth_min (so that the
//! grid's seam lies at 0), without atan2: column u's angle α_u = u·inc, and the box's angles reach α_u + δ exactly
//! when their diamond angle reaches that of α_u + δ (the diamond angle is monotone). With δ twice the footprint's
//! pad (kUvPad columns), far above the rounding of these diamond angles (≈ 1e-16 against a margin of 1e-6·inc/2),
//! the columns found hold those that azimuth_rects' floor and ceil give, rects included, and may be wider.
class AzimuthColumns {
 public:
  explicit AzimuthColumns(const sensor::Lidar& lidar)
      : count_(lidar.azimuth_count), full_turn_(lidar.azimuth_count * lidar.azimuth_increment >= kTwoPi - 1e-9) {
    const double inc = lidar.azimuth_increment, delta = 2.0 * kUvPad * inc;
    // Unwrapped diamond angles of α_u ± δ for u in [−1, count] at [u + 1] (4 per turn; a whole turn from the
    // diamond angle's own turn, within 0.3 of 2α/π), then +∞.
    auto unwrapped = [](double alpha) {
      const double d = diamond(std::cos(alpha), std::sin(alpha));
      return d + 4.0 * std::round((alpha * (2.0 / std::numbers::pi) - d) / 4.0);
    };
    for (int u = -1; u <= count_; ++u) {
      up_.push_back(unwrapped(u * inc + delta)), down_.push_back(unwrapped(u * inc - delta));
    }
    up_.push_back(std::numeric_limits<double>::infinity()), down_.push_back(up_.back());
    // Buckets of diamond angle [0, 4) narrower than a column (a column spans at least inc/2 of it): per bucket
    // the last u whose threshold lies below the bucket's start, so that a search steps over a column or two.
    buckets_ = static_cast<int>(std::min(65536.0, std::ceil(8.0 / inc)));
    scale_ = buckets_ / 4.0;
    up_at_.resize(static_cast<std::size_t>(buckets_)), down_at_.resize(up_at_.size());
    for (int b = 0, a = -1, c = -1; b < buckets_; ++b) {
      const double start = b / scale_;
      while (up_[static_cast<std::size_t>(a + 2)] <= start) ++a;
      while (down_[static_cast<std::size_t>(c + 2)] < start) ++c;
      up_at_[static_cast<std::size_t>(b)] = a, down_at_[static_cast<std::size_t>(b)] = c;
    }
  }

  //! The columns of a box whose corners' diamond angles span [dmin, dmax] (dmin in [0, 4), dmax − dmin < 2: the
  //! box does not meet the axis) into fp.rects with rows [v0, v1]; fp.inside_grid is kept only when the columns
  //! needed no clamping, and fp.unclamped set when they need none and lie in one piece or go all round, as
  //! azimuth_rects tells.
  void rects(double dmin, double dmax, int v0, int v1, Footprint& fp) const {
    const int a = floor_column(dmin), b = ceil_column(dmax);
    const bool columns_inside = full_turn_ || (a >= 0 && b <= count_ - 1);
    fp.inside_grid = fp.inside_grid && columns_inside;
    fp.rects[0] = Rect{std::max(a, 0), std::min(b, count_ - 1), v0, v1};
    fp.rects[1] = Rect{0, -1, v0, v1};
    if (dmax - 4.0 > down_[0]) {  // reaches past a full turn: the first columns, one turn on
      const int b2 = ceil_column(dmax - 4.0);
      if (a < 0) {
        fp.rects[0] = Rect{0, count_ - 1, v0, v1};
      } else if (b2 >= 0) {
        fp.rects[1] = Rect{0, std::min(b2, count_ - 1), v0, v1};
      }
    } else if (a < 0) {  // starts before the first column: the last columns, one turn on
      fp.rects[1] = Rect{std::max(floor_column(dmin + 4.0), 0), count_ - 1, v0, v1};
    }
    fp.unclamped = columns_inside && (full_turn_ || fp.rects[1].empty());
  }
  //! Whether the columns go all round: every box's columns then need no clamping, and are never empty.
  bool full_turn() const { return full_turn_; }
  //! The nearest column below `d` (the ray of the box's centre's diamond angle may be it or the next).
  int nearest_below(double d) const { return std::clamp(floor_column(d), 0, count_ - 1); }

 private:
  int bucket(double d) const { return std::clamp(static_cast<int>(d * scale_), 0, buckets_ - 1); }
  //! The largest u in [−1, count] with diamond(α_u + δ) ≤ d (for d ≥ the first threshold, which is negative).
  int floor_column(double d) const {
    int u = up_at_[static_cast<std::size_t>(bucket(d))];
    while (up_[static_cast<std::size_t>(u + 2)] <= d) ++u;
    while (u >= 0 && !(up_[static_cast<std::size_t>(u + 1)] <= d)) --u;
    return u;
  }
  //! The smallest u in [−1, count + 1] with diamond(α_u − δ) ≥ d (count + 1: none).
  int ceil_column(double d) const {
    int u = down_at_[static_cast<std::size_t>(bucket(d))];  // the last below: the answer is u + 1 or near it
    while (down_[static_cast<std::size_t>(u + 2)] < d) ++u;
    while (u >= 0 && !(down_[static_cast<std::size_t>(u + 1)] < d)) --u;
    return u + 1;
  }
  int count_;
  bool full_turn_;
  int buckets_ = 1;
  double scale_ = 1.0;
  std::vector<double> up_, down_;     //!< diamond(α_u ± δ) at [u + 1], u in [−1, count], then +∞
  std::vector<int> up_at_, down_at_;  //!< per bucket: the last u below its start
};

//! A lidar that is not upright, by blocks of 4³ cells over [lo, hi], then voxel by voxel, without atan2: per box its
//! rows from ElevationRows (its corners' z in the sensor frame, its distance from the spin axis bounded via its centre
//! as scanner_footprint bounds it) and its columns from AzimuthColumns (its corners' diamond angles), so at least
//! scanner_footprint's. A block that no row meets or whose rays settle it whole (settle_node) costs one footprint;
//! the others go voxel by voxel, sharing the block's vertices, deciding as classify_voxel on the table's lanes. The
//! bracket holds every ray that may cross the box, so the sets contain the node hierarchy's (O, R, U, V ⊇; F ⊆;
//! tested). F: where the voxel is surely crossed (Frame::cross_distance), or else where a ray of the bracket, first
//! the one nearest the centre, crosses it shrunk past range_min, as ray_crosses tells (no walk along every ray).
void classify_lidar_voxels(const Frame& frame, const PreparedTable& table, const Vec3i& lo, const Vec3i& hi,
                           const Out& out) {
  constexpr int kBlock = 4, kV = kBlock + 1;  // cells and vertices per block axis
  const auto& lidar = std::get<sensor::Lidar>(frame.sensor.model);
  const Lattice& lattice = frame.lattice;
  const double res = lattice.resolution();
  const int rows = lidar.elevation_count, width = frame.width;
  // The sensor frame turned about its z axis by −azimuth_min: azimuths measured from the grid's first column.
  const Isometry3 T = Eigen::AngleAxisd(-lidar.azimuth_min, Vec3::UnitZ()) * frame.T_sensor_base;
  const Vec3 step_x = T.linear().col(0) * res, step_y = T.linear().col(1) * res, step_z = T.linear().col(2) * res;
  const Vec3 abs_z(std::abs(step_x.z()), std::abs(step_y.z()), std::abs(step_z.z()));  // z extent per cell and axis
  // Per axis and cell (relative to lo): the squared gap from the origin to the cell and to its farthest face (B).
  const Vec3 o = frame.origin_base;
  std::array<std::vector<double>, 3> near2, far2;
  for (int axis = 0; axis < 3; ++axis) {
    for (int c = lo[axis]; c <= hi[axis]; ++c) {
      const double a = c * res - o[axis], b = (c + 1) * res - o[axis];
      const double gap = std::max({0.0, a, -b});
      near2[static_cast<std::size_t>(axis)].push_back(gap * gap);
      far2[static_cast<std::size_t>(axis)].push_back(std::max(a * a, b * b));
    }
  }
  const ElevationRows elevation(lidar);
  const AzimuthColumns columns(lidar);
  const double e_min = lidar.elevation_min, e_inc = lidar.elevation_increment;
  // The footprint of a box of centre c (turned sensor frame) whose corners lie within `half_z` of c in z and within
  // `half_diagonal` of it, at most √rho2_max from the axis, with diamond angles `corner`; false: no row meets it.
  // `a`, `b`: where the row searches start, and their answers.
  // In two parts: rows_of the box's rows (v0 > v1: none; `inside`: unclamped) and its centre's distance from the axis,
  // columns_of its columns into fp (which a voxel decided by its block's lanes may not need).
  struct BoxRows {
    int v0, v1;
    bool inside;
    double rho_c;
  };
  auto rows_of = [&](const Vec3& c, double half_z, double half_diagonal, double rho2_max, int& a, int& b) {
    const double zmin = c.z() - half_z, zmax = c.z() + half_z, rho_max = std::sqrt(rho2_max);
    // (sqrt rather than hypot: within an ulp, far inside ElevationRows' δ and the axis margin below)
    const double rho_c = std::sqrt(c.x() * c.x() + c.y() * c.y());
    const double rho_lo = std::max(0.0, rho_c - half_diagonal);
    int first_row = 0, last_row = 0;
    if (rho_lo > 0.0) {
      a = elevation.floor_row(zmin, zmin <= 0.0 ? rho_lo : rho_max, std::clamp(a, -2, rows));
      b = elevation.ceil_row(zmax, zmax >= 0.0 ? rho_lo : rho_max, std::clamp(b, -1, rows + 1));
      first_row = a, last_row = b;
    } else {  // the box may hold the axis: scanner_footprint's bracket with atan2
      atan2_rows(zmin, zmax, rho_lo, rho_max, e_min, e_inc, first_row, last_row);
    }
    return BoxRows{std::max(first_row, 0), std::min(last_row, rows - 1), first_row >= 0 && last_row <= rows - 1, rho_c};
  };
  auto columns_of = [&](const BoxRows& box_rows, double half_diagonal, const std::array<double, 8>& corner,
                        Footprint& fp) {
    const int v0 = box_rows.v0, v1 = box_rows.v1;
    fp.inside_grid = box_rows.inside;
    // The axis may pass through the box (azimuth_rects' test): all columns.
    if (box_rows.rho_c <= half_diagonal + 2e-9) {
      fp.inside_grid = fp.unclamped = false;
      fp.rects[0] = Rect{0, width - 1, v0, v1};
      return;
    }
    double dmin = corner[0], dmax = corner[0];
    for (int n = 1; n < 8; ++n) dmin = std::min(dmin, corner[n]), dmax = std::max(dmax, corner[n]);
    if (dmax - dmin >= 2.0) {  // across the seam (less than half a turn wide): the corners past it, a turn on
      dmin = std::numeric_limits<double>::infinity(), dmax = -dmin;
      for (const double d : corner) {
        const double unwrapped = d < 2.0 ? d + 4.0 : d;
        dmin = std::min(dmin, unwrapped), dmax = std::max(dmax, unwrapped);
      }
    }
    columns.rects(dmin, dmax, v0, v1, fp);
    fp.unclamped = fp.unclamped && box_rows.inside;
  };
  auto footprint_of = [&](const Vec3& c, double half_z, double half_diagonal, double rho2_max,
                          const std::array<double, 8>& corner, int& a, int& b, Footprint& fp) {
    const BoxRows box_rows = rows_of(c, half_z, half_diagonal, rho2_max, a, b);
    if (box_rows.v0 > box_rows.v1) return false;  // above or below every row
    columns_of(box_rows, half_diagonal, corner, fp);
    return true;
  };
  // The lanes of a footprint (query_footprint) from the row table (PreparedTable::row_table): per rect the windows of
  // 2^k columns that tile it, each window's rows [v0, v1] read in place, two rows per SSE2 min.
  const std::size_t level_size = 4 * static_cast<std::size_t>(width) * rows, column_size = 4 * std::size_t(rows);
  auto lanes_of = [&](const Footprint& fp) {
    alignas(16) std::array<int16_t, 8> m;
    m.fill(kNoRayEntry);
#if defined(__SSE2__)
    __m128i acc = _mm_set1_epi16(kNoRayEntry);
#endif
    for (const Rect& r : fp.rects) {
      if (r.u0 > r.u1) continue;
      const int k =
          std::min(static_cast<int>(std::bit_width(static_cast<unsigned>(r.u1 - r.u0 + 1))) - 1, table.row_levels);
      const int step = 1 << k, pairs = (r.v1 - r.v0 + 1) / 2;
      const int16_t* level = table.row_table.data() + static_cast<std::size_t>(k) * level_size + 4 * std::size_t(r.v0);
      for (int u = r.u0;; u += step) {
        const int16_t* column = level + column_size * static_cast<std::size_t>(std::min(u, r.u1 - step + 1));
#if defined(__SSE2__)
        for (int n = 0; n < pairs; ++n)
          acc = _mm_min_epi16(acc, _mm_loadu_si128(reinterpret_cast<const __m128i*>(column + 8 * n)));
        if ((r.v1 - r.v0 + 1) % 2)
          acc = _mm_min_epi16(acc, _mm_loadl_epi64(reinterpret_cast<const __m128i*>(column + 8 * pairs)));
#else
        for (int n = 0; n < 4 * (r.v1 - r.v0 + 1); ++n) m[n % 4] = std::min(m[n % 4], column[n]);
#endif
        if (u + step > r.u1) break;
      }
    }
#if defined(__SSE2__)
    acc = _mm_min_epi16(acc, _mm_unpackhi_epi64(acc, acc));  // the two rows' halves together
    _mm_store_si128(reinterpret_cast<__m128i*>(m.data()), acc);
#endif
    Lanes lanes;
    lanes.take_min(m.data());
    return lanes;
  };
  // The rays' directions in B and their inverses, as ray_crosses makes them (Lidar::ray from per-column and per-row
  // sines and cosines), made when a voxel first needs them.
  std::vector<Vec3> dirs, inv_dirs;
  auto make_dirs = [&] {
    std::vector<double> cos_a(static_cast<std::size_t>(width)), sin_a(cos_a.size());
    for (int u = 0; u < width; ++u) {
      const double a = lidar.azimuth_min + u * lidar.azimuth_increment;
      cos_a[static_cast<std::size_t>(u)] = std::cos(a), sin_a[static_cast<std::size_t>(u)] = std::sin(a);
    }
    const Eigen::Matrix3d& R = frame.T_base_sensor.linear();
    dirs.resize(static_cast<std::size_t>(width) * rows), inv_dirs.resize(dirs.size());
    for (int v = 0; v < rows; ++v) {
      const double e = e_min + v * e_inc, ce = std::cos(e), se = std::sin(e);
      for (int u = 0; u < width; ++u) {
        const std::size_t at = static_cast<std::size_t>(v) * width + u;
        dirs[at] = R * Vec3(ce * cos_a[static_cast<std::size_t>(u)], ce * sin_a[static_cast<std::size_t>(u)], se);
        inv_dirs[at] = dirs[at].cwiseInverse();
      }
    }
  };
  // ray_crosses for ray (u, v) and the cell [c0, c1] (B, shrunk), via the inverse direction (within an ulp or two
  // of the quotient, far inside the shrink).
  const double past = frame.range_min + kCrossShrink;
  auto crosses = [&](int u, int v, const Vec3& c0, const Vec3& c1) {
    const std::size_t at = static_cast<std::size_t>(v) * width + u;
    const Vec3& d = dirs[at];
    double t0 = 0.0, t1 = std::numeric_limits<double>::infinity();
    for (int axis = 0; axis < 3; ++axis) {
      if (d[axis] == 0.0) {
        if (o[axis] < c0[axis] || o[axis] > c1[axis]) return false;
        continue;
      }
      double ta = (c0[axis] - o[axis]) * inv_dirs[at][axis], tb = (c1[axis] - o[axis]) * inv_dirs[at][axis];
      if (ta > tb) std::swap(ta, tb);
      t0 = std::max(t0, ta), t1 = std::min(t1, tb);
    }
    return t1 > t0 && t1 > past;
  };
  const Members& members = frame.restriction.members;
  const bool strict = frame.config.free_space == FreeSpace::strict;
  const Vec3i first = lattice.min_cell();
  const double voxel_half_z = 0.5 * abs_z.sum(), voxel_half_diagonal = 0.5 * std::sqrt(3.0) * res;
  const bool full_turn = columns.full_turn();
  std::array<double, kV * kV * kV> vertex_angle, vertex_rho2;  // a block's vertices
  for (int bz = lo.z(); bz <= hi.z(); bz += kBlock)
    for (int by = lo.y(); by <= hi.y(); by += kBlock)
      for (int bx = lo.x(); bx <= hi.x(); bx += kBlock) {
        const Vec3i a(bx, by, bz), b = (a + Vec3i::Constant(kBlock - 1)).cwiseMin(hi);
        if (!frame.restriction.may_hold(lattice, a - first, b - first)) continue;
        const Vec3i e = b - a + Vec3i::Ones(), r = a - lo;  // cells per axis; relative to lo
        // The block's footprint from its 8 corners.
        std::array<double, 8> corner;
        double rho2_max = 0.0;
        for (int c = 0; c < 8; ++c) {
          const Vec3 p =
              T * (Vec3(c & 1 ? b.x() + 1 : a.x(), (c >> 1) & 1 ? b.y() + 1 : a.y(), c >> 2 ? b.z() + 1 : a.z()) * res);
          corner[static_cast<std::size_t>(c)] = diamond(p.x(), p.y());
          rho2_max = std::max(rho2_max, p.x() * p.x() + p.y() * p.y());
        }
        const Vec3 centre = T * (0.5 * (a + b + Vec3i::Ones()).cast<double>() * res);
        Footprint fp;
        int row_a = -2, row_b = rows + 1;
        if (!footprint_of(centre, 0.5 * abs_z.dot(e.cast<double>()), 0.5 * res * e.cast<double>().norm(), rho2_max,
                          corner, row_a, row_b, fp))
          continue;
        const Lanes block_lanes = lanes_of(fp);
        if (!block_lanes.any_ray()) continue;
        double block_near2 = 0.0, block_far2 = 0.0;
        for (int axis = 0; axis < 3; ++axis) {
          const auto& n2 = near2[static_cast<std::size_t>(axis)];
          const auto& f2 = far2[static_cast<std::size_t>(axis)];
          const auto from = static_cast<std::size_t>(r[axis]), to = static_cast<std::size_t>(r[axis] + e[axis] - 1);
          block_near2 += std::min(n2[from], n2[to]);  // the gap is monotone along the axis: least at an end
          block_far2 += std::max(f2[from], f2[to]);
        }
        fp.near = std::sqrt(block_near2), fp.far = std::sqrt(block_far2);
        if (frame.settle && settle_node(frame, fp, block_lanes, a, b, cells_box(lattice, a, b), out)) continue;
        const int block_kinds =
            int(block_lanes.v[0] != kNoRay) + int(block_lanes.v[1] != kNoRay) + int(block_lanes.v[2] != kNoRay);
        // Voxel by voxel: the block's vertices' diamond angles and squared distances from the axis.
        const Vec3 p0 = T * (a.cast<double>() * res);
        for (int k = 0; k <= e.z(); ++k)
          for (int j = 0; j <= e.y(); ++j)
            for (int i = 0; i <= e.x(); ++i) {
              const Vec3 p = p0 + i * step_x + j * step_y + k * step_z;
              const std::size_t at = static_cast<std::size_t>((k * kV + j) * kV + i);
              vertex_angle[at] = diamond(p.x(), p.y()), vertex_rho2[at] = p.x() * p.x() + p.y() * p.y();
            }
        const Vec3 c0_block = T * ((a.cast<double>() + Vec3::Constant(0.5)) * res);
        for (int k = 0; k < e.z(); ++k)
          for (int j = 0; j < e.y(); ++j) {
            const int y = a.y() + j, z = a.z() + k;
            const std::size_t row_index = lattice.index(Vec3i(a.x(), y, z));
            const double n2_yz =
                near2[1][static_cast<std::size_t>(r.y() + j)] + near2[2][static_cast<std::size_t>(r.z() + k)];
            const double f2_yz =
                far2[1][static_cast<std::size_t>(r.y() + j)] + far2[2][static_cast<std::size_t>(r.z() + k)];
            int va = row_a, vb = row_b;  // the block's rows, then the last voxel's: where the searches start
            for (int i = 0; i < e.x(); ++i) {
              const std::size_t index = row_index + static_cast<std::size_t>(i);
              if (!members(index)) continue;
              const Vec3 c = c0_block + i * step_x + j * step_y + k * step_z;
              std::array<double, 8> vc;
              double r2 = 0.0;
              for (int n = 0; n < 8; ++n) {
                const std::size_t at =
                    static_cast<std::size_t>(((k + (n >> 2)) * kV + j + ((n >> 1) & 1)) * kV + i + (n & 1));
                vc[static_cast<std::size_t>(n)] = vertex_angle[at], r2 = std::max(r2, vertex_rho2[at]);
              }
              const BoxRows vr = rows_of(c, voxel_half_z, voxel_half_diagonal, r2, va, vb);
              if (vr.v0 > vr.v1) continue;  // above or below every row
              const auto sx = static_cast<std::size_t>(r.x() + i);
              const double far = std::sqrt(far2[0][sx] + f2_yz), near = std::sqrt(near2[0][sx] + n2_yz);
              const double far_mm = (far + kFarPad) * 1000.0;
              // The block's lanes decide as the voxel's own would when every ray of the block passes beyond the voxel,
              // or they are of one kind and all end before the voxel's far side (bound_decides: the voxel's rays are
              // among the block's, and in a full turn a voxel with rows has rays); its columns then only if F needs
              // them.
              Footprint vf;
              bool have_columns = false;
              Lanes q = block_lanes;
              if (!(frame.settle && full_turn &&
                    (block_lanes.min_all() > far_mm ||
                     (block_kinds == 1 && block_lanes.max_all() <= far_mm && far_mm < kNoRay)))) {
                columns_of(vr, voxel_half_diagonal, vc, vf);
                have_columns = true;
                q = lanes_of(vf);
                if (!q.any_ray()) continue;
              }
              // classify_voxel on these lanes and distances.
              const bool hid_o = q.v[0] <= far_mm, hid_r = q.v[1] <= far_mm, hid_u = q.v[2] <= far_mm;
              const bool in_view = far >= frame.range_min - kFarPad && near <= frame.range_max + kFarPad;
              put_bit(out.O, index, hid_o);
              if (out.R) put_bit(out.R, index, hid_r), put_bit(out.U, index, hid_u), put_bit(out.V, index, in_view);
              if (hid_o || hid_r || hid_u || !in_view) continue;
              // (columns_of's inside_grid without the columns: a full turn's need no clamping)
              const bool inside_grid =
                  have_columns ? vf.inside_grid : vr.inside && vr.rho_c > voxel_half_diagonal + 2e-9;
              if (strict && (!inside_grid || near < frame.range_min || far > frame.range_max)) continue;
              if (inside_grid && frame.cross_distance > 0.0 && near >= frame.range_min && far < frame.cross_distance) {
                put_bit(out.F, index, true);  // surely crossed (surely_crossed)
                continue;
              }
              if (!have_columns) columns_of(vr, voxel_half_diagonal, vc, vf);
              if (dirs.empty()) make_dirs();
              const int x = a.x() + i;
              const Vec3 c0 = Vec3(x, y, z) * res + Vec3::Constant(kCrossShrink);
              const Vec3 c1 = Vec3(x + 1, y + 1, z + 1) * res - Vec3::Constant(kCrossShrink);
              // First the ray nearest the centre's diamond angle and the middle row (a guess: any ray may do).
              bool crossed = false;
              if (vf.rects[0].u1 - vf.rects[0].u0 + 1 < width) {
                const int uc = columns.nearest_below(diamond(c.x(), c.y())), vm = (vf.rects[0].v0 + vf.rects[0].v1) / 2;
                crossed = crosses(uc, vm, c0, c1) || crosses(std::min(uc + 1, width - 1), vm, c0, c1);
              }
              int checks = 0;
              for (const Rect& rect : vf.rects)
                for (int v = rect.v0; v <= rect.v1 && !crossed && checks < kMaxCrossingChecks; ++v)
                  for (int u = rect.u0; u <= rect.u1 && !crossed && checks < kMaxCrossingChecks; ++u, ++checks)
                    crossed = crosses(u, v, c0, c1);
              if (crossed) put_bit(out.F, index, true);
            }
          }
      }
}

//! Cells that the sensor's rays can reach inside the box: [lo, hi] per axis (empty when hi < lo).
void reachable_cells(const Frame& frame, double reach, Vec3i& lo, Vec3i& hi) {
  const Lattice& lattice = frame.lattice;
  const Box box = lattice.bounds();
  Box aabb{frame.origin_base, frame.origin_base};
  if (const auto* camera = frame.camera) {
    for (double u : {-0.5, camera->width - 0.5})
      for (double v : {-0.5, camera->height - 0.5}) {
        const Vec3 ray((u - camera->cx) / camera->fx, (v - camera->cy) / camera->fy, 1.0);
        const Vec3 p = frame.T_base_sensor * (reach * ray);  // z ≤ distance ≤ reach covers the box
        aabb.min = aabb.min.cwiseMin(p), aabb.max = aabb.max.cwiseMax(p);
      }
  } else if (frame.planar) {
    const Vec3 n = frame.T_base_sensor.linear().col(2);  // the scan plane's disk of radius `reach`
    for (int a = 0; a < 3; ++a) {
      const double e = reach * std::sqrt(std::max(0.0, 1.0 - n[a] * n[a]));
      aabb.min[a] -= e, aabb.max[a] += e;
    }
  } else {
    aabb.min.array() -= reach, aabb.max.array() += reach;
  }
  const double r = lattice.resolution();
  aabb.min.array() -= r, aabb.max.array() += r;
  const Vec3i first = lattice.min_cell(), last = lattice.min_cell() + lattice.dims() - Vec3i::Ones();
  lo = lattice.cell_of(aabb.min.cwiseMax(box.min)).cwiseMax(first);
  hi = lattice.cell_of(aabb.max.cwiseMin(box.max)).cwiseMin(last);
}

//! See Frame::cross_distance.
double cross_distance(const sensor::SensorModel& model, double resolution) {
  const double ball = 0.5 * resolution - 2.0 * kCrossShrink;  // the voxel's inscribed ball, shrunk
  if (const auto* camera = std::get_if<sensor::DepthCamera>(&model)) {
    // Image plane z = 1: the nearest ray lies within half a pixel diagonal of the centre's projection; points of
    // that plane within ρ/|c| of it see directions within asin(ρ/|c|) of the centre's, inside the ball's cone.
    return ball / (0.5 * std::hypot(1.0 / camera->fx, 1.0 / camera->fy));
  }
  if (const auto* lidar = std::get_if<sensor::Lidar>(&model)) {
    // The nearest ray is within half a step in azimuth and in elevation: an angle ≤ (Δa + Δe) / 2 ≤ asin(ρ/|c|).
    return ball / (0.5 * (lidar->azimuth_increment + lidar->elevation_increment));
  }
  return 0.0;  // a planar scanner's rays never cover a voxel
}

//! Bits (Lattice::index) of the cells in [lo, hi] that some ray crosses as ray_crosses tells, before its free end
//! (from the table's level 0, rounded up to the next millimetre: a longer walk only adds cells that the ray's own
//! hidden part keeps from being free). Each ray walks its cells (Amanatides–Woo), each cell then checked exactly.
std::vector<uint64_t> crossed_cells(const Lattice& lattice, const sensor::Sensor& sensor,
                                    const Isometry3& T_base_sensor, const PreparedRays& prepared, const Vec3i& lo,
                                    const Vec3i& hi) {
  std::vector<uint64_t> bits((lattice.size() + 63) / 64, 0);
  const double r = lattice.resolution(), rmin = sensor::range_min(sensor.model);
  const Box region{lo.cast<double>() * r, (hi + Vec3i::Ones()).cast<double>() * r};
  const Vec3 origin = T_base_sensor.translation();
  const Vec3i first = lattice.min_cell();
  const Vec3i& dims = lattice.dims();
  // A lidar's directions from per-column and per-row sines and cosines (Lidar::ray's values, w + h of them).
  const auto* lidar = std::get_if<sensor::Lidar>(&sensor.model);
  std::vector<double> cos_a, sin_a, cos_e, sin_e;
  if (lidar) {
    for (int u = 0; u < prepared.width; ++u) {
      const double a = lidar->azimuth_min + u * lidar->azimuth_increment;
      cos_a.push_back(std::cos(a)), sin_a.push_back(std::sin(a));
    }
    for (int v = 0; v < prepared.height; ++v) {
      const double e = lidar->elevation_min + v * lidar->elevation_increment;
      cos_e.push_back(std::cos(e)), sin_e.push_back(std::sin(e));
    }
  }
  for (int v = 0; v < prepared.height; ++v)
    for (int u = 0; u < prepared.width; ++u) {
      const int16_t* lanes = prepared.rays->table.get() + 4 * (std::size_t(v) * prepared.width + u);
      const double f = (65535 - static_cast<int>(static_cast<uint16_t>(lanes[3] + 32768)) + 1) * 1e-3;
      if (!(f > rmin)) continue;
      const Vec3 dir =
          T_base_sensor.linear() * (lidar ? Vec3(cos_e[std::size_t(v)] * cos_a[std::size_t(u)],
                                                 cos_e[std::size_t(v)] * sin_a[std::size_t(u)], sin_e[std::size_t(v)])
                                          : detail::ray_direction(sensor.model, u, v));
      double t0 = 0.0, t1 = 0.0;
      if (!detail::clip_to_box(origin, dir, region, t0, t1)) continue;
      t0 = std::max(t0, rmin), t1 = std::min(t1, f);
      if (!(t1 > t0)) continue;
      const Vec3 start = origin + t0 * dir;
      Vec3i cell((start / r).array().floor().cast<int>());
      cell = cell.cwiseMax(lo).cwiseMin(hi);
      Vec3i step;
      Vec3 t_max, t_delta;
      for (int a = 0; a < 3; ++a) {
        if (dir[a] > 0.0) {
          step[a] = 1, t_max[a] = ((cell[a] + 1) * r - origin[a]) / dir[a], t_delta[a] = r / dir[a];
        } else if (dir[a] < 0.0) {
          step[a] = -1, t_max[a] = (cell[a] * r - origin[a]) / dir[a], t_delta[a] = -r / dir[a];
        } else {
          step[a] = 0, t_max[a] = std::numeric_limits<double>::infinity(), t_delta[a] = t_max[a];
        }
      }
      // The cell shrunk by kCrossShrink, as ray_crosses clips it: per axis the interval [enter, leave] of ray
      // parameter inside the slab (a ray parallel to it: everything or nothing), updated only on the axis stepped.
      // (times the inverse: within an ulp or two of the quotient, far inside the shrink)
      std::array<double, 3> enter, leave;
      const Vec3 inv_dir = dir.cwiseInverse();
      auto slab = [&](int a) {
        const double lo_a = cell[a] * r + kCrossShrink, hi_a = (cell[a] + 1) * r - kCrossShrink;
        if (dir[a] == 0.0) {
          const bool inside = origin[a] >= lo_a && origin[a] <= hi_a;
          enter[a] = inside ? 0.0 : std::numeric_limits<double>::infinity();
          leave[a] = inside ? std::numeric_limits<double>::infinity() : 0.0;
          return;
        }
        double ta = (lo_a - origin[a]) * inv_dir[a], tb = (hi_a - origin[a]) * inv_dir[a];
        if (ta > tb) std::swap(ta, tb);
        enter[a] = ta, leave[a] = tb;
      };
      for (int a = 0; a < 3; ++a) slab(a);
      const double past_min = rmin + kCrossShrink;
      for (int guard = 0; guard < 4 * (dims.sum() + 3); ++guard) {
        // As clip_to_box: c0 = max(0, enters), c1 = min(leaves); crossed when c1 > c0 and c1 > range_min.
        const double c0 = std::max(std::max(0.0, enter[0]), std::max(enter[1], enter[2]));
        const double c1 = std::min(std::min(leave[0], leave[1]), leave[2]);
        if (c1 > c0 && c1 > past_min) {
          const std::size_t k =
              (static_cast<std::size_t>(cell.z() - first.z()) * dims.y() + (cell.y() - first.y())) * dims.x() +
              (cell.x() - first.x());
          bits[k >> 6] |= uint64_t{1} << (k & 63);
        }
        int a = 0;
        if (t_max[1] < t_max[a]) a = 1;
        if (t_max[2] < t_max[a]) a = 2;
        if (t_max[a] > t1) break;
        cell[a] += step[a];
        if (cell[a] < lo[a] || cell[a] > hi[a]) break;
        t_max[a] += t_delta[a];
        slab(a);
      }
    }
  return bits;
}

//! PreparedTable::row_table from level 0 in `t.table`: level 0 transposed (column by column), then per level the
//! min of two windows of the level below, half a window apart.
void build_row_table(int width, int height, PreparedTable& t) {
  t.row_levels = 0;
  while (t.row_levels < kMaxRowLevel && (2 << t.row_levels) <= width) ++t.row_levels;
  const std::size_t level = 4 * std::size_t(width) * height, column = 4 * std::size_t(height);
  t.row_table.assign(level * static_cast<std::size_t>(t.row_levels + 1), kNoRayEntry);
  for (int v = 0; v < height; ++v)
    for (int u = 0; u < width; ++u) {
      std::memcpy(t.row_table.data() + column * u + 4 * std::size_t(v),
                  t.table.get() + 4 * (std::size_t(v) * width + u), 4 * sizeof(int16_t));
    }
  for (int k = 1; k <= t.row_levels; ++k) {
    const int16_t* prev = t.row_table.data() + (k - 1) * level;
    int16_t* next = t.row_table.data() + k * level;
    const std::size_t shift = column * static_cast<std::size_t>(1 << (k - 1));
    const std::size_t valid = column * static_cast<std::size_t>(width - (1 << k) + 1);
    min4(next, prev, prev, prev + shift, prev + shift, valid);
  }
}

//! PreparedTable::min_level: the narrowest window level that a camera's footprint inside the grid can need.
//! A voxel (side r) whose corners lie in front of the camera projects onto the convex hull of its corners'
//! projections, which holds its inscribed ball's image; that ball (radius r/2, centre at distance ≤ D, the box's
//! farthest corner) spans at least fx·(tan(φ + α) − tan(φ − α)) ≥ 2·fx·α ≥ fx·r/D pixels in u, α = asin(r/2 / d)
//! and d ≤ D its centre's distance in the x-z plane (likewise fy·r/D in v). Its bracket (floor and ceil, padded by
//! kUvPad) is then wider than that by more than one ray: at least floor(fx·r/D) + 2 rays, so it reads level
//! floor(log2 of that) or above; nodes hold voxels and have wider footprints. Footprints clamped at the grid's
//! edge read windows reaching past it (RayTable::query). Scanners: 1 (every level).
int table_min_level(const Lattice& lattice, const sensor::Sensor& sensor, const Isometry3& T_base_sensor) {
  const auto* camera = std::get_if<sensor::DepthCamera>(&sensor.model);
  if (camera == nullptr) return 1;
  const double D = detail::max_corner_distance(T_base_sensor.translation(), lattice.bounds());
  if (!(D > 0.0)) return 1;
  const double pixels = std::min(camera->fx, camera->fy) * lattice.resolution() / D * (1.0 - 1e-9);
  if (!(pixels < 1e6)) return 1;
  const auto rays = static_cast<unsigned>(std::floor(pixels)) + 2;
  return std::max(1, static_cast<int>(std::bit_width(rays)) - 1);
}

}  // namespace

PreparedRays prepare_rays(const Lattice& lattice, const sensor::Sensor& sensor, const Isometry3& T_base_sensor,
                          const filter::LabelledRays& rays, const Config& config) {
  return prepare_rays(lattice, sensor, T_base_sensor, rays, config, nullptr);
}

std::shared_ptr<const PreparedTable> reserve_table(const Lattice& lattice, const sensor::Sensor& sensor,
                                                   const Isometry3& T_base_sensor) {
  const auto [width, height] = std::visit(
      [](const auto& m) {
        return std::pair{m.width_rays(), m.height_rays()};
      },
      sensor.model);
  auto table = std::make_shared<PreparedTable>();
  table->min_level = table_min_level(lattice, sensor, T_base_sensor);
  table->table_capacity = RayTable(width, height, table->min_level, nullptr).storage_size();
  table->table.reset(new int16_t[table->table_capacity]);
  // Touched now, so that the first frame finds its pages mapped.
  std::memset(table->table.get(), 0, table->table_capacity * sizeof(int16_t));
  return table;
}

PreparedRays prepare_rays(const Lattice& lattice, const sensor::Sensor& sensor, const Isometry3& T_base_sensor,
                          const filter::LabelledRays& rays, const Config& config,
                          std::shared_ptr<const PreparedTable> recycled) {
  Config unrestricted = config;
  unrestricted.restrict_to = {}, unrestricted.restrict_bits = nullptr;
  detail::validate(lattice, sensor, T_base_sensor, rays, unrestricted);
  const int width = rays.range.width, height = rays.range.height;
  const double rmin = sensor::range_min(sensor.model), rmax = sensor::range_max(sensor.model);
  // A recycled table that nothing else holds is ours to rewrite (it was made mutable, by make_shared, here).
  std::shared_ptr<PreparedTable> prepared_table = recycled && recycled.use_count() == 1
                                                      ? std::const_pointer_cast<PreparedTable>(std::move(recycled))
                                                      : std::make_shared<PreparedTable>();
  recycled.reset();
  prepared_table->min_level = table_min_level(lattice, sensor, T_base_sensor);
  const RayTable shape(width, height, prepared_table->min_level, nullptr);
  prepared_table->table_size = shape.storage_size();
  if (prepared_table->table_capacity < prepared_table->table_size) {
    prepared_table->table.reset(new int16_t[prepared_table->table_size]);  // uninitialised: each entry written once
    prepared_table->table_capacity = prepared_table->table_size;
  }
  prepared_table->row_table.clear(), prepared_table->row_levels = 0;
  // Level 0 and the obstacle points in one pass over the rays (room for every ray reserved: a recycled table's
  // vectors have it already, a fresh one's pages are faulted in only where points are written).
  std::vector<uint32_t>& point_ray = prepared_table->obstacle_rays;
  std::vector<double>& point_value = prepared_table->obstacle_values;
  point_ray.clear(), point_value.clear();
  point_ray.reserve(rays.label.size()), point_value.reserve(rays.label.size());
  fill_level0(rays, rmin, rmax, sensor.invalid, sensor.noise, prepared_table->table.get(), point_ray, point_value);
  std::vector<uint32_t>& row_begin = prepared_table->obstacle_row_begin;
  row_begin.resize(static_cast<std::size_t>(height) + 1);
  for (int v = 0; v <= height; ++v) {  // the rays ascend: row v's points start at the first ray of row v or after
    row_begin[static_cast<std::size_t>(v)] = static_cast<uint32_t>(
        std::lower_bound(point_ray.begin(), point_ray.end(), static_cast<uint32_t>(std::size_t(v) * width)) -
        point_ray.begin());
  }
  std::vector<int16_t> scratch;
  shape.build(prepared_table->table.get(), scratch);
  if (std::holds_alternative<sensor::Lidar>(sensor.model)) build_row_table(width, height, *prepared_table);
  PreparedRays prepared{lattice, sensor, T_base_sensor, config.free_space, width, height, {}, nullptr};
  prepared.obstacle_cells = detail::bin_points(lattice, sensor, T_base_sensor, width, prepared_table->obstacle_rays,
                                               prepared_table->obstacle_values, prepared_table->obstacle_row_begin);
  prepared.rays = std::move(prepared_table);
  return prepared;
}

PreparedRays place_prepared(const PreparedRays& prepared, const Isometry3& T_base_sensor) {
  if (!prepared.rays) throw std::invalid_argument("sensor '" + prepared.sensor.name + "': rays: not prepared");
  if (!T_base_sensor.matrix().allFinite()) {
    throw std::invalid_argument("sensor '" + prepared.sensor.name + "': T_base_sensor: not finite");
  }
  const PreparedTable& t = *prepared.rays;
  return PreparedRays{prepared.lattice,
                      prepared.sensor,
                      T_base_sensor,
                      prepared.free_space,
                      prepared.width,
                      prepared.height,
                      detail::bin_points(prepared.lattice, prepared.sensor, T_base_sensor, prepared.width,
                                         t.obstacle_rays, t.obstacle_values, t.obstacle_row_begin),
                      prepared.rays};
}

SensorSets compute_sensor_sets(const PreparedRays& prepared, const Config& config) {
  SensorSets sets;
  compute_sensor_sets_into(prepared, config, sets);
  return sets;
}

namespace {

//! compute_sensor_bits_into; `columns_allowed` false: the reference, a lidar in any pose too by the node hierarchy
//! and an upright scanner's azimuths computed at every corner (Frame::upright false).
//! `settle` false: no node settled whole (Frame::settle).
void compute_into(const PreparedRays& prepared, const Config& config, SensorBits& sets, bool columns_allowed,
                  bool settle = true) {
  const Lattice& lattice = prepared.lattice;
  const sensor::Sensor& sensor = prepared.sensor;
  if (config.method != Method::projection) {
    throw std::invalid_argument("sensor '" + sensor.name + "': method: prepared rays serve the projection only");
  }
  detail::validate_restriction(lattice, sensor, config);
  if (!prepared.rays) throw std::invalid_argument("sensor '" + sensor.name + "': rays: not prepared");
  const std::size_t n = lattice.size(), word_count = (n + 63) / 64;
  const bool all = config.outputs == Outputs::all;
  // A set of this size from the last call is zero outside the words that call wrote: only those are cleared (at
  // 0.02 m a scan plane's few layers instead of 6.9 M cells per set). Any other storage is cleared whole.
  const std::size_t clear_begin = std::min(sets.written_begin, word_count),
                    clear_end = std::min(sets.written_end, word_count);
  auto clear = [&](fuse::CellBits& bits) {
    if (bits.size() == n && bits.word_count() == word_count) {
      if (clear_begin < clear_end) std::fill(bits.words() + clear_begin, bits.words() + clear_end, uint64_t{0});
    } else {
      bits.assign(n);  // reuses the storage it has
    }
  };
  for (fuse::CellBits* bits : {&sets.P, &sets.O, &sets.F}) clear(*bits);
  for (fuse::CellBits* bits : {&sets.R, &sets.U, &sets.V}) {
    if (all) {
      clear(*bits);
    } else {
      *bits = fuse::CellBits();  // released
    }
  }
  // The words this call writes: the obstacle points' and (below) those of the cells it classifies.
  sets.written_begin = word_count, sets.written_end = 0;
  auto written = [&](std::size_t first_cell, std::size_t last_cell) {
    sets.written_begin = std::min(sets.written_begin, first_cell >> 6);
    sets.written_end = std::max(sets.written_end, (last_cell >> 6) + 1);
  };
  for (const std::size_t index : prepared.obstacle_cells) {
    if (Members(config)(index)) sets.P.set(index), written(index, index);
  }
  const Isometry3& T_base_sensor = prepared.T_base_sensor;
  const Isometry3 T_sensor_base = T_base_sensor.inverse();
  const bool planar = std::holds_alternative<sensor::LaserScanner>(sensor.model);
  const auto* camera = std::get_if<sensor::DepthCamera>(&sensor.model);
  const RayTable table(prepared.width, prepared.height, prepared.rays->min_level, prepared.rays->table.get());
  Vec3i lo, hi;
  {
    const Restriction everything(lattice, Members(Config{}), Vec3i::Zero(), -Vec3i::Ones());  // not read here
    const Frame bounds_frame{lattice,
                             sensor,
                             T_base_sensor,
                             config,
                             prepared.width,
                             prepared.height,
                             sensor::range_min(sensor.model),
                             sensor::range_max(sensor.model),
                             table,
                             T_base_sensor.translation(),
                             T_sensor_base,
                             camera,
                             planar,
                             0.0,
                             everything,
                             false,
                             nullptr,
                             true};
    reachable_cells(bounds_frame, detail::max_corner_distance(T_base_sensor.translation(), lattice.bounds()), lo, hi);
  }
  if ((hi.array() < lo.array()).any()) return;
  // The restriction's members within the reachable cells only (a scan plane's few layers, not the whole mask).
  const Restriction restriction(lattice, Members(config), lo - lattice.min_cell(), hi - lattice.min_cell());
  if (restriction.empty_region()) return;
  if (!restriction.members.all()) {  // only the restriction's bounding box
    lo = lo.cwiseMax(restriction.lo + lattice.min_cell()), hi = hi.cwiseMin(restriction.hi + lattice.min_cell());
  }
  if ((hi.array() < lo.array()).any()) return;
  written(lattice.index(lo), lattice.index(hi));  // every cell classified lies in [lo, hi]
  // Scanners that may free space: the cells their rays cross, once, instead of a search per voxel. A lidar goes
  // column by column when upright (classify_lidar_columns), else voxel by voxel (classify_lidar_voxels); both find
  // a crossing ray per voxel among its bracket's, without these bits.
  const bool is_lidar = std::holds_alternative<sensor::Lidar>(sensor.model);
  const bool columns = columns_allowed && is_lidar && upright(T_base_sensor);
  const bool lidar_voxels = columns_allowed && is_lidar && !columns;
  const double cross = cross_distance(sensor.model, lattice.resolution());
  std::vector<uint64_t> crossed;
  if (!columns && !lidar_voxels && camera == nullptr && (!planar || config.free_space == FreeSpace::paper)) {
    crossed = crossed_cells(lattice, sensor, T_base_sensor, prepared, lo, hi);
  }
  const Frame frame{lattice,
                    sensor,
                    T_base_sensor,
                    config,
                    prepared.width,
                    prepared.height,
                    sensor::range_min(sensor.model),
                    sensor::range_max(sensor.model),
                    table,
                    T_base_sensor.translation(),
                    T_sensor_base,
                    camera,
                    planar,
                    cross,
                    restriction,
                    columns_allowed && camera == nullptr && upright(T_base_sensor),
                    crossed.empty() ? nullptr : crossed.data(),
                    settle,
                    !all && planar && config.free_space == FreeSpace::strict};
  const Out out{sets.P.words(),
                sets.O.words(),
                all ? sets.R.words() : nullptr,
                all ? sets.U.words() : nullptr,
                sets.F.words(),
                all ? sets.V.words() : nullptr};
  if (columns) {
    classify_lidar_columns(frame, *prepared.rays, lo, hi, out);
  } else if (lidar_voxels) {
    classify_lidar_voxels(frame, *prepared.rays, lo, hi, out);
  } else {
    classify_node(frame, lo, hi, out);
  }
}

//! Per byte value b: the 8 bytes whose byte k in memory is bit k of b (for either byte order).
constexpr std::array<uint64_t, 256> kSpread = [] {
  std::array<uint64_t, 256> t{};
  constexpr bool little = std::endian::native == std::endian::little;
  for (std::size_t b = 0; b < 256; ++b)
    for (std::size_t k = 0; k < 8; ++k) t[b] |= static_cast<uint64_t>((b >> k) & 1) << (8 * (little ? k : 7 - k));
  return t;
}();

//! `bits` as a byte mask (0 / 1 per cell) in `mask`, reusing its storage.
void expand(const fuse::CellBits& bits, VoxelMask& mask) {
  const std::size_t n = bits.size();
  // Another size: zeroed once here, then only the words with members written; the same size: every word written.
  const bool zeroed = mask.size() != n;
  if (zeroed) mask.assign(n, 0);
  uint8_t* out = mask.data();
  const uint64_t* words = bits.words();
  for (std::size_t w = 0; w < bits.word_count(); ++w) {
    const std::size_t first = w << 6, count = std::min<std::size_t>(64, n - first);
    const uint64_t word = words[w];
    if (word == 0) {
      if (!zeroed) std::memset(out + first, 0, count);
      continue;
    }
    if (count < 64) {
      for (std::size_t k = 0; k < count; ++k) out[first + k] = static_cast<uint8_t>((word >> k) & 1);
      continue;
    }
    // Eight cells at a time: byte k of kSpread[b] is bit k of b.
    for (std::size_t k = 0; k < 8; ++k) {
      const uint64_t bytes = kSpread[(word >> (8 * k)) & 0xFF];
      std::memcpy(out + first + 8 * k, &bytes, 8);
    }
  }
}

//! The bit sets as byte masks; sets left out (size 0) released.
void expand_all(const SensorBits& bits, SensorSets& sets) {
  for (const auto& [from, to] : {std::pair{&bits.P, &sets.P},
                                 {&bits.O, &sets.O},
                                 {&bits.R, &sets.R},
                                 {&bits.U, &sets.U},
                                 {&bits.F, &sets.F},
                                 {&bits.V, &sets.V}}) {
    if (from->size() == 0) {
      VoxelMask().swap(*to);
    } else {
      expand(*from, *to);
    }
  }
}

}  // namespace

void compute_sensor_bits_into(const PreparedRays& prepared, const Config& config, SensorBits& bits) {
  compute_into(prepared, config, bits, true);
}

void compute_sensor_sets_into(const PreparedRays& prepared, const Config& config, SensorSets& sets) {
  SensorBits bits;
  compute_into(prepared, config, bits, true);
  expand_all(bits, sets);
}

SensorSets detail::compute_sensor_sets_by_voxels(const PreparedRays& prepared, const Config& config) {
  SensorBits bits;
  compute_into(prepared, config, bits, false, false);
  SensorSets sets;
  expand_all(bits, sets);
  return sets;
}

SensorSets detail::compute_sensor_sets_by_nodes(const PreparedRays& prepared, const Config& config) {
  SensorBits bits;
  compute_into(prepared, config, bits, false);
  SensorSets sets;
  expand_all(bits, sets);
  return sets;
}

SensorSets classify_projection(const Lattice& lattice, const sensor::Sensor& sensor, const Isometry3& T_base_sensor,
                               const filter::LabelledRays& rays, const Config& config) {
  detail::validate(lattice, sensor, T_base_sensor, rays, config);
  Config projection = config;
  projection.method = Method::projection;
  return compute_sensor_sets(prepare_rays(lattice, sensor, T_base_sensor, rays, config), projection);
}

SensorSets detail::compute_sensor_sets_unsettled(const PreparedRays& prepared, const Config& config) {
  SensorBits bits;
  compute_into(prepared, config, bits, true, false);
  SensorSets sets;
  expand_all(bits, sets);
  return sets;
}

}  // namespace closerange::classify
