//! Chains of lattice-aligned exact stages (the platform's yaw, y and x, a vertical first arm joint,
//! a lift) on one grid of byte time ticks in z rows (docs/reachability.md (h)).
#include <closerange/core/lattice.hpp>

#include "sweep.hpp"

#include <cstring>
#include <stdexcept>
#include <utility>

// The byte loops below, compiled for AVX2 and the baseline (chosen at load time).
#define CLOSERANGE_TICK_CLONES __attribute__((target_clones("avx2", "default")))

namespace closerange::reach::detail {

uint8_t TickLevels::of(float t) const {
  const int last = static_cast<int>(value.size()) - 1;
  int m = std::clamp(static_cast<int>(std::floor(static_cast<double>(t) / step)), 0, last);
  while (m < last && value[m + 1] <= t) ++m;
  while (m > 0 && value[m] > t) --m;
  return static_cast<uint8_t>(m);
}

TickLevels tick_levels(double step, double horizon) {
  TickLevels levels;
  levels.step = step;
  const int count = static_cast<int>(std::floor(horizon / step + 1e-9)) + 1;
  for (int m = 0; m < count; ++m) levels.value.push_back(time_down(m * step));
  return levels;
}

namespace {

constexpr uint8_t kNone = 255;  // not reached

CLOSERANGE_TICK_CLONES void min_of(uint8_t* __restrict d, const uint8_t* a, const uint8_t* b, std::size_t n) {
  for (std::size_t i = 0; i < n; ++i) d[i] = std::min(a[i], b[i]);
}
CLOSERANGE_TICK_CLONES void level_into(uint8_t* __restrict d, const uint8_t* a, const uint8_t* b, uint8_t level,
                                       std::size_t n) {
  for (std::size_t i = 0; i < n; ++i) d[i] = std::min(d[i], std::max(level, std::min(a[i], b[i])));
}
//! level_into on a d that holds nothing yet (all kNone): the same bytes without reading d.
CLOSERANGE_TICK_CLONES void level_set(uint8_t* __restrict d, const uint8_t* a, const uint8_t* b, uint8_t level,
                                      std::size_t n) {
  for (std::size_t i = 0; i < n; ++i) d[i] = std::max(level, std::min(a[i], b[i]));
}
//! Whether a z row holds a reached cell (inlined, baseline instructions).
inline bool any_reached(const uint8_t* a, std::size_t n) {
  uint8_t m = kNone;
  for (std::size_t i = 0; i < n; ++i) m = std::min(m, a[i]);
  return m != kNone;
}
//! min_into for one z row (a few vectors; inlined, baseline instructions).
inline void row_min_into(uint8_t* __restrict d, const uint8_t* __restrict a, std::size_t n) {
  for (std::size_t i = 0; i < n; ++i) d[i] = std::min(d[i], a[i]);
}

//! Sources [i − a, i + b] reach element i at tick `level` (and not earlier than it).
struct Window {
  uint8_t level;
  int a, b;
};

//! The windows of a line sweep (docs (e)): shift k ∈ [−k_neg, k_pos] moves element i − k onto i no
//! earlier than tick tau[|k|] (nondecreasing in |k|); one window per tick at which it grows.
std::vector<Window> windows_of(int k_pos, int k_neg, const std::vector<uint8_t>& tau) {
  std::vector<Window> out;
  int a = -1, b = -1;
  const int k_max = std::max(k_pos, k_neg);
  for (int k = 0; k <= k_max; ++k) {
    if (k > 0 && tau[k] == tau[k - 1]) continue;
    // Every shift at tick ≤ tau[k]: the farthest on each side.
    int na = 0, nb = 0;
    while (na < k_pos && tau[na + 1] <= tau[k]) ++na;
    while (nb < k_neg && tau[nb + 1] <= tau[k]) ++nb;
    if (na != a || nb != b) out.push_back(Window{tau[k], na, nb});
    a = na, b = nb;
  }
  return out;
}

//! τ(k) in ticks for shifts of `step` at 1 / inv_velocity, k = 0..k_max: the tick of shift_times'
//! lower bound, so still a lower bound.
std::vector<uint8_t> tau_ticks(int k_max, double step, double inv_velocity, const TickLevels& levels) {
  const std::vector<float> tau = shift_times(k_max, step, inv_velocity);
  std::vector<uint8_t> out(tau.size());
  for (std::size_t k = 0; k < tau.size(); ++k) out[k] = levels.of(tau[k]);
  return out;
}

//! out[i] (n elements of `width` bytes) = min(out[i], min over windows w of
//! max(w.level, min of e[pre + i − w.a .. pre + i + w.b])), per byte. e holds pre + n + post elements
//! (pre ≥ every a, post ≥ every b) and is overwritten, tmp as large. The window minima come from
//! tables of minima over 2^m elements, doubled in turn (each window is two overlapping such runs).
//! `fresh`: out is not read, as if it held kNone (min(kNone, v) = v), so it need not be filled first.
void sweep_windows(uint8_t* e, uint8_t* tmp, std::size_t width, int n, int pre, int post,
                   const std::vector<Window>& windows, uint8_t* out, bool fresh) {
  const int len = pre + n + post;
  uint8_t* t = e;
  uint8_t* other = tmp;
  int span = 1;  // t[i] = min of e[i .. i + span − 1], for i ≤ len − span
  for (const Window& w : windows) {
    while (2 * span <= w.a + w.b + 1) {
      min_of(other, t, t + static_cast<std::size_t>(span) * width,
             static_cast<std::size_t>(len - 2 * span + 1) * width);
      std::swap(t, other);
      span *= 2;
    }
    const uint8_t* lo = t + static_cast<std::size_t>(pre - w.a) * width;
    const uint8_t* hi = t + static_cast<std::size_t>(pre + w.b - span + 1) * width;
    if (fresh) {
      level_set(out, lo, hi, w.level, static_cast<std::size_t>(n) * width);
      fresh = false;
    } else {
      level_into(out, lo, hi, w.level, static_cast<std::size_t>(n) * width);
    }
  }
}

//! Scratch of the chain, reused per thread (see ReachabilityGrid's thread-safety note).
struct TickScratch {
  std::vector<uint8_t> grid, occupied, polar, swept, ext, tmp, ring_used;
};
thread_local TickScratch t_ticks;

[[noreturn]] void left_grid() {
  throw std::runtime_error("reach: a sweep left its working grid (internal bounds error)");
}

//! The tick grid: cells [lo, lo + dims) at edge h, cell (x, y, z) at byte (y·nx + x)·nzp + z (a z row per
//! column, nzp = dims.z rounded up to 32 lanes, the pad lanes never reached); occupied per column.
class TickGrid {
 public:
  TickGrid(double h, const Vec3i& lo, const Vec3i& dims, TickScratch& s)
      : h_(h), inv_h_(1.0 / h), lo_(lo), nx_(dims.x()), ny_(dims.y()), nz_(dims.z()), s_(s) {
    nzp_ = (static_cast<std::size_t>(nz_) + 31) / 32 * 32;
    s_.grid.assign(columns() * nzp_, kNone);
    s_.occupied.assign(columns(), 0);
  }
  std::size_t columns() const { return static_cast<std::size_t>(nx_) * ny_; }
  std::size_t lanes() const { return nzp_; }
  uint8_t* column(std::size_t c) { return s_.grid.data() + c * nzp_; }
  const uint8_t* column(std::size_t c) const { return s_.grid.data() + c * nzp_; }
  bool occupied(std::size_t c) const { return s_.occupied[c] != 0; }
  void update(std::size_t c) { s_.occupied[c] = any_reached(column(c), nzp_); }

