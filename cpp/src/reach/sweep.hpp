#pragma once
//! Internals of the reachability sweep shared by its algorithms (one file per kind of sweep):
//! the working grid, a joint prepared for sweeping, and the sweep entry points. Private to
//! cpp/src/reach. The correctness argument of each sweep is in docs/reachability.md.
#include <closerange/core/lattice.hpp>
#include <closerange/core/types.hpp>

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <vector>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

namespace closerange::reach::detail {

constexpr float kInf = std::numeric_limits<float>::infinity();
constexpr double kPi = 3.14159265358979323846;
constexpr double kEps = 1e-9;  // [m] slack on every geometric test, for rounding in the sweep

//! ⌊v⌋ for |v| < 2^31, without the libm call.
inline int floor_int(double v) {
  const int i = static_cast<int>(v);
  return i - (v < static_cast<double>(i));
}

//! A double time rounded down to float, so that stored times stay lower bounds.
inline float time_down(double t) {
  float f = static_cast<float>(t);
  if (static_cast<double>(f) > t) f = std::nextafter(f, 0.0f);
  return f;
}

struct Bounds {
  Vec3 lo = Vec3::Constant(std::numeric_limits<double>::infinity());
  Vec3 hi = Vec3::Constant(-std::numeric_limits<double>::infinity());
  bool empty() const { return !(lo.x() <= hi.x()); }
  void add(const Vec3& p) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  void add(const Bounds& b) {
    if (b.empty()) return;
    lo = lo.cwiseMin(b.lo);
    hi = hi.cwiseMax(b.hi);
  }
  void grow(double m) {
    if (empty()) return;
    lo.array() -= m;
    hi.array() += m;
  }
};

//! A joint motion prepared for sweeping.
struct Sweep {
  bool prismatic = false;
  Vec3 axis = Vec3::UnitZ();
  Vec3 origin = Vec3::Zero();
  double lower = 0.0, upper = 0.0;  // reachable interval, lower <= 0 <= upper
  double inv_velocity = 0.0;        // 1 / v, 0 for an infinite velocity
  int aligned = -1;                 // lattice axis the joint axis is parallel to, or -1
};

//! A cell of an intermediate set: global internal cell index (cell K covers [K·h, (K+1)·h)) and time.
struct Entry {
  Vec3i cell;
  float time;
};

//! Scratch grids and lists, reused per thread; every grid cell is +inf between stages.
struct Scratch {
  std::vector<float> in, out;
  std::vector<float> blocks;   // WorkGrid's bounds of the block times (2×2×2 cells of out each)
  std::vector<uint8_t> stale;  // per block: its cells may have been lowered since its bound was made exact
  std::vector<uint32_t> in_list, out_list;
  bool dirty = false;
};
//! The internal working grid at edge h, aligned with the lattice (cell K covers [K·h, (K+1)·h)).
class WorkGrid {
 public:
  static constexpr int kLanes = 4;  //!< cells of a row that mark() tests at once
  //! A grid over cells [lo, lo + dims) on the scratch buffers (which must be all +inf).
  WorkGrid(double h, const Vec3i& lo, const Vec3i& dims, Scratch& scratch)
      : h_(h),
        inv_h_(1.0 / h),
        lo_(lo),
        dims_(dims),
        in_(scratch.in),
        out_(scratch.out),
        in_list_(scratch.in_list),
        out_list_(scratch.out_list),
        blocks_(scratch.blocks),
        stale_(scratch.stale) {
    const std::size_t n = static_cast<std::size_t>(dims.x()) * dims.y() * dims.z();
    if (in_.size() < n) {
      in_.resize(n, kInf);
      out_.resize(n + kLanes, kInf);  // (mark reads whole groups of kLanes cells; the tail stays +inf)
    }
    bdims_ = (dims.array() + 1) / 2;
    bsx_ = static_cast<std::size_t>(bdims_.x());
    bsxy_ = bsx_ * static_cast<std::size_t>(bdims_.y());
    const std::size_t n_blocks = bsxy_ * static_cast<std::size_t>(bdims_.z());
    if (blocks_.size() < n_blocks + kLanes) {
      blocks_.resize(n_blocks + kLanes, kInf);  // (all_marked_by reads whole groups of kLanes blocks)
      stale_.resize(n_blocks + kLanes, 1);
    }
    sx_ = dims.x();
    sxy_ = static_cast<std::size_t>(dims.x()) * dims.y();
    sx32_ = static_cast<uint32_t>(sx_);
    sxy32_ = static_cast<uint32_t>(sxy_);
    half_ = 0.5 * h;
    half_diag_ = 0.5 * std::sqrt(3.0) * h;
  }

