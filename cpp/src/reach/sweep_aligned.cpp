//! Exact grid sweeps for lattice-aligned joints: prismatic along x, y or z, revolute about z
//! (docs/reachability.md (e)).
#include "sweep.hpp"

namespace closerange::reach::detail {

//! Lower bounds of the time to move a cell k steps along a line: τ(k) = (k − 1)⁺ · step / v, k = 0..k_max.
std::vector<float> shift_times(int k_max, double step, double inv_velocity) {
  std::vector<float> tau(static_cast<std::size_t>(k_max) + 1);
  for (int k = 0; k <= k_max; ++k) tau[k] = time_down(std::max(0, k - 1) * step * inv_velocity);
  return tau;
}

namespace {

//! One direction of line_sweep on a contiguous sequence v[0, m): for every p ≥ start,
//! best[p] = min(best[p], min over 1 ≤ d ≤ k of max(v[p − d], τ(d))). τ is nondecreasing, so a
//! queue of candidate sources gives the exact minimum in O(m): a source after another with no
//! greater value is never worse (nearer, so no later), and once τ from the front source reaches
//! the next one's value the front never wins again; the front is then the best. An unreachable
//! source (+inf) reaches nothing and is not queued.
void forward_pass(const float* v, int m, int start, int k, const float* tau, int* queue, float* best) {
  int head = 0, tail = 0;  // queue[head, tail): finite sources whose values strictly increase
  for (int p = 0; p < m; ++p) {
    if (head < tail && p >= start) {
      while (head < tail && p - queue[head] > k) ++head;
      while (tail - head >= 2 && tau[p - queue[head]] >= v[queue[head + 1]]) ++head;
      if (head < tail) {
        const int q = queue[head];
        best[p] = std::min(best[p], std::max(v[q], tau[p - q]));
      }
    }
    const float a = v[p];
    if (!(a < kInf)) continue;
    while (head < tail && v[queue[tail - 1]] >= a) --tail;
    queue[tail++] = p;
  }
}

}  // namespace

//! out[i] = min over k in [−k_neg, k_pos] of max(in[i − k], τ(|k|)) on a line of n values (cyclic
//! when `cyclic`; k_pos, k_neg ≤ n then); min-assigned into out. Each direction is a forward_pass
//! over the line in its direction of travel (a cyclic line with its last k cells first).
void line_sweep(const float* in, int n, int k_pos, int k_neg, const std::vector<float>& tau, bool cyclic, float* out) {
  thread_local std::vector<int> queue;
  thread_local std::vector<float> seq, best;
  for (int i = 0; i < n; ++i) out[i] = std::min(out[i], in[i]);  // k = 0
  queue.resize(static_cast<std::size_t>(2 * n) + 2);
  auto run = [&](int k, bool backward) {
    if (k <= 0) return;
    const int pre = cyclic ? k : 0, m = n + pre;  // step p is cell p − pre (reversed when backward)
    seq.resize(static_cast<std::size_t>(m));
    best.assign(static_cast<std::size_t>(m), kInf);
    for (int p = 0; p < m; ++p) {
      int c = p - pre;
      if (c < 0) c += n;
      seq[p] = in[backward ? n - 1 - c : c];
    }
    forward_pass(seq.data(), m, pre, k, tau.data(), queue.data(), best.data());
    for (int p = pre; p < m; ++p) {
      const int c = p - pre;
      float& o = out[backward ? n - 1 - c : c];
      o = std::min(o, best[p]);
    }
  };
  run(k_pos, false);
  run(k_neg, true);
}

//! Exact sweep of the input set along a lattice-aligned prismatic joint (docs/reachability.md (e)).
void sweep_prismatic_exact(WorkGrid& grid, const Sweep& j) {
  const int a = j.aligned;
  const double h = grid.h();
  const double sign = j.axis[a];  // ±1
  // Shifts along +a: δ·sign ∈ [min, max].
  const double d_pos = sign > 0 ? j.upper : -j.lower, d_neg = sign > 0 ? -j.lower : j.upper;
  const int k_pos = max_shift(d_pos, h), k_neg = max_shift(d_neg, h);
  const std::vector<float> tau = shift_times(std::max(k_pos, k_neg), h, j.inv_velocity);
  const Vec3i& dims = grid.dims();
  const int n = dims[a];
  const std::size_t stride = grid.stride(a);
  // The lines holding input cells, by their first cell's index (marked once each).
  std::vector<uint32_t> lines;
  std::vector<uint8_t> seen(static_cast<std::size_t>(dims.x()) * dims.y() * dims.z() / n, 0);
  const std::size_t outer = stride * n;  // lines with the same index modulo `stride` within one block of n·stride
  for (uint32_t index : grid.input_list()) {
    const std::size_t first = index - ((index / stride) % n) * stride;
    const std::size_t line = (first / outer) * stride + first % stride;
    if (!seen[line]) seen[line] = 1, lines.push_back(static_cast<uint32_t>(first));
  }
  std::vector<float> in(n), out(n), tmp(n);
  for (uint32_t first : lines) {
    int lo = n, hi = -1;
    for (int i = 0; i < n; ++i) {
      in[i] = grid.input_time(static_cast<uint32_t>(first + i * stride));
      if (in[i] < kInf) lo = std::min(lo, i), hi = i;
    }
    const int o_lo = lo - k_neg, o_hi = hi + k_pos;
    if (o_lo < 0 || o_hi >= n) grid.set_clipped();
    const int b = std::max(0, o_lo), e = std::min(n - 1, o_hi);
    std::fill(out.begin() + b, out.begin() + e + 1, kInf);
    // Only the output window [b, e] is needed; sweep the sub-line with margins.
    const int s_lo = std::max(0, b - k_pos), s_hi = std::min(n - 1, e + k_neg);
    std::fill(tmp.begin(), tmp.begin() + (s_hi - s_lo + 1), kInf);
    line_sweep(in.data() + s_lo, s_hi - s_lo + 1, k_pos, k_neg, tau, false, tmp.data());
    for (int i = b; i <= e; ++i) {
      const float t = tmp[i - s_lo];
      if (t < kInf) grid.mark_output(static_cast<uint32_t>(first + i * stride), t);
    }
  }
}

//! The polar cells a column of the grid (cells [lo, lo + (nx, ny)) at edge h) can overlap, about a
//! vertical axis through (ox, oy): rings of width h, ring i with max(8, ⌈2π(i + 1)⌉) bins, and per
//! column its spans of bins (docs/reachability.md (e)). The same for every use: a global column gets
//! the same spans in any grid that holds it.
PolarColumns polar_columns(double h, const Vec3i& glo, int nx, int ny, double ox, double oy) {
  PolarColumns p;
  auto corner_x = [&](int x) { return (glo.x() + x) * h - ox; };
  auto corner_y = [&](int y) { return (glo.y() + y) * h - oy; };
  std::vector<double> corner_angle(static_cast<std::size_t>(nx + 1) * (ny + 1));
  for (int y = 0; y <= ny; ++y) {
    for (int x = 0; x <= nx; ++x) corner_angle[y * (nx + 1) + x] = std::atan2(corner_y(y), corner_x(x));
  }
  // Radius interval of each column (closed square), and its angle interval.
  struct Column {
    double rho_min, rho_max, a_min, a_max;
    bool all_angles;
  };
  std::vector<Column> columns(static_cast<std::size_t>(nx) * ny);
  double rho_top = 0.0;
  for (int y = 0; y < ny; ++y) {
    const double y0 = corner_y(y), y1 = corner_y(y + 1);
    const double dy = y0 > 0 ? y0 : (y1 < 0 ? -y1 : 0.0), fy = std::max(std::abs(y0), std::abs(y1));
    for (int x = 0; x < nx; ++x) {
      const double x0 = corner_x(x), x1 = corner_x(x + 1);
      const double dx = x0 > 0 ? x0 : (x1 < 0 ? -x1 : 0.0), fx = std::max(std::abs(x0), std::abs(x1));
      Column& c = columns[y * nx + x];
      c.rho_min = std::sqrt(dx * dx + dy * dy);
      c.rho_max = std::sqrt(fx * fx + fy * fy);
      c.all_angles = c.rho_min < 1e-9;
      c.a_min = c.a_max = 0.0;
      if (!c.all_angles) {
        // Angles relative to the first corner's: the square misses the axis, so its corners span
        // less than a half turn.
        const double ref = corner_angle[y * (nx + 1) + x];
        double lo = kPi, hi = -kPi;
        for (int k = 0; k < 4; ++k) {
          double d = corner_angle[(y + (k >> 1)) * (nx + 1) + x + (k & 1)] - ref;
          d -= 2.0 * kPi * std::floor((d + kPi) / (2.0 * kPi));
          lo = std::min(lo, d), hi = std::max(hi, d);
        }
        c.a_min = ref + lo;
        c.a_max = ref + hi;
      }
      rho_top = std::max(rho_top, c.rho_max);
    }
  }
  // Rings of width h; ring i has n_i ≥ 8 bins of about h at its outer radius.
  p.n_rings = static_cast<int>(std::floor(rho_top / h + kEps)) + 1;
  p.ring_bins.resize(p.n_rings);
  p.ring_offset.assign(p.n_rings + 1, 0);
  for (int i = 0; i < p.n_rings; ++i) {
    p.ring_bins[i] = std::max(8, static_cast<int>(std::ceil(2.0 * kPi * (i + 1))));
    p.ring_offset[i + 1] = p.ring_offset[i] + p.ring_bins[i];
  }
  // The polar cells a column can overlap: per ring a cyclic bin range (first, count).
  p.span_begin.assign(columns.size() + 1, 0);
  for (std::size_t ci = 0; ci < columns.size(); ++ci) {
    const Column& c = columns[ci];
    const int r0 = static_cast<int>(std::floor(c.rho_min / h - kEps));
    const int r1 = std::min(p.n_rings - 1, static_cast<int>(std::floor(c.rho_max / h + kEps)));
    for (int r = std::max(0, r0); r <= r1; ++r) {
      const int nb = p.ring_bins[r];
      if (c.all_angles) {
        p.spans.push_back(PolarColumns::Span{r, 0, nb});
        continue;
      }
      const double da = 2.0 * kPi / nb;
      const int b0 = static_cast<int>(std::floor((c.a_min + kPi) / da - 1e-9));
      const int b1 = static_cast<int>(std::floor((c.a_max + kPi) / da + 1e-9));
      p.spans.push_back(PolarColumns::Span{r, ((b0 % nb) + nb) % nb, std::min(nb, b1 - b0 + 1)});
    }
    p.span_begin[ci + 1] = static_cast<uint32_t>(p.spans.size());
  }
  return p;
}

//! Exact sweep of the input set about a z-aligned revolute joint via a polar table (docs/reachability.md (e)).
void sweep_revolute_z_exact(WorkGrid& grid, const Sweep& j) {
  const Vec3i& dims = grid.dims();
  const double sign = j.axis.z();  // rotation by δ about the axis = by sign·δ about +z
  const double a_pos = sign > 0 ? j.upper : -j.lower, a_neg = sign > 0 ? -j.lower : j.upper;
  const int nx = dims.x(), ny = dims.y();
  const PolarColumns pc = polar_columns(grid.h(), grid.lo(), nx, ny, j.origin.x(), j.origin.y());
  const int n_rings = pc.n_rings;
  const std::vector<int>& ring_bins = pc.ring_bins;
  const std::vector<int>& ring_offset = pc.ring_offset;
  const std::vector<uint32_t>& span_begin = pc.span_begin;
  const std::size_t n_columns = static_cast<std::size_t>(nx) * ny;
  using Span = PolarColumns::Span;
  const std::vector<Span>& spans = pc.spans;
  // z layers holding input cells.
  int z_lo = dims.z(), z_hi = -1;
  for (uint32_t index : grid.input_list()) {
    const int z = static_cast<int>(index / grid.stride(2));
    z_lo = std::min(z_lo, z), z_hi = std::max(z_hi, z);
  }
  if (z_hi < z_lo) return;
  const std::size_t layer = static_cast<std::size_t>(ring_offset[n_rings]);
  std::vector<float> polar(layer * (z_hi - z_lo + 1), kInf);
  std::vector<uint8_t> ring_used(static_cast<std::size_t>(n_rings) * (z_hi - z_lo + 1), 0);
  // Cartesian -> polar: every polar cell a cell's column can overlap takes its time.
  for (uint32_t index : grid.input_list()) {
    const std::size_t col = index % grid.stride(2);
    const int zl = static_cast<int>(index / grid.stride(2)) - z_lo;
    const float t = grid.input_time(index);
    float* base = polar.data() + zl * layer;
    for (uint32_t s = span_begin[col]; s < span_begin[col + 1]; ++s) {
      const Span& sp = spans[s];
      float* ring = base + ring_offset[sp.ring];
      const int nb = ring_bins[sp.ring];
      ring_used[zl * n_rings + sp.ring] = 1;
      for (int b = sp.first, k = 0; k < sp.count; ++k, b = (b + 1 == nb ? 0 : b + 1)) ring[b] = std::min(ring[b], t);
    }
  }
  // The angular sweep per (ring, z).
  std::vector<float> swept(polar.size(), kInf);
  for (int r = 0; r < n_rings; ++r) {
    const int nb = ring_bins[r];
    const double da = 2.0 * kPi / nb;
    const int k_pos = std::min(max_shift(a_pos, da), nb), k_neg = std::min(max_shift(a_neg, da), nb);
    const std::vector<float> tau = shift_times(std::max(k_pos, k_neg), da, j.inv_velocity);
    for (int zl = 0; zl <= z_hi - z_lo; ++zl) {
      if (!ring_used[zl * n_rings + r]) continue;
      const std::size_t off = zl * layer + ring_offset[r];
      line_sweep(polar.data() + off, nb, k_pos, k_neg, tau, true, swept.data() + off);
    }
  }
  // Polar -> cartesian: a column takes the least time of the polar cells it can overlap.
  for (std::size_t col = 0; col < n_columns; ++col) {
    for (int zl = 0; zl <= z_hi - z_lo; ++zl) {
      float best = kInf;
      const float* base = swept.data() + zl * layer;
      for (uint32_t s = span_begin[col]; s < span_begin[col + 1]; ++s) {
        const Span& sp = spans[s];
        if (!ring_used[zl * n_rings + sp.ring]) continue;
        const float* ring = base + ring_offset[sp.ring];
        const int nb = ring_bins[sp.ring];
        for (int b = sp.first, k = 0; k < sp.count; ++k, b = (b + 1 == nb ? 0 : b + 1)) best = std::min(best, ring[b]);
      }
      if (best < kInf) {
        const bool edge = (col % nx) == 0 || (col % nx) == static_cast<std::size_t>(nx - 1) || col / nx == 0 ||
                          col / nx == static_cast<std::size_t>(ny - 1);
        if (edge) grid.set_clipped();
        grid.mark_output(static_cast<uint32_t>((z_lo + zl) * grid.stride(2) + col), best);
      }
    }
  }
}

}  // namespace closerange::reach::detail