  void add(const Vec3i& cell, uint8_t tick) {
    const Vec3i rel = cell - lo_;
    if (rel.x() < 0 || rel.y() < 0 || rel.z() < 0 || rel.x() >= nx_ || rel.y() >= ny_ || rel.z() >= nz_) left_grid();
    const std::size_t c = static_cast<std::size_t>(rel.y()) * nx_ + rel.x();
    uint8_t& v = column(c)[rel.z()];
    v = std::min(v, tick);
    s_.occupied[c] = 1;
  }
  //! Every cell whose closed box meets the ball, at tick 0 (the ball lies in their union).
  void add_ball(const Vec3& centre, double radius) {
    const double r = radius + kEps, r2 = r * r;
    int first[3], last[3];
    const int dims[3] = {nx_, ny_, nz_};
    for (int a = 0; a < 3; ++a) {
      first[a] = floor_int((centre[a] - r) * inv_h_) - lo_[a];
      last[a] = floor_int((centre[a] + r) * inv_h_) - lo_[a];
      if (first[a] < 0 || last[a] >= dims[a]) left_grid();
    }
    auto gap2 = [&](int a, int k) {
      const double box_lo = (lo_[a] + k) * h_;
      const double g = std::max(std::max(0.0, box_lo - centre[a]), centre[a] - (box_lo + h_));
      return g * g;
    };
    for (int y = first[1]; y <= last[1]; ++y) {
      const double dy2 = gap2(1, y);
      if (dy2 > r2) continue;
      for (int x = first[0]; x <= last[0]; ++x) {
        const double dxy2 = dy2 + gap2(0, x);
        if (dxy2 > r2) continue;
        const std::size_t c = static_cast<std::size_t>(y) * nx_ + x;
        uint8_t* col = column(c);
        for (int z = first[2]; z <= last[2]; ++z) {
          if (dxy2 + gap2(2, z) <= r2) col[z] = 0;
        }
        s_.occupied[c] = 1;
      }
    }
  }