  double h() const { return h_; }
  const Vec3i& lo() const { return lo_; }
  const Vec3i& dims() const { return dims_; }
  Vec3i cell(uint32_t index) const {  // (two 32-bit divisions: the grid holds at most 2^32 cells)
    const uint32_t z = index / sxy32_, rest = index - z * sxy32_, y = rest / sx32_;
    return Vec3i(static_cast<int>(rest - y * sx32_), static_cast<int>(y), static_cast<int>(z));
  }
  uint32_t index(int x, int y, int z) const { return static_cast<uint32_t>((z * sxy_) + y * sx_ + x); }
  Vec3 centre(const Vec3i& rel) const { return ((lo_ + rel).cast<double>().array() + 0.5).matrix() * h_; }

  //! Adds an entry to the input set (minimum time per cell); the cell must lie in the grid.
  void add_input(const Entry& e) {
    const Vec3i rel = e.cell - lo_;
    const uint32_t index = this->index(rel.x(), rel.y(), rel.z());
    const float time = e.time;
    float& c = in_[index];
    if (time < c) {
      if (c == kInf) in_list_.push_back(index);
      c = time;
    }
  }
  //! Adds every cell whose closed box meets the ball (centre, radius) to the input set at `time`
  //! (the ball lies in the union of those boxes); the cells must lie in the grid.
  void add_ball_input(const Vec3& centre, double radius, float time) {
    const double r = radius + kEps;
    int first[3], last[3];
    for (int a = 0; a < 3; ++a) {
      first[a] = floor_int((centre[a] - r) * inv_h_) - lo_[a];
      last[a] = floor_int((centre[a] + r) * inv_h_) - lo_[a];
      if (first[a] < 0 || last[a] >= dims_[a]) {
        clipped_ = true;
        first[a] = std::max(first[a], 0);
        last[a] = std::min(last[a], dims_[a] - 1);
      }
    }
    auto gap2 = [&](int a, int k) {
      const double box_lo = (lo_[a] + k) * h_;
      const double g = std::max(std::max(0.0, box_lo - centre[a]), centre[a] - (box_lo + h_));
      return g * g;
    };
    const double r2 = r * r;
    for (int z = first[2]; z <= last[2]; ++z) {
      const double dz2 = gap2(2, z);
      if (dz2 > r2) continue;
      for (int y = first[1]; y <= last[1]; ++y) {
        const double dyz2 = dz2 + gap2(1, y);
        if (dyz2 > r2) continue;
        for (int x = first[0]; x <= last[0]; ++x) {
          if (dyz2 + gap2(0, x) > r2) continue;
          const uint32_t i = index(x, y, z);
          float& c = in_[i];
          if (time < c) {
            if (c == kInf) in_list_.push_back(i);
            c = time;
          }
        }
      }
    }
  }
  const std::vector<uint32_t>& input_list() const { return in_list_; }
  float input_time(uint32_t index) const { return in_[index]; }
  std::size_t stride(int axis) const { return axis == 0 ? 1 : (axis == 1 ? sx_ : sxy_); }
  void set_clipped() { clipped_ = true; }

  //! True when the input cell has a neighbour (on the axes flagged in `axes`) of larger time.
  bool on_boundary(const Vec3i& c, float time, const bool axes[3]) const {
    for (int a = 0; a < 3; ++a) {
      if (!axes[a]) continue;
      if (c[a] == 0 || c[a] == dims_[a] - 1) return true;
      const std::size_t stride = a == 0 ? 1 : (a == 1 ? sx_ : sxy_);
      const std::size_t i = index(c.x(), c.y(), c.z());
      if (in_[i - stride] > time || in_[i + stride] > time) return true;
    }
    return false;
  }