  //! Prismatic along x or y: a line per row (x) or per block of columns over the rows (y).
  void sweep_horizontal(int axis, const std::vector<Window>& windows) {
    const int pre = windows.back().a, post = windows.back().b;
    const int n_line = axis == 0 ? nx_ : ny_;
    // x: one line per y of elements of one column; y: one line per block of columns along x.
    const int block = axis == 0 ? 1 : std::max(1, static_cast<int>(4096 / nzp_));
    const int n_lines = axis == 0 ? ny_ : (nx_ + block - 1) / block;
    for (int line = 0; line < n_lines; ++line) {
      const int x0 = axis == 0 ? 0 : line * block;
      const int bx = axis == 0 ? 1 : std::min(block, nx_ - x0);
      // Element i of this line: the bx columns at (x, y) = (i, line) for x, (x0.., i) for y.
      auto first_column = [&](int i) {
        return axis == 0 ? static_cast<std::size_t>(line) * nx_ + i : static_cast<std::size_t>(i) * nx_ + x0;
      };
      auto element_occupied = [&](int i) {
        for (int k = 0; k < bx; ++k) {
          if (occupied(first_column(i) + k)) return true;
        }
        return false;
      };
      int s_lo = 0;
      while (s_lo < n_line && !element_occupied(s_lo)) ++s_lo;
      if (s_lo == n_line) continue;
      int s_hi = n_line - 1;
      while (!element_occupied(s_hi)) --s_hi;
      const int t_lo = s_lo - post, t_hi = s_hi + pre;  // element i takes sources [i − a, i + b]
      if (t_lo < 0 || t_hi >= n_line) left_grid();
      const int n = t_hi - t_lo + 1;
      const std::size_t width = static_cast<std::size_t>(bx) * nzp_;
      const std::size_t len = static_cast<std::size_t>(pre + n + post);
      s_.ext.resize(len * width);
      s_.tmp.resize(len * width);
      s_.swept.resize(static_cast<std::size_t>(n) * width);  // (sweep_windows fresh: not filled)
      // ext element k is element t_lo − pre + k of the line: the pre + post elements on each side of
      // [s_lo, s_hi] none, the rest copies (each byte written once).
      const std::size_t pad = static_cast<std::size_t>(pre + post) * width;
      std::memset(s_.ext.data(), kNone, pad);
      std::memset(s_.ext.data() + len * width - pad, kNone, pad);
      for (int i = s_lo; i <= s_hi; ++i) {
        std::memcpy(s_.ext.data() + static_cast<std::size_t>(i - t_lo + pre) * width, column(first_column(i)), width);
      }
      sweep_windows(s_.ext.data(), s_.tmp.data(), width, n, pre, post, windows, s_.swept.data(), true);
      for (int i = t_lo; i <= t_hi; ++i) {
        std::memcpy(column(first_column(i)), s_.swept.data() + static_cast<std::size_t>(i - t_lo) * width, width);
        for (int k = 0; k < bx; ++k) update(first_column(i) + k);
      }
    }
  }

  //! Prismatic along z: a line per occupied column.
  void sweep_vertical(const std::vector<Window>& windows) {
    const int pre = windows.back().a, post = windows.back().b;
    for (std::size_t c = 0; c < columns(); ++c) {
      if (!occupied(c)) continue;
      uint8_t* col = column(c);
      int s_lo = 0, s_hi = nz_ - 1;
      while (col[s_lo] == kNone) ++s_lo;
      while (col[s_hi] == kNone) --s_hi;
      const int t_lo = s_lo - post, t_hi = s_hi + pre;
      if (t_lo < 0 || t_hi >= nz_) left_grid();
      const int n = t_hi - t_lo + 1;
      const std::size_t len = static_cast<std::size_t>(pre + n + post);
      s_.ext.assign(len, kNone);
      s_.tmp.resize(len);
      std::memcpy(s_.ext.data() + (s_lo - t_lo + pre), col + s_lo, static_cast<std::size_t>(s_hi - s_lo + 1));
      sweep_windows(s_.ext.data(), s_.tmp.data(), 1, n, pre, post, windows, col + t_lo, false);
    }
  }

  //! Revolute about a vertical axis through (ox, oy): the polar table of sweep_revolute_z_exact, each
  //! polar cell a z row.
  void sweep_yaw(const Sweep& j, const TickLevels& levels) {
    const double ox = j.origin.x(), oy = j.origin.y();
    // Only the columns within reach of the reached ones: a ring up to the farthest reached point
    // (R) ends within R + h, and a column meeting it lies within R + h of the axis on x and y.
    double r2 = 0.0;
    for (int y = 0; y < ny_; ++y) {
      for (int x = 0; x < nx_; ++x) {
        if (!occupied(static_cast<std::size_t>(y) * nx_ + x)) continue;
        const double x0 = (lo_.x() + x) * h_ - ox, y0 = (lo_.y() + y) * h_ - oy;
        const double fx = std::max(std::abs(x0), std::abs(x0 + h_)), fy = std::max(std::abs(y0), std::abs(y0 + h_));
        r2 = std::max(r2, fx * fx + fy * fy);
      }
    }
    const double reach = std::sqrt(r2) + 2.0 * h_;
    const int sx0 = std::max(0, floor_int((ox - reach) * inv_h_) - lo_.x());
    const int sx1 = std::min(nx_ - 1, floor_int((ox + reach) * inv_h_) - lo_.x());
    const int sy0 = std::max(0, floor_int((oy - reach) * inv_h_) - lo_.y());
    const int sy1 = std::min(ny_ - 1, floor_int((oy + reach) * inv_h_) - lo_.y());
    if (sx1 < sx0 || sy1 < sy0) return;  // nothing reached
    const int snx = sx1 - sx0 + 1, sny = sy1 - sy0 + 1;
    // Column (x, y) of the grid is column (y − sy0)·snx + (x − sx0) of the table.
    const PolarColumns pc = polar_columns(h_, lo_ + Vec3i(sx0, sy0, 0), snx, sny, ox, oy);
    auto grid_column = [&](std::size_t sc) {
      return static_cast<std::size_t>(sy0 + static_cast<int>(sc) / snx) * nx_ + sx0 + static_cast<int>(sc) % snx;
    };
    const std::size_t n_sub = static_cast<std::size_t>(snx) * sny;
    const double sign = j.axis.z();  // rotation by δ about the axis = by sign·δ about +z
    const double a_pos = sign > 0 ? j.upper : -j.lower, a_neg = sign > 0 ? -j.lower : j.upper;
    s_.ring_used.assign(static_cast<std::size_t>(pc.n_rings), 0);
    for (std::size_t sc = 0; sc < n_sub; ++sc) {
      if (!occupied(grid_column(sc))) continue;
      for (uint32_t k = pc.span_begin[sc]; k < pc.span_begin[sc + 1]; ++k) s_.ring_used[pc.spans[k].ring] = 1;
    }
    const std::size_t cells = static_cast<std::size_t>(pc.ring_offset[pc.n_rings]);
    s_.polar.resize(cells * nzp_);
    s_.swept.resize(cells * nzp_);
    for (int r = 0; r < pc.n_rings; ++r) {
      if (!s_.ring_used[r]) continue;
      const std::size_t begin = static_cast<std::size_t>(pc.ring_offset[r]) * nzp_;
      const std::size_t size = static_cast<std::size_t>(pc.ring_bins[r]) * nzp_;
      std::memset(s_.polar.data() + begin, kNone, size);  // (swept: sweep_windows fresh below)
    }
    // Cartesian -> polar: every polar cell a column can overlap takes its z row.
    for (std::size_t sc = 0; sc < n_sub; ++sc) {
      const std::size_t c = grid_column(sc);
      if (!occupied(c)) continue;
      const uint8_t* col = column(c);
      for (uint32_t k = pc.span_begin[sc]; k < pc.span_begin[sc + 1]; ++k) {
        const PolarColumns::Span& sp = pc.spans[k];
        const int nb = pc.ring_bins[sp.ring];
        uint8_t* ring = s_.polar.data() + static_cast<std::size_t>(pc.ring_offset[sp.ring]) * nzp_;
        for (int b = sp.first, i = 0; i < sp.count; ++i, b = (b + 1 == nb ? 0 : b + 1)) {
          row_min_into(ring + static_cast<std::size_t>(b) * nzp_, col, nzp_);
        }
      }
    }
    // The angular sweep per ring (cyclic: the ring with its last pre bins before it and its first
    // post bins after it).
    for (int r = 0; r < pc.n_rings; ++r) {
      if (!s_.ring_used[r]) continue;
      const int nb = pc.ring_bins[r];
      const double da = 2.0 * kPi / nb;
      const int k_pos = std::min(max_shift(a_pos, da), nb), k_neg = std::min(max_shift(a_neg, da), nb);
      const std::vector<Window> windows =
          windows_of(k_pos, k_neg, tau_ticks(std::max(k_pos, k_neg), da, j.inv_velocity, levels));
      const int pre = windows.back().a, post = windows.back().b;
      const std::size_t len = static_cast<std::size_t>(pre + nb + post);
      s_.ext.resize(len * nzp_);
      s_.tmp.resize(len * nzp_);
      const uint8_t* ring = s_.polar.data() + static_cast<std::size_t>(pc.ring_offset[r]) * nzp_;
      // ext element k is bin (k − pre) mod nb: whole runs of the ring at a time.
      for (std::size_t k = 0; k < len;) {
        const int b = ((static_cast<int>(k) - pre) % nb + nb) % nb;
        const std::size_t run = std::min(len - k, static_cast<std::size_t>(nb - b));
        std::memcpy(s_.ext.data() + k * nzp_, ring + static_cast<std::size_t>(b) * nzp_, run * nzp_);
        k += run;
      }
      sweep_windows(s_.ext.data(), s_.tmp.data(), nzp_, nb, pre, post, windows,
                    s_.swept.data() + static_cast<std::size_t>(pc.ring_offset[r]) * nzp_, true);
    }
    // Polar -> cartesian: a column takes the least tick of the polar cells it can overlap.
    for (std::size_t sc = 0; sc < n_sub; ++sc) {
      const std::size_t c = grid_column(sc);
      uint8_t* col = column(c);
      if (occupied(c)) std::memset(col, kNone, nzp_);
      bool any = false;
      for (uint32_t k = pc.span_begin[sc]; k < pc.span_begin[sc + 1]; ++k) {
        const PolarColumns::Span& sp = pc.spans[k];
        if (!s_.ring_used[sp.ring]) continue;
        const int nb = pc.ring_bins[sp.ring];
        const uint8_t* ring = s_.swept.data() + static_cast<std::size_t>(pc.ring_offset[sp.ring]) * nzp_;
        for (int b = sp.first, i = 0; i < sp.count; ++i, b = (b + 1 == nb ? 0 : b + 1)) {
          row_min_into(col, ring + static_cast<std::size_t>(b) * nzp_, nzp_);
        }
        any = true;
      }
      s_.occupied[c] = any && any_reached(col, nzp_);
      const int x = static_cast<int>(c % static_cast<std::size_t>(nx_)), y = static_cast<int>(c / nx_);
      if (occupied(c) && (x == 0 || y == 0 || x == nx_ - 1 || y == ny_ - 1)) left_grid();
    }
  }