  //! The input time of the cell next to c on axis a towards `side` (±1); +inf beyond the grid.
  float neighbour_time(const Vec3i& c, int a, int side) const {
    if (side < 0 ? c[a] == 0 : c[a] == dims_[a] - 1) return kInf;
    const std::size_t i = index(c.x(), c.y(), c.z());
    return in_[side < 0 ? i - stride(a) : i + stride(a)];
  }

  void clear_input() {
    for (uint32_t i : in_list_) in_[i] = kInf;
    in_list_.clear();
  }

  void mark_output(uint32_t index, float time) {
    float& c = out_[index];
    if (time < c) {
      if (c == kInf) out_list_.push_back(index);
      c = time;
      if (blocks_on_) stale_[block_index(cell(index))] = 1;
    }
  }

  //! From now on mark() skips a ball whose cells all hold a time no later than its own already (it
  //! would change nothing, docs/reachability.md (b′)): each block of 2×2×2 output cells keeps an
  //! upper bound of their times, +inf at first and made exact when a test finds it too late and the
  //! block's cells were lowered since it was last made exact. Marking only lowers cells, so every
  //! bound stays an upper bound; take_output, which raises the cells to +inf, resets the blocks.
  void use_blocks() { blocks_on_ = blocks_used_ = true; }

  //! Marks every cell whose closed box meets both the box [s − e, s + e] and the ball (s, radius);
  //! on an axis a with fixed[a] ≥ 0 only that cell index (the motion keeps the coordinate).
  void mark(const Vec3& s, const Vec3& e, double radius, const Vec3i& fixed, float time) {
    double lo[3], hi[3];
    for (int a = 0; a < 3; ++a) {
      const double ext = std::min(e[a], radius) + kEps;
      lo[a] = s[a] - ext;
      hi[a] = s[a] + ext;
    }
    mark_range(s, lo, hi, radius, fixed, time);
  }
  //! Marks every cell whose closed box meets both the box [lo, hi] and the ball (s, radius); fixed
  //! axes as mark().
  void mark_in_box(const Vec3& s, const Vec3& lo, const Vec3& hi, double radius, const Vec3i& fixed, float time) {
    double l[3], u[3];
    for (int a = 0; a < 3; ++a) {
      l[a] = std::max(lo[a], s[a] - radius) - kEps;
      u[a] = std::min(hi[a], s[a] + radius) + kEps;
    }
    mark_range(s, l, u, radius, fixed, time);
  }