  //! Appends every reached cell with its time (value[tick]) to `out`.
  void append_to(const TickLevels& levels, std::vector<Entry>& out) {
    for_each_reached([&](const Vec3i& g, uint8_t tick) { out.push_back(Entry{g, levels.value[tick]}); });
  }

  //! f(cell, tick) for every reached cell (working-grid coordinates plus lo), column by column.
  template <class F>
  void for_each_reached(F&& f) const {
    for (int y = 0; y < ny_; ++y) {
      for (int x = 0; x < nx_; ++x) {
        const std::size_t c = static_cast<std::size_t>(y) * nx_ + x;
        if (!occupied(c)) continue;
        const uint8_t* col = column(c);
        for (int z = 0; z < nz_; ++z) {
          if (col[z] != kNone) f(lo_ + Vec3i(x, y, z), col[z]);
        }
      }
    }
  }

  //! Min-assigns every reached cell's time into `into` on `lattice` (cells of edge h meeting a lattice cell).
  void write_into(const Lattice& lattice, const TickLevels& levels, const LatticeTimes& into) {
    const double res = lattice.resolution();
    const int sub = static_cast<int>(std::lround(res / h_));    // cells per lattice cell (h <= res)
    const int super = static_cast<int>(std::lround(h_ / res));  // lattice cells per cell (h >= res)
    auto floor_div = [](int v, int d) { return v >= 0 ? v / d : -((-v + d - 1) / d); };
    if (sub == 1 && super == 1) {
      if (into.ticks) {
        uint8_t tick_of[256];  // per tick the lattice's tick of its time, kUnreachable for kNone
        for (int t = 0; t < 256; ++t) {
          tick_of[t] = compact_tick(t < static_cast<int>(levels.value.size()) ? levels.value[t] : kInf, into.tick);
        }
        write_cells(lattice, tick_of, into.ticks);
      } else {
        float time_of[256];  // per tick its time, +inf for kNone
        for (int t = 0; t < 256; ++t) time_of[t] = t < static_cast<int>(levels.value.size()) ? levels.value[t] : kInf;
        write_cells(lattice, time_of, into.times);
      }
      return;
    }
    for_each_reached([&](const Vec3i& g, uint8_t tick) {
      const float t = levels.value[tick];
      if (h_ <= res) {
        const Vec3i cell(floor_div(g.x(), sub), floor_div(g.y(), sub), floor_div(g.z(), sub));
        if (lattice.contains(cell)) into.lower(lattice.index(cell), t);
        return;
      }
      for (int dz = 0; dz < super; ++dz) {
        for (int dy = 0; dy < super; ++dy) {
          for (int dx = 0; dx < super; ++dx) {
            const Vec3i cell = g * super + Vec3i(dx, dy, dz);
            if (lattice.contains(cell)) into.lower(lattice.index(cell), t);
          }
        }
      }
    });
  }