 private:
  //! mark() on the cells meeting [lo, hi] (kEps included).
  void mark_range(const Vec3& s, const double lo[3], const double hi[3], double radius, const Vec3i& fixed,
                  float time) {
    int first[3], last[3];
    for (int a = 0; a < 3; ++a) {
      if (fixed[a] >= 0) {
        first[a] = last[a] = fixed[a];
        continue;
      }
      first[a] = floor_int(lo[a] * inv_h_) - lo_[a];
      last[a] = floor_int(hi[a] * inv_h_) - lo_[a];
      if (first[a] < 0 || last[a] >= dims_[a]) {
        clipped_ = true;
        first[a] = std::max(first[a], 0);
        last[a] = std::min(last[a], dims_[a] - 1);
      }
    }
    // (clipped_ is already set; a ball right after one that lowered cells, the next sample of the same
    // shape usually, is marked without the test: it seldom passes there)
    if (blocks_on_ && !last_lowered_ && all_marked_by(first, last, time)) return;
    const double r2 = (radius + kEps) * (radius + kEps);
#if defined(__SSE2__)
    if (!scalar_rows_ && last[0] - first[0] < kLanes && last[1] - first[1] < kLanes && last[2] - first[2] < kLanes) {
      last_lowered_ = mark_small(s, first, last, r2, fixed, time);  // (the common case: a ball of about a cell)
      return;
    }
#endif
    // Squared distance from s to the slab of each cell k on each axis (0 on a fixed axis), once per
    // axis; a cell is marked when the three sum to at most r2 (the closed box meets the ball).
    for (int a = 0; a < 3; ++a) {
      // (on x whole groups of kLanes cells: the cells past last[0] get +inf, never within the ball)
      const std::size_t n = static_cast<std::size_t>(last[a] - first[a] + 1);
      const std::size_t n_padded = a == 0 ? (n + kLanes - 1) / kLanes * kLanes : n;
      if (gap_[a].size() < n_padded) gap_[a].resize(n_padded);
      double* g = gap_[a].data();
      std::fill(g + n, g + n_padded, std::numeric_limits<double>::infinity());
      if (fixed[a] >= 0) {
        g[0] = 0.0;
        continue;
      }
      for (int k = first[a]; k <= last[a]; ++k) {
        const double box_lo = (lo_[a] + k) * h_;
        const double d = std::max(std::max(0.0, box_lo - s[a]), s[a] - (box_lo + h_));
        g[k - first[a]] = d * d;
      }
    }
    const double* gx = gap_[0].data() - first[0];
    const double* gy = gap_[1].data() - first[1];
    const double* gz = gap_[2].data() - first[2];
    bool lowered = false;
    for (int z = first[2]; z <= last[2]; ++z) {
      const double dz2 = gz[z];
      if (dz2 > r2) continue;
      for (int y = first[1]; y <= last[1]; ++y) {
        const double dyz2 = dz2 + gy[y];
        if (dyz2 > r2) continue;
        const double rest = r2 - dyz2;
        const std::size_t row_index = z * sxy_ + y * sx_;
        float* row = out_.data() + row_index;
#if defined(__SSE2__)
        if (!scalar_rows_) {
          // kLanes cells at a time: those within the ball (gap ≤ rest) and later than `time`; mostly
          // none (most balls change nothing), so one compare of the group and no branch per cell.
          const __m128d vrest = _mm_set1_pd(rest);
          const __m128 vtime = _mm_set1_ps(time);
          for (int x = first[0]; x <= last[0]; x += kLanes) {
            const int in = _mm_movemask_pd(_mm_cmple_pd(_mm_loadu_pd(gx + x), vrest)) |
                           (_mm_movemask_pd(_mm_cmple_pd(_mm_loadu_pd(gx + x + 2), vrest)) << 2);
            int hit = in & _mm_movemask_ps(_mm_cmplt_ps(vtime, _mm_loadu_ps(row + x)));
            if (hit == 0) continue;
            lowered = true;
            do {
              lower_cell(row, row_index, x + __builtin_ctz(static_cast<unsigned>(hit)), y, z, time);
              hit &= hit - 1;
            } while (hit != 0);
          }
          continue;
        }
#endif
        // The cells within the ball form one run along the row (the gap is convex in x).
        int x0 = first[0], x1 = last[0];
        while (x0 <= x1 && gx[x0] > rest) ++x0;
        while (x1 >= x0 && gx[x1] > rest) --x1;
        for (int x = x0; x <= x1; ++x) {
          if (time < row[x]) {
            lower_cell(row, row_index, x, y, z, time);
            lowered = true;
          }
        }
      }
    }
    last_lowered_ = lowered;
  }

 public:
  //! mark() one cell at a time along each row (the reference of its grouped row test; test only).
  void use_scalar_rows() { scalar_rows_ = true; }

  //! Moves the output set out (entries), leaving the output grid all +inf.
  void take_output(std::vector<Entry>& into) {
    for (uint32_t i : out_list_) {
      const Vec3i c = cell(i);
      into.push_back(Entry{lo_ + c, out_[i]});
      out_[i] = kInf;
      if (blocks_used_) {
        blocks_[block_index(c)] = kInf;
        stale_[block_index(c)] = 1;
      }
    }
    out_list_.clear();
    blocks_on_ = blocks_used_ = false;
  }
  bool clipped() const { return clipped_; }
  double half() const { return half_; }
  double half_diag() const { return half_diag_; }

 private:
  double h_, inv_h_;
  Vec3i lo_, dims_;
  std::vector<float>& in_;
  std::vector<float>& out_;
  std::vector<uint32_t>& in_list_;
  std::vector<uint32_t>& out_list_;
  std::size_t sx_ = 0, sxy_ = 0;
  uint32_t sx32_ = 1, sxy32_ = 1;
  double half_ = 0.0, half_diag_ = 0.0;
  bool clipped_ = false;
  std::vector<float>& blocks_;
  std::vector<uint8_t>& stale_;
  Vec3i bdims_;
  std::size_t bsx_ = 0, bsxy_ = 0;
  bool blocks_on_ = false, blocks_used_ = false, last_lowered_ = false;
  bool scalar_rows_ = false;

  //! Lowers output cell x of the row (row_index its first cell's index) to `time`.
  void lower_cell(float* row, std::size_t row_index, int x, int y, int z, float time) {
    if (row[x] == kInf) out_list_.push_back(static_cast<uint32_t>(row_index + x));
    row[x] = time;
    if (blocks_on_) stale_[block_index(Vec3i(x, y, z))] = 1;
  }

  std::size_t block_index(const Vec3i& c) const {
    return static_cast<std::size_t>(c.z() >> 1) * bsxy_ + static_cast<std::size_t>(c.y() >> 1) * bsx_ +
           static_cast<std::size_t>(c.x() >> 1);
  }
  //! The largest output time of the cells of block (bx, by, bz).
  float block_time(int bx, int by, int bz) const {
    const int x0 = 2 * bx, y0 = 2 * by, z0 = 2 * bz;
    if (x0 + 1 < dims_.x() && y0 + 1 < dims_.y() && z0 + 1 < dims_.z()) {  // (a whole block: the common case)
      const float* c = out_.data() + index(x0, y0, z0);
      const float* d = c + sxy_;
      return std::max(std::max(std::max(c[0], c[1]), std::max(c[sx_], c[sx_ + 1])),
                      std::max(std::max(d[0], d[1]), std::max(d[sx_], d[sx_ + 1])));
    }
    const int x1 = std::min(2 * bx + 1, dims_.x() - 1), y1 = std::min(2 * by + 1, dims_.y() - 1),
              z1 = std::min(2 * bz + 1, dims_.z() - 1);
    float m = -kInf;
    for (int z = 2 * bz; z <= z1; ++z) {
      for (int y = 2 * by; y <= y1; ++y) {
        const float* row = out_.data() + index(0, y, z);
        for (int x = 2 * bx; x <= x1; ++x) m = std::max(m, row[x]);
      }
    }
    return m;
  }
  //! True when every output cell of the blocks meeting cells [first, last] holds a time ≤ `time`;
  //! a block whose bound is later is made exact first.
  [[gnu::noinline]] bool all_marked_by(const int first[3], const int last[3], float time) {
    const int bx0 = first[0] >> 1, bx1 = last[0] >> 1;
#if defined(__SSE2__)
    // A row of at most kLanes blocks whose bounds are all ≤ time in one compare (the common case).
    const __m128 vtime = _mm_set1_ps(time);
    const int row_mask = bx1 - bx0 < kLanes ? (1 << (bx1 - bx0 + 1)) - 1 : 0;
#endif
    for (int bz = first[2] >> 1; bz <= last[2] >> 1; ++bz) {
      for (int by = first[1] >> 1; by <= last[1] >> 1; ++by) {
        float* b = blocks_.data() + static_cast<std::size_t>(bz) * bsxy_ + static_cast<std::size_t>(by) * bsx_;
#if defined(__SSE2__)
        if (row_mask != 0 && (_mm_movemask_ps(_mm_cmple_ps(_mm_loadu_ps(b + bx0), vtime)) & row_mask) == row_mask) {
          continue;
        }
#endif
        for (int bx = bx0; bx <= bx1; ++bx) {
          if (b[bx] <= time) continue;
          uint8_t& st = stale_[static_cast<std::size_t>(b + bx - blocks_.data())];
          if (!st) return false;
          b[bx] = block_time(bx, by, bz);
          st = 0;
          if (!(b[bx] <= time)) return false;
        }
      }
    }
    return true;
  }
  std::vector<double> gap_[3];  // mark's squared gaps per cell index on each axis

#if defined(__SSE2__)
  //! mark_range() when every axis spans at most kLanes cells, with the same arithmetic: the squared
  //! gaps in fixed arrays (+inf past the span), each row's cells tested as one group; true when a
  //! cell was lowered.
  bool mark_small(const Vec3& s, const int first[3], const int last[3], double r2, const Vec3i& fixed, float time) {
    alignas(16) double g[3][kLanes];
    const __m128d zero = _mm_setzero_pd(), inf = _mm_set1_pd(std::numeric_limits<double>::infinity());
    const __m128d h = _mm_set1_pd(h_);
    for (int a = 0; a < 3; ++a) {
      if (fixed[a] >= 0) {
        _mm_store_pd(g[a], _mm_set_pd(std::numeric_limits<double>::infinity(), 0.0));
        _mm_store_pd(g[a] + 2, inf);
        continue;
      }
      const int base = lo_[a] + first[a], n = last[a] - first[a] + 1;
      const __m128d sa = _mm_set1_pd(s[a]);
      for (int k = 0; k < kLanes; k += 2) {
        // box_lo = (lo + k)·h; d = max(max(0, box_lo − s), s − (box_lo + h)); g = d² (or +inf past n)
        const __m128d box_lo = _mm_mul_pd(_mm_set_pd(base + k + 1, base + k), h);
        const __m128d d = _mm_max_pd(_mm_max_pd(zero, _mm_sub_pd(box_lo, sa)), _mm_sub_pd(sa, _mm_add_pd(box_lo, h)));
        const __m128d valid = _mm_castsi128_pd(_mm_cmplt_epi32(_mm_set_epi32(k + 1, k + 1, k, k), _mm_set1_epi32(n)));
        _mm_store_pd(g[a] + k, _mm_or_pd(_mm_and_pd(valid, _mm_mul_pd(d, d)), _mm_andnot_pd(valid, inf)));
      }
    }
    const __m128 vtime = _mm_set1_ps(time);
    const __m128d gx01 = _mm_load_pd(g[0]), gx23 = _mm_load_pd(g[0] + 2);
    // (locals: the stores below could alias the members, which the compiler would reload every row)
    const std::size_t sx = sx_, sxy = sxy_;
    float* const out = out_.data();
    bool lowered = false;
    for (int z = first[2]; z <= last[2]; ++z) {
      const double dz2 = g[2][z - first[2]];
      if (dz2 > r2) continue;
      for (int y = first[1]; y <= last[1]; ++y) {
        const double dyz2 = dz2 + g[1][y - first[1]];
        if (dyz2 > r2) continue;
        const __m128d rest = _mm_set1_pd(r2 - dyz2);
        const std::size_t row_index = z * sxy + y * sx;
        float* row = out + row_index;
        int hit = (_mm_movemask_pd(_mm_cmple_pd(gx01, rest)) | (_mm_movemask_pd(_mm_cmple_pd(gx23, rest)) << 2)) &
                  _mm_movemask_ps(_mm_cmplt_ps(vtime, _mm_loadu_ps(row + first[0])));
        if (hit == 0) continue;
        lowered = true;
        do {
          lower_cell(row, row_index, first[0] + __builtin_ctz(static_cast<unsigned>(hit)), y, z, time);
          hit &= hit - 1;
        } while (hit != 0);
      }
    }
    return lowered;
  }
#endif
};

//! What is swept: a closed cube (edge h, centre) or a ball (radius) about a point.
struct Shape {
  Vec3 centre;
  bool cube = false;
  double radius = 0.0;  // ball radius; for a cube (√3/2)·h
  Vec3i cell;           // grid cell of a cube
};

//! The lower bound of |δ| / v over the piece [lo, hi].
inline double piece_time(double lo, double hi, double inv_velocity) {
  const double d = (lo <= 0.0 && hi >= 0.0) ? 0.0 : std::min(std::abs(lo), std::abs(hi));
  return d * inv_velocity;
}

//! Sides of δ = 0 a sampled sweep covers: bit kPositive the pieces meeting δ ≥ 0, kNegative δ ≤ 0.
constexpr int kPositive = 1, kNegative = 2, kBothSides = 3;

//! Sweeps a shape through the joint's interval into the output grid (sampled; docs/reachability.md
//! (b)): through the pieces on the `sides` of δ = 0 (every piece for kBothSides).
void sweep_shape(WorkGrid& grid, const Sweep& j, const Shape& shape, float time, double step, double time_step,
                 int sides = kBothSides);

//! The sides of δ = 0 (kPositive, kNegative) through which joint j can carry a point of the input
//! cube c (time t) out through a face towards a neighbour of larger time, on the axes flagged in
//! `axes` (docs/reachability.md (c')); 0 when it has no such neighbour.
int front_sides(const WorkGrid& grid, const Sweep& j, const Vec3i& c, float t, const bool axes[3]);

//! The input cells of `grid` swept by sampling (docs/reachability.md (b)–(d)): each cell at δ = 0,
//! and the cells on the boundary of a sublevel set of time (c) as cubes through the interval —
//! with `front`, each only through the sides of δ = 0 of front_sides (c').
void sweep_cells_sampled(WorkGrid& grid, const Sweep& j, double step, double time_step, bool front = true);
//! The balls (centres[i], radius[i]) for i in ids, at time 0, swept by sampling.
void sweep_balls(WorkGrid& grid, const Sweep& j, const Points3& centres, const std::vector<double>& radius,
                 const std::vector<int>& ids, double step, double time_step);

//! Lower bounds of the time to move a cell k steps along a line: τ(k) = (k − 1)⁺ · step / v, k = 0..k_max.
std::vector<float> shift_times(int k_max, double step, double inv_velocity);
//! The largest shift (in cells of `step`) that a displacement in [0, d] can reach: (k − 1)·step < d.
inline int max_shift(double d, double step) { return d > 0.0 ? static_cast<int>(std::floor(d / step)) + 1 : 0; }
//! The exact 1D min–max sweep along a line (docs/reachability.md (e)); see sweep_aligned.cpp.
void line_sweep(const float* in, int n, int k_pos, int k_neg, const std::vector<float>& tau, bool cyclic, float* out);

//! The polar table of a vertical axis over the columns of a grid (sweep_aligned.cpp, docs (e)).
struct PolarColumns {
  struct Span {
    int ring, first, count;  //!< a cyclic bin range of one ring
  };
  int n_rings = 0;
  std::vector<int> ring_bins, ring_offset;  //!< bins per ring; first polar cell of each ring (n_rings + 1)
  std::vector<uint32_t> span_begin;         //!< per column (y·nx + x) its spans [span_begin[c], span_begin[c + 1])
  std::vector<Span> spans;
};
PolarColumns polar_columns(double h, const Vec3i& lo, int nx, int ny, double ox, double oy);

//! Exact sweep of the input set along a lattice-aligned prismatic joint (docs/reachability.md (e)).
void sweep_prismatic_exact(WorkGrid& grid, const Sweep& j);
//! Exact sweep of the input set about a z-aligned revolute joint via a polar table (docs (e)).
void sweep_revolute_z_exact(WorkGrid& grid, const Sweep& j);
//! Sweep about an arbitrary revolute axis via a polar table (docs/reachability.md (f)); the stage's
//! own points `ids` are balls of radius `radius_of_point[i]`.
void sweep_revolute_polar(WorkGrid& grid, const Sweep& j, const Points3& points, const std::vector<int>& ids,
                          const std::vector<double>& radius_of_point, double time_step);

//! Time ticks of the chain on one tick grid (sweep_ticks.cpp, docs/reachability.md (h)): tick m
//! stands for the float time value[m] = time_down(m·step), m = 0..count − 1 (count ≤ 255; 255 is
//! "not reached").
struct TickLevels {
  double step = 0.0;
  std::vector<float> value;
  //! The largest tick m with value[m] ≤ t (0 for smaller t): a lower bound of t.
  uint8_t of(float t) const;
};
//! Ticks for times floored to multiples of `step` up to `horizon` (floor(horizon / step) + 1 of them).
TickLevels tick_levels(double step, double horizon);

//! The tick of CompactReachableSet (edge `tick` [s]) for a least time t [s]: floor(t / tick) (rounded
//! down: a lower bound), 254 at most, CompactReachableSet::kUnreachable for +inf. Monotone in t, so the
//! least of the ticks of some times is the tick of their least.
//! CompactReachableSet::tick for a horizon [s]: every finite time up to the horizon has a tick below 255.
inline double compact_tick_edge(double horizon) { return horizon / 254.0; }
inline uint8_t compact_tick(double t, double tick) {
  if (!std::isfinite(t)) return 255;
  return static_cast<uint8_t>(std::min(std::floor(std::max(0.0, t) / tick), 254.0));
}

//! The lattice the root's cells are min-assigned into: per cell its least time as a float (`times`,
//! ReachableSet::min_time), or, when `ticks` is set, as CompactReachableSet's tick of it (compact_tick
//! where it is stored: the same bytes as compact() of the floats, without them).
struct LatticeTimes {
  float* times = nullptr;    //!< Lattice::index order, or null
  uint8_t* ticks = nullptr;  //!< Lattice::index order, or null
  double tick = 0.0;         //!< [s] the edge of a tick of `ticks`
  void lower(std::size_t i, float t) const {
    if (ticks) {
      ticks[i] = std::min(ticks[i], compact_tick(t, tick));
    } else {
      times[i] = std::min(times[i], t);
    }
  }
};

//! One stage of the chain: its joint and its own points (balls, entered as cells at time 0).
struct ChainStage {
  const Sweep* sweep;
  const std::vector<int>* ids;
};
//! The chain of exact stages (leaf-most first; each AlignedSweep::exact, prismatic along an axis or
//! revolute about z) swept on one tick grid over cells [lo, lo + dims) at edge h: `cells` enter it,
//! each stage's own balls before its sweep; the result is appended to `out` (cells with their times
//! value[tick]) or, when `out` is null, min-assigned into `into` on `lattice` (h a whole fraction
//! or multiple of its resolution). Throws std::runtime_error when a set would leave the grid. The
//! same set as the stages on float grids, with times floored to ticks (docs (h)).
void sweep_chain_ticks(const std::vector<Entry>& cells, const std::vector<ChainStage>& stages, const Points3& points,
                       const std::vector<double>& radius, double h, const Vec3i& lo, const Vec3i& dims,
                       const TickLevels& levels, const Lattice& lattice, const LatticeTimes& into,
                       std::vector<Entry>* out);

//! What the sweeps take: balls (centre, radius) each moved by a motion (−1: none), after
//! collapse_leaf_subtrees.
struct SweptShapes {
  Points3 points;              //!< (N, 3) ball centres in B [m]
  std::vector<int> motion;     //!< (N,) the motion that sweeps each (its nearest uncollapsed joint), −1 none
  std::vector<double> radius;  //!< (N,) [m]
  std::size_t collapsed_motions = 0;
};

//! The input points (balls of `point_radius`, motion_of_point[i] their nearest moving joint) with
//! leaf subtrees collapsed (docs/reachability.md (g)): a subtree whose points move at most `limit`
//! [m] under its joints is handed to the motion above it, as its points grown by their chord bound
//! or as one ball about a point of its root's axis, whichever bound is smaller. parent_of_motion[m]:
//! the next motion towards the root, −1 at the root; children have lower indices. limit ≤ 0: none.
SweptShapes collapse_leaf_subtrees(const std::vector<int>& parent_of_motion, const std::vector<Sweep>& sweeps,
                                   const Points3& points, const std::vector<int>& motion_of_point, double point_radius,
                                   double limit);

}  // namespace closerange::reach::detail