 private:
  //! write_into on the lattice's own cells (h its resolution): out[cell] = min(out[cell], value_of[tick]),
  //! value_of monotone in the tick (a float time or a lattice tick per tick). A z row is a run of lattice
  //! cells a layer apart.
  template <class T>
  void write_cells(const Lattice& lattice, const T value_of[256], T* lattice_out) const {
    const Vec3i rel0 = lo_ - lattice.min_cell();
    const Vec3i& ld = lattice.dims();
    const std::size_t layer = static_cast<std::size_t>(ld.x()) * ld.y();
    const int z0 = std::max(0, -rel0.z()), z1 = std::min(nz_, ld.z() - rel0.z());
    // Blocks of 16 columns along x, z outside: each z writes one run of 16 lattice cells (a
    // cache line of floats), and the block's 16 z rows stay in the cache.
    constexpr int kBlock = 16;
    const int x_first = std::max(0, -rel0.x()), x_end = std::min(nx_, ld.x() - rel0.x());
    for (int y = 0; y < ny_; ++y) {
      const int ly = rel0.y() + y;
      if (ly < 0 || ly >= ld.y()) continue;
      for (int xb = x_first; xb < x_end; xb += kBlock) {
        const int xe = std::min(x_end, xb + kBlock);
        const uint8_t* cols[kBlock];
        int n = 0, xs[kBlock];
        for (int x = xb; x < xe; ++x) {
          const std::size_t c = static_cast<std::size_t>(y) * nx_ + x;
          if (occupied(c)) cols[n] = column(c), xs[n++] = rel0.x() + x;
        }
        if (n == 0) continue;
        T* row = lattice_out + static_cast<std::size_t>(ly) * ld.x();
        for (int z = z0; z < z1; ++z) {
          T* out = row + static_cast<std::size_t>(rel0.z() + z) * layer;
          for (int k = 0; k < n; ++k) {
            const T t = value_of[cols[k][z]], o = out[xs[k]];
            out[xs[k]] = t < o ? t : o;  // std::min(o, t), stored always: no branch
          }
        }
      }
    }
  }

  double h_, inv_h_;
  Vec3i lo_;
  int nx_, ny_, nz_;
  std::size_t nzp_ = 0;
  TickScratch& s_;
};

}  // namespace

void sweep_chain_ticks(const std::vector<Entry>& cells, const std::vector<ChainStage>& stages, const Points3& points,
                       const std::vector<double>& radius, double h, const Vec3i& lo, const Vec3i& dims,
                       const TickLevels& levels, const Lattice& lattice, const LatticeTimes& into,
                       std::vector<Entry>* out) {
  TickGrid grid(h, lo, dims, t_ticks);
  float last_time = -1.0f;  // the cells come in runs of equal times: one tick look-up per run
  uint8_t last_tick = 0;
  for (const Entry& e : cells) {
    if (e.time != last_time) last_time = e.time, last_tick = levels.of(e.time);
    grid.add(e.cell, last_tick);
  }
  for (const ChainStage& stage : stages) {
    // The own balls as the cells they meet, at time 0 (docs (e)).
    for (int i : *stage.ids) grid.add_ball(points.row(i).transpose(), radius[i]);
    const Sweep& j = *stage.sweep;
    if (!j.prismatic) {
      grid.sweep_yaw(j, levels);
      continue;
    }
    const int a = j.aligned;
    const double sign = j.axis[a];  // ±1; shifts along +a: δ·sign
    const double d_pos = sign > 0 ? j.upper : -j.lower, d_neg = sign > 0 ? -j.lower : j.upper;
    const int k_pos = max_shift(d_pos, h), k_neg = max_shift(d_neg, h);
    const std::vector<Window> windows =
        windows_of(k_pos, k_neg, tau_ticks(std::max(k_pos, k_neg), h, j.inv_velocity, levels));
    if (a == 2) {
      grid.sweep_vertical(windows);
    } else {
      grid.sweep_horizontal(a, windows);
    }
  }
  if (out) {
    grid.append_to(levels, *out);
  } else {
    grid.write_into(lattice, levels, into);
  }
}

}  // namespace closerange::reach::detail
