#include <closerange/reach/reachability_grid.hpp>

#include <algorithm>
#include <array>
#include <cstdio>
#include <cmath>
#include <cstdint>
#include <limits>
#include <sstream>
#include <stdexcept>
#include <string>

namespace closerange::reach {
namespace {

constexpr float kInf = std::numeric_limits<float>::infinity();
constexpr double kPi = 3.14159265358979323846;
constexpr double kEps = 1e-9;           // [m] slack on every geometric test, for rounding in the sweep
constexpr double kAlignedTol = 1e-12;   // an axis whose other components are below this is lattice-aligned

//! ⌊v⌋ for |v| < 2^31, without the libm call.
inline int floor_int(double v) {
  const int i = static_cast<int>(v);
  return i - (v < static_cast<double>(i));
}

//! A double time rounded down to float, so that stored times stay lower bounds.
float time_down(double t) {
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
  std::vector<uint32_t> in_list, out_list;
  bool dirty = false;
};
thread_local Scratch t_scratch;

//! The internal working grid at edge h, aligned with the lattice (cell K covers [K·h, (K+1)·h)).
class WorkGrid {
 public:
  //! A grid over cells [lo, lo + dims) on the scratch buffers (which must be all +inf).
  WorkGrid(double h, const Vec3i& lo, const Vec3i& dims, Scratch& scratch)
      : h_(h), inv_h_(1.0 / h), lo_(lo), dims_(dims), in_(scratch.in), out_(scratch.out),
        in_list_(scratch.in_list), out_list_(scratch.out_list) {
    const std::size_t n = static_cast<std::size_t>(dims.x()) * dims.y() * dims.z();
    if (in_.size() < n) {
      in_.resize(n, kInf);
      out_.resize(n, kInf);
    }
    sx_ = dims.x();
    sxy_ = static_cast<std::size_t>(dims.x()) * dims.y();
    half_ = 0.5 * h;
    half_diag_ = 0.5 * std::sqrt(3.0) * h;
  }

  double h() const { return h_; }
  const Vec3i& lo() const { return lo_; }
  const Vec3i& dims() const { return dims_; }
  Vec3i cell(uint32_t index) const {
    return Vec3i(static_cast<int>(index % sx_), static_cast<int>((index / sx_) % dims_.y()),
                 static_cast<int>(index / sxy_));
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

  void clear_input() {
    for (uint32_t i : in_list_) in_[i] = kInf;
    in_list_.clear();
  }

  void mark_output(uint32_t index, float time) {
    float& c = out_[index];
    if (time < c) {
      if (c == kInf) out_list_.push_back(index);
      c = time;
    }
  }

  //! Marks every cell whose closed box meets both the box [s − e, s + e] and the ball (s, radius);
  //! on an axis a with fixed[a] ≥ 0 only that cell index (the motion keeps the coordinate).
  void mark(const Vec3& s, const Vec3& e, double radius, const Vec3i& fixed, float time) {
    int first[3], last[3];
    for (int a = 0; a < 3; ++a) {
      if (fixed[a] >= 0) {
        first[a] = last[a] = fixed[a];
        continue;
      }
      const double ext = std::min(e[a], radius) + kEps;
      first[a] = floor_int((s[a] - ext) * inv_h_) - lo_[a];
      last[a] = floor_int((s[a] + ext) * inv_h_) - lo_[a];
      if (first[a] < 0 || last[a] >= dims_[a]) {
        clipped_ = true;
        first[a] = std::max(first[a], 0);
        last[a] = std::min(last[a], dims_[a] - 1);
      }
    }
    const double r2 = (radius + kEps) * (radius + kEps);
    // Squared distance from s to the slab of cell k on axis a (0 on a fixed axis).
    auto axis_gap = [&](int a, int k) {
      if (fixed[a] >= 0) return 0.0;
      const double box_lo = (lo_[a] + k) * h_;
      const double g = std::max(std::max(0.0, box_lo - s[a]), s[a] - (box_lo + h_));
      return g * g;
    };
    // Per row the cells within the ball form one run: those whose x interval meets
    // [s.x − d, s.x + d], d = √(r2 − gap²) (plus a slack, so the run holds every cell the
    // per-cell test would take). When both ends of the box's run pass the test, no root is needed.
    const bool fixed_x = fixed[0] >= 0;
    const double gx_first = axis_gap(0, first[0]), gx_last = axis_gap(0, last[0]);
    for (int z = first[2]; z <= last[2]; ++z) {
      const double dz2 = axis_gap(2, z);
      if (dz2 > r2) continue;
      for (int y = first[1]; y <= last[1]; ++y) {
        const double dyz2 = dz2 + axis_gap(1, y);
        if (dyz2 > r2) continue;
        int x0 = first[0], x1 = last[0];
        if (!fixed_x && (dyz2 + gx_first > r2 || dyz2 + gx_last > r2)) {
          const double d = std::sqrt(r2 - dyz2) + kEps;
          x0 = std::max(x0, floor_int((s[0] - d) * inv_h_) - lo_[0]);
          x1 = std::min(x1, floor_int((s[0] + d) * inv_h_) - lo_[0]);
        }
        const std::size_t row_index = z * sxy_ + y * sx_;
        float* row = out_.data() + row_index;
        for (int x = x0; x <= x1; ++x) {
          float& c = row[x];
          if (time < c) {
            if (c == kInf) out_list_.push_back(static_cast<uint32_t>(row_index + x));
            c = time;
          }
        }
      }
    }
  }

  //! Moves the output set out (entries), leaving the output grid all +inf.
  void take_output(std::vector<Entry>& into) {
    for (uint32_t i : out_list_) {
      into.push_back(Entry{lo_ + cell(i), out_[i]});
      out_[i] = kInf;
    }
    out_list_.clear();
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
  double half_ = 0.0, half_diag_ = 0.0;
  bool clipped_ = false;
};

//! What is swept: a closed cube (edge h, centre) or a ball (radius) about a point.
struct Shape {
  Vec3 centre;
  bool cube = false;
  double radius = 0.0;  // ball radius; for a cube (√3/2)·h
  Vec3i cell;           // grid cell of a cube
};

//! The lower bound of |δ| / v over the piece [lo, hi].
double piece_time(double lo, double hi, double inv_velocity) {
  const double d = (lo <= 0.0 && hi >= 0.0) ? 0.0 : std::min(std::abs(lo), std::abs(hi));
  return d * inv_velocity;
}

//! Sweeps a shape through the joint's interval into the output grid (SPEC §1.2; see class comment (b)).
void sweep_shape(WorkGrid& grid, const Sweep& j, const Shape& shape, float time, double step, double time_step) {
  // Times are floored to whole time steps (still lower bounds): equal neighbours need no sweep.
  auto level = [time_step](double t) { return time_step > 0.0 ? std::floor(t / time_step) * time_step : t; };
  const double len = j.upper - j.lower;
  const double half = grid.half();
  Vec3i fixed(-1, -1, -1);
  if (j.prismatic) {
    if (shape.cube && j.aligned >= 0) {
      for (int a = 0; a < 3; ++a) {
        if (a != j.aligned) fixed[a] = shape.cell[a];
      }
    }
    const int n = std::max(1, static_cast<int>(std::ceil(len / step)));
    const double piece = len / n;
    const Vec3 abs_axis = j.axis.cwiseAbs();
    const Vec3 e = (shape.cube ? Vec3::Constant(half) : Vec3::Constant(shape.radius)) + abs_axis * (0.5 * piece);
    const double radius = shape.radius + 0.5 * piece;
    for (int k = 0; k < n; ++k) {
      const double lo = j.lower + k * piece, hi = lo + piece;
      const double t = std::max(static_cast<double>(time), piece_time(lo, hi, j.inv_velocity));
      grid.mark(shape.centre + (0.5 * (lo + hi)) * j.axis, e, radius, fixed, time_down(level(t)));
    }
    return;
  }
  // Revolute.
  if (shape.cube && j.aligned >= 0) fixed[j.aligned] = shape.cell[j.aligned];
  const Vec3 w = shape.centre - j.origin;
  const double along = w.dot(j.axis);
  const Vec3 radial = w - along * j.axis;
  const Vec3 perp = j.axis.cross(radial);
  const Vec3 foot = j.origin + along * j.axis;
  const double rho = radial.norm();
  // A point of the shape is at most this far from the axis.
  const double rho_shape = rho + (shape.cube ? shape.radius : 0.0);
  const int n = std::max(1, static_cast<int>(std::ceil(len * rho_shape / step)));
  const double piece = len / n;
  const double disp = 0.5 * piece * rho_shape;  // largest displacement of a shape point within a piece
  const Vec3 disp_axis = (Vec3::Ones() - j.axis.cwiseAbs2()).cwiseMax(0.0).cwiseSqrt() * disp;
  const double radius = shape.radius + 0.5 * piece * rho;
  const double cp = std::cos(piece), sp = std::sin(piece);
  double c = std::cos(j.lower + 0.5 * piece), s = std::sin(j.lower + 0.5 * piece);
  const Vec3& u = j.axis;
  for (int k = 0; k < n; ++k) {
    const double lo = j.lower + k * piece, hi = lo + piece;
    const double t = std::max(static_cast<double>(time), piece_time(lo, hi, j.inv_velocity));
    const Vec3 centre = foot + c * radial + s * perp;
    Vec3 e;
    if (shape.cube) {
      // Bounding box of the cube turned by the piece's midpoint angle: R = c·I + s·[u]× + (1 − c)·u·uᵀ.
      // Row sums of |R| in scalars (the same sums in the same order as R.cwiseAbs().rowwise().sum()).
      const double oc = 1.0 - c;
      const double ux = u.x(), uy = u.y(), uz = u.z();
      e.x() = (std::abs(c + oc * ux * ux) + std::abs(oc * ux * uy - s * uz) + std::abs(oc * ux * uz + s * uy)) * half;
      e.y() = (std::abs(oc * uy * ux + s * uz) + std::abs(c + oc * uy * uy) + std::abs(oc * uy * uz - s * ux)) * half;
      e.z() = (std::abs(oc * uz * ux - s * uy) + std::abs(oc * uz * uy + s * ux) + std::abs(c + oc * uz * uz)) * half;
      e += disp_axis;
    } else {
      e = Vec3::Constant(shape.radius) + disp_axis;
    }
    grid.mark(centre, e, radius, fixed, time_down(level(t)));
    const double c2 = c * cp - s * sp;
    s = s * cp + c * sp;
    c = c2;
  }
}

//! Lower bounds of the time to move a cell k steps along a line: τ(k) = (k − 1)⁺ · step / v, k = 0..k_max.
std::vector<float> shift_times(int k_max, double step, double inv_velocity) {
  std::vector<float> tau(static_cast<std::size_t>(k_max) + 1);
  for (int k = 0; k <= k_max; ++k) tau[k] = time_down(std::max(0, k - 1) * step * inv_velocity);
  return tau;
}

//! The largest shift (in cells of `step`) that a displacement in [0, d] can reach: (k − 1)·step < d.
int max_shift(double d, double step) { return d > 0.0 ? static_cast<int>(std::floor(d / step)) + 1 : 0; }

//! out[i] = min over k in [−k_neg, k_pos] of max(in[i − k], τ(|k|)) on a line of n values (cyclic
//! when `cyclic`; k_pos, k_neg ≤ n then); min-assigned into out. τ is nondecreasing, so one pass per
//! direction with a queue of candidate sources gives the exact minimum in O(n): a source after
//! another with no greater value is never worse (nearer, so no later), and once τ from the front
//! source reaches the next one's value the front never wins again; the front is then the best.
void line_sweep(const float* in, int n, int k_pos, int k_neg, const std::vector<float>& tau, bool cyclic, float* out) {
  thread_local std::vector<int> queue;
  thread_local std::vector<float> best;
  best.assign(in, in + n);
  // Sources before the cell (dir = +1, up to k_pos away) or after it (dir = −1, up to k_neg), in
  // steps t along the direction of travel; cell(t) is the cell of step t (wrapping on a cyclic line,
  // whose steps start k before the line).
  auto pass = [&](int k, int dir) {
    if (k <= 0) return;
    auto cell = [&](int t) {
      const int c = dir > 0 ? t : n - 1 - t;
      return c < 0 ? c + n : (c >= n ? c - n : c);  // |t| ≤ n + k ≤ 2n: one wrap at most
    };
    queue.resize(static_cast<std::size_t>(n) + k + 1);
    int head = 0, tail = 0;  // queue[head, tail): steps whose values strictly increase
    for (int t = cyclic ? -k : 0; t < n; ++t) {
      if (t >= 0) {
        while (head < tail && t - queue[head] > k) ++head;
        while (tail - head >= 2 && tau[t - queue[head]] >= in[cell(queue[head + 1])]) ++head;
        if (head < tail) {
          const int j = queue[head];
          float& b = best[cell(t)];
          b = std::min(b, std::max(in[cell(j)], tau[t - j]));
        }
      }
      const float a = in[cell(t)];
      while (head < tail && in[cell(queue[tail - 1])] >= a) --tail;
      queue[tail++] = t;
    }
  };
  pass(k_pos, +1);
  pass(k_neg, -1);
  for (int i = 0; i < n; ++i) out[i] = std::min(out[i], best[i]);
}

//! Exact sweep of the input set along a lattice-aligned prismatic joint (class comment (e)).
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

//! Exact sweep of the input set about a z-aligned revolute joint via a polar table (class comment (e)).
void sweep_revolute_z_exact(WorkGrid& grid, const Sweep& j) {
  const double h = grid.h();
  const Vec3i& dims = grid.dims();
  const Vec3i& glo = grid.lo();
  const double ox = j.origin.x(), oy = j.origin.y();
  const double sign = j.axis.z();  // rotation by δ about the axis = by sign·δ about +z
  const double a_pos = sign > 0 ? j.upper : -j.lower, a_neg = sign > 0 ? -j.lower : j.upper;
  // Corner angles and distances of the column grid, relative to the axis.
  const int nx = dims.x(), ny = dims.y();
  auto corner_x = [&](int x) { return (glo.x() + x) * h - ox; };
  auto corner_y = [&](int y) { return (glo.y() + y) * h - oy; };
  std::vector<double> corner_angle(static_cast<std::size_t>(nx + 1) * (ny + 1));
  for (int y = 0; y <= ny; ++y) {
    for (int x = 0; x <= nx; ++x) corner_angle[y * (nx + 1) + x] = std::atan2(corner_y(y), corner_x(x));
  }
  // Radius interval of each column (closed square), and the rings in use (those of input cells).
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
        const double ref = std::atan2(0.5 * (y0 + y1), 0.5 * (x0 + x1));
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
  const int n_rings = static_cast<int>(std::floor(rho_top / h + kEps)) + 1;
  std::vector<int> ring_bins(n_rings), ring_offset(n_rings + 1, 0);
  for (int i = 0; i < n_rings; ++i) {
    ring_bins[i] = std::max(8, static_cast<int>(std::ceil(2.0 * kPi * (i + 1))));
    ring_offset[i + 1] = ring_offset[i] + ring_bins[i];
  }
  // The polar cells a column can overlap: per ring a cyclic bin range (first, count).
  struct Span {
    int ring, first, count;
  };
  std::vector<uint32_t> span_begin(columns.size() + 1, 0);
  std::vector<Span> spans;
  for (std::size_t ci = 0; ci < columns.size(); ++ci) {
    const Column& c = columns[ci];
    const int r0 = static_cast<int>(std::floor(c.rho_min / h - kEps));
    const int r1 = std::min(n_rings - 1, static_cast<int>(std::floor(c.rho_max / h + kEps)));
    for (int r = std::max(0, r0); r <= r1; ++r) {
      const int nb = ring_bins[r];
      if (c.all_angles) {
        spans.push_back(Span{r, 0, nb});
        continue;
      }
      const double da = 2.0 * kPi / nb;
      const int b0 = static_cast<int>(std::floor((c.a_min + kPi) / da - 1e-9));
      const int b1 = static_cast<int>(std::floor((c.a_max + kPi) / da + 1e-9));
      spans.push_back(Span{r, ((b0 % nb) + nb) % nb, std::min(nb, b1 - b0 + 1)});
    }
    span_begin[ci + 1] = static_cast<uint32_t>(spans.size());
  }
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
  for (std::size_t col = 0; col < columns.size(); ++col) {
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

//! Scratch of the polar sweep, reused per thread (see ReachabilityGrid's thread-safety note).
struct PolarScratch {
  struct Foot {
    double z_lo, z_hi, rho_lo, rho_hi, phi, half_angle;  // half_angle < 0: every angle
    float time;
  };
  std::vector<Foot> feet;
  std::vector<float> polar, swept;
  std::vector<uint8_t> row_used;
  std::vector<int> ring_bins, ring_offset, near_left, near_right;
  std::vector<double> dir_cos, dir_sin;
  std::vector<float> tau;
};
thread_local PolarScratch t_polar;

//! out[i] = min(out[i], min over k in [−k_pos, k_neg]... ) as line_sweep (cyclic), skipping the bins
//! farther than the window from every finite one: near_left / near_right are scratch of n ints.
void cyclic_sweep_sparse(const float* in, int n, int k_pos, int k_neg, const float* tau, int* near_left,
                         int* near_right, float* out) {
  const int big = n + 1;
  // Distance to the nearest finite bin at or before (after) each bin, cyclically.
  int d = big;
  for (int pass = 0; pass < 2; ++pass) {
    for (int i = 0; i < n; ++i) {
      d = in[i] < kInf ? 0 : std::min(big, d + 1);
      near_left[i] = d;
    }
  }
  d = big;
  for (int pass = 0; pass < 2; ++pass) {
    for (int i = n - 1; i >= 0; --i) {
      d = in[i] < kInf ? 0 : std::min(big, d + 1);
      near_right[i] = d;
    }
  }
  const int k_all = std::max(k_pos, k_neg);
  for (int i = 0; i < n; ++i) {
    // A source i − m (m ≤ k_pos) moves forward onto i; a source i + m (m ≤ k_neg) backward.
    const int m0 = std::min(near_left[i] <= k_pos ? near_left[i] : big, near_right[i] <= k_neg ? near_right[i] : big);
    if (m0 >= big) continue;
    float best = in[i];
    for (int m = std::max(1, m0); m <= k_all; ++m) {
      const float t = tau[m];
      if (t >= best) break;
      if (m <= k_pos) {
        int src = i - m;
        if (src < 0) src += n;
        best = std::min(best, std::max(in[src], t));
      }
      if (m <= k_neg) {
        int src = i + m;
        if (src >= n) src -= n;
        best = std::min(best, std::max(in[src], t));
      }
    }
    out[i] = std::min(out[i], best);
  }
}

//! Exact sweep about an arbitrary revolute axis via a polar table (class comment (f)): the input
//! cubes and the stage's own points (balls of `point_radius`) enter every polar cell their
//! conservative footprint meets, each (ring, z') row is swept along the angle, and every occupied
//! polar cell marks every grid cell meeting its circumscribed ball.
void sweep_revolute_polar(WorkGrid& grid, const Sweep& j, const Points3& points, const std::vector<int>& ids,
                          double point_radius, double time_step) {
  PolarScratch& s = t_polar;
  const double h = grid.h();
  const Vec3& u = j.axis;
  // An orthonormal frame (e1, e2, u).
  const Vec3 e1 = (std::abs(u.x()) < 0.9 ? Vec3::UnitX() : Vec3::UnitY()).cross(u).normalized();
  const Vec3 e2 = u.cross(e1);
  // Half-extent of a cube along u and its radius about its centre's axis line.
  const double hz = 0.5 * h * (std::abs(u.x()) + std::abs(u.y()) + std::abs(u.z()));
  double min_us2 = 3.0;
  for (int c = 0; c < 8; ++c) {
    const double us = ((c & 1) ? 1 : -1) * u.x() + ((c & 2) ? 1 : -1) * u.y() + ((c & 4) ? 1 : -1) * u.z();
    min_us2 = std::min(min_us2, us * us);
  }
  const double r_perp = 0.5 * h * std::sqrt(std::max(0.0, 3.0 - min_us2)) + kEps;
  s.feet.clear();
  double z_min = std::numeric_limits<double>::infinity(), z_max = -z_min, rho_top = 0.0;
  auto add_foot = [&](const Vec3& p, double ext_z, double ext_r, float time) {
    const Vec3 w = p - j.origin;
    const double zc = w.dot(u), x = w.dot(e1), y = w.dot(e2);
    const double rho = std::sqrt(x * x + y * y);
    PolarScratch::Foot f;
    f.z_lo = zc - ext_z - kEps;
    f.z_hi = zc + ext_z + kEps;
    f.rho_lo = std::max(0.0, rho - ext_r);
    f.rho_hi = rho + ext_r;
    f.phi = std::atan2(y, x);
    f.half_angle = rho > ext_r ? std::asin(std::min(1.0, ext_r / rho)) + 1e-9 : -1.0;
    f.time = time;
    z_min = std::min(z_min, f.z_lo), z_max = std::max(z_max, f.z_hi), rho_top = std::max(rho_top, f.rho_hi);
    s.feet.push_back(f);
  };
  for (uint32_t index : grid.input_list()) add_foot(grid.centre(grid.cell(index)), hz, r_perp, grid.input_time(index));
  for (int i : ids) add_foot(points.row(i).transpose(), point_radius, point_radius + kEps, 0.0f);
  if (s.feet.empty()) return;
  // Rings of width h (ring i has max(8, ⌈2π(i + 1)⌉) bins, ≤ h long at its outer radius), z' bins of h.
  const int n_rings = static_cast<int>(std::floor(rho_top / h)) + 1;
  const int z0 = static_cast<int>(std::floor(z_min / h)), n_z = static_cast<int>(std::floor(z_max / h)) - z0 + 1;
  s.ring_bins.resize(n_rings);
  s.ring_offset.assign(n_rings + 1, 0);
  for (int i = 0; i < n_rings; ++i) {
    s.ring_bins[i] = std::max(8, static_cast<int>(std::ceil(2.0 * kPi * (i + 1))));
    s.ring_offset[i + 1] = s.ring_offset[i] + s.ring_bins[i];
  }
  const std::size_t layer = static_cast<std::size_t>(s.ring_offset[n_rings]);
  const std::size_t table = layer * n_z;
  s.polar.assign(table, kInf);
  s.swept.assign(table, kInf);
  s.row_used.assign(static_cast<std::size_t>(n_rings) * n_z, 0);
  // Cartesian -> polar.
  for (const PolarScratch::Foot& f : s.feet) {
    const int zb0 = static_cast<int>(std::floor(f.z_lo / h)) - z0, zb1 = static_cast<int>(std::floor(f.z_hi / h)) - z0;
    const int r0 = static_cast<int>(std::floor(f.rho_lo / h)), r1 = std::min(n_rings - 1, static_cast<int>(std::floor(f.rho_hi / h)));
    for (int r = r0; r <= r1; ++r) {
      const int nb = s.ring_bins[r];
      int first = 0, count = nb;
      if (f.half_angle >= 0.0) {
        const double da = 2.0 * kPi / nb;
        const int b0 = static_cast<int>(std::floor((f.phi - f.half_angle + kPi) / da));
        const int b1 = static_cast<int>(std::floor((f.phi + f.half_angle + kPi) / da));
        first = ((b0 % nb) + nb) % nb;
        count = std::min(nb, b1 - b0 + 1);
      }
      for (int zb = zb0; zb <= zb1; ++zb) {
        s.row_used[zb * n_rings + r] = 1;
        float* ring = s.polar.data() + zb * layer + s.ring_offset[r];
        for (int b = first, k = 0; k < count; ++k, b = (b + 1 == nb ? 0 : b + 1)) ring[b] = std::min(ring[b], f.time);
      }
    }
  }
  // Bin centre directions.
  s.dir_cos.resize(layer);
  s.dir_sin.resize(layer);
  for (int r = 0; r < n_rings; ++r) {
    const int nb = s.ring_bins[r];
    for (int b = 0; b < nb; ++b) {
      const double a = -kPi + (b + 0.5) * 2.0 * kPi / nb;
      s.dir_cos[s.ring_offset[r] + b] = std::cos(a);
      s.dir_sin[s.ring_offset[r] + b] = std::sin(a);
    }
  }
  auto level = [time_step](double t) { return time_step > 0.0 ? std::floor(t / time_step) * time_step : t; };
  const double sign = 1.0;  // the frame (e1, e2, u) is right-handed: δ turns φ by +δ
  const double a_pos = sign * j.upper, a_neg = -sign * j.lower;
  s.near_left.resize(s.ring_bins.back());
  s.near_right.resize(s.ring_bins.back());
  for (int r = 0; r < n_rings; ++r) {
    const int nb = s.ring_bins[r];
    const double da = 2.0 * kPi / nb;
    const int k_pos = std::min(max_shift(a_pos, da), nb), k_neg = std::min(max_shift(a_neg, da), nb);
    const int k_all = std::max(k_pos, k_neg);
    s.tau.resize(k_all + 1);
    for (int k = 0; k <= k_all; ++k) s.tau[k] = time_down(level(std::max(0, k - 1) * da * j.inv_velocity));
    // Circumscribed ball of a polar cell about (ρ_mid, bin centre, z'_mid).
    const double rho0 = r * h, rho1 = (r + 1) * h, rho_mid = 0.5 * (rho0 + rho1), cd = std::cos(0.5 * da);
    const double d0 = rho0 * rho0 + rho_mid * rho_mid - 2.0 * rho0 * rho_mid * cd;
    const double d1 = rho1 * rho1 + rho_mid * rho_mid - 2.0 * rho1 * rho_mid * cd;
    const double radius = std::sqrt(std::max(d0, d1) + 0.25 * h * h) + kEps;
    const Vec3 extent = Vec3::Constant(radius);
    for (int zb = 0; zb < n_z; ++zb) {
      if (!s.row_used[zb * n_rings + r]) continue;
      const std::size_t off = zb * layer + s.ring_offset[r];
      float* out = s.swept.data() + off;
      cyclic_sweep_sparse(s.polar.data() + off, nb, k_pos, k_neg, s.tau.data(), s.near_left.data(),
                          s.near_right.data(), out);
      // Polar -> cartesian.
      const Vec3 axis_point = j.origin + ((z0 + zb + 0.5) * h) * u;
      for (int b = 0; b < nb; ++b) {
        if (!(out[b] < kInf)) continue;
        const Vec3 centre = axis_point + rho_mid * (s.dir_cos[s.ring_offset[r] + b] * e1 + s.dir_sin[s.ring_offset[r] + b] * e2);
        grid.mark(centre, extent, radius, Vec3i(-1, -1, -1), out[b]);
      }
    }
  }
}

//! Conservative bounds of the set `b` swept by joint j (a full turn for a revolute joint).
Bounds swept_bounds(const Bounds& b, const Sweep& j) {
  Bounds out = b;
  if (b.empty()) return out;
  if (j.prismatic) {
    Bounds moved = b;
    moved.lo += (j.lower * j.axis).cwiseMin(j.upper * j.axis);
    moved.hi += (j.lower * j.axis).cwiseMax(j.upper * j.axis);
    out.add(moved);
    return out;
  }
  double rho_max = 0.0;
  Bounds foot;
  for (int corner = 0; corner < 8; ++corner) {
    const Vec3 p((corner & 1) ? b.hi.x() : b.lo.x(), (corner & 2) ? b.hi.y() : b.lo.y(),
                 (corner & 4) ? b.hi.z() : b.lo.z());
    const Vec3 w = p - j.origin;
    const double along = w.dot(j.axis);
    rho_max = std::max(rho_max, (w - along * j.axis).norm());
    foot.add(j.origin + along * j.axis);
  }
  const Vec3 ext = (Vec3::Ones() - j.axis.cwiseAbs2()).cwiseMax(0.0).cwiseSqrt() * rho_max;
  foot.lo -= ext;
  foot.hi += ext;
  out.add(foot);
  return out;
}

std::string joint_label(const robot::JointMotion& m, std::size_t j) {
  return "motion " + std::to_string(j) + (m.name.empty() ? std::string() : " (" + m.name + ")");
}

Sweep prepare(const robot::JointMotion& m, std::size_t j, double horizon) {
  const std::string label = joint_label(m, j);
  if (!m.axis_base.allFinite() || m.axis_base.norm() < 1e-9) {
    throw std::invalid_argument("state.motions: " + label + ": axis_base must be a finite non-zero vector");
  }
  if (!m.origin_base.allFinite()) throw std::invalid_argument("state.motions: " + label + ": origin_base must be finite");
  if (!(m.max_velocity > 0.0)) {
    throw std::invalid_argument("state.motions: " + label + ": max_velocity must be positive");
  }
  if (std::isnan(m.lower_delta) || std::isnan(m.upper_delta)) {
    throw std::invalid_argument("state.motions: " + label + ": lower_delta / upper_delta must not be NaN");
  }
  Sweep s;
  s.prismatic = m.prismatic;
  s.axis = m.axis_base.normalized();
  for (int a = 0; a < 3; ++a) {
    if (std::abs(s.axis[(a + 1) % 3]) < kAlignedTol && std::abs(s.axis[(a + 2) % 3]) < kAlignedTol) {
      s.aligned = a;
      const double sign = s.axis[a] < 0 ? -1.0 : 1.0;
      s.axis = Vec3::Zero();
      s.axis[a] = sign;
    }
  }
  s.origin = m.origin_base;
  const double reach = m.max_velocity * horizon;  // +inf for an infinite velocity
  s.lower = std::min(0.0, std::max(m.lower_delta, -reach));
  s.upper = std::max(0.0, std::min(m.upper_delta, reach));
  s.inv_velocity = std::isinf(m.max_velocity) ? 0.0 : 1.0 / m.max_velocity;
  if (!s.prismatic && s.lower <= -kPi && s.upper >= kPi) {
    // A full turn: every angle θ in [−π, π] is reached first with |δ| = |θ|.
    s.lower = -kPi;
    s.upper = kPi;
  }
  if (!std::isfinite(s.lower) || !std::isfinite(s.upper)) {
    throw std::invalid_argument("state.motions: " + label +
                                ": unbounded reachable interval (no finite velocity and no limit)");
  }
  return s;
}

}  // namespace

std::size_t ReachableSet::count() const { return closerange::count(reachable); }

VoxelMask CompactReachableSet::members() const {
  VoxelMask out(ticks.size());
  const uint8_t* __restrict t = ticks.data();
  uint8_t* __restrict in = out.data();
  for (std::size_t i = 0; i < ticks.size(); ++i) in[i] = t[i] != kUnreachable;
  return out;
}

CompactReachableSet compact(const ReachableSet& set, double horizon) {
  if (!(horizon > 0.0)) throw std::invalid_argument("compact: horizon must be positive");
  CompactReachableSet out;
  out.tick = horizon / (CompactReachableSet::kUnreachable - 1);
  out.dims = set.dims;
  out.sweep_cell = set.sweep_cell;
  out.ticks.resize(set.min_time.size());
  for (std::size_t i = 0; i < set.min_time.size(); ++i) {
    const double t = set.min_time[i];
    // Rounded down (a lower bound); a time above the horizon (none should be) keeps the last tick.
    out.ticks[i] = std::isfinite(t) ? static_cast<uint8_t>(std::min(std::floor(std::max(0.0, t) / out.tick),
                                                                     CompactReachableSet::kUnreachable - 1.0))
                                    : CompactReachableSet::kUnreachable;
  }
  return out;
}

namespace {

void check_advance(double tau, double horizon) {
  if (!(tau >= 0.0 && std::isfinite(tau))) throw std::invalid_argument("advanced: tau must be finite and >= 0");
  if (!(horizon > 0.0)) throw std::invalid_argument("advanced: horizon must be positive");
}

//! Whether a cell of tick k of `wider` is in the advanced set: max(0, k·tick − tau) ≤ horizon.
bool in_advanced(const CompactReachableSet& wider, int k, double tau, double horizon) {
  return k != CompactReachableSet::kUnreachable && std::max(0.0, k * wider.tick - tau) <= horizon;
}

}  // namespace

VoxelMask advanced_members(const CompactReachableSet& wider, double tau, double horizon) {
  check_advance(tau, horizon);
  // The members are the cells whose tick is at most the last tick still in (ticks only grow with time).
  int last = -1;
  while (last + 1 < CompactReachableSet::kUnreachable && in_advanced(wider, last + 1, tau, horizon)) ++last;
  VoxelMask out(wider.ticks.size());
  const std::size_t size = wider.ticks.size();
  const uint8_t* __restrict ticks = wider.ticks.data();
  uint8_t* __restrict in = out.data();
  const auto threshold = static_cast<uint8_t>(last + 1);  // last < kUnreachable: at most 255
  for (std::size_t i = 0; i < size; ++i) in[i] = ticks[i] < threshold;  // a loop the compiler vectorises
  return out;
}

ReachableSet advanced(const CompactReachableSet& wider, double tau, double horizon) {
  check_advance(tau, horizon);
  ReachableSet out;
  out.dims = wider.dims;
  out.sweep_cell = wider.sweep_cell;
  out.min_time.resize(wider.ticks.size());
  out.reachable.resize(wider.ticks.size());
  // One value per tick: the table is exact for every cell with that tick.
  constexpr float kInf = std::numeric_limits<float>::infinity();
  std::array<float, 256> time_of;
  std::array<uint8_t, 256> in_of;
  for (int k = 0; k < 256; ++k) {
    const double t = k == CompactReachableSet::kUnreachable ? kInf : std::max(0.0, k * wider.tick - tau);
    auto f = static_cast<float>(t);
    if (f > t) f = std::nextafter(f, 0.0f);  // a lower bound after rounding too
    in_of[k] = in_advanced(wider, k, tau, horizon);
    time_of[k] = in_of[k] ? f : kInf;
  }
  for (std::size_t i = 0; i < wider.ticks.size(); ++i) {
    out.min_time[i] = time_of[wider.ticks[i]];
    out.reachable[i] = in_of[wider.ticks[i]];
  }
  return out;
}

ReachabilityGrid::ReachabilityGrid(const Config& config) : config_(config) {
  auto bad = [](const char* field, const char* what) {
    throw std::invalid_argument(std::string("ReachabilityGrid.Config.") + field + ": " + what);
  };
  if (!(config.horizon > 0.0) || !std::isfinite(config.horizon)) bad("horizon", "must be positive and finite (s)");
  if (!(config.point_radius >= 0.0) || !std::isfinite(config.point_radius)) {
    bad("point_radius", "must be non-negative and finite (m)");
  }
  if (!(config.sweep_cell >= 0.0) || !std::isfinite(config.sweep_cell)) {
    bad("sweep_cell", "must be non-negative (m; 0 = the lattice resolution)");
  }
  if (!(config.step_fraction > 0.0) || !(config.step_fraction <= 4.0)) bad("step_fraction", "must be in (0, 4]");
  if (!(config.time_step >= 0.0) || !std::isfinite(config.time_step)) bad("time_step", "must be non-negative (s)");
  if (config.max_cells == 0 || config.max_cells > (std::size_t{1} << 32)) bad("max_cells", "must be in [1, 2^32]");
}

ReachableSet ReachabilityGrid::compute(const Lattice& lattice, const robot::RobotState& state,
                                       const Points3& points_base, const std::vector<int>& link_of_point) const {
  const std::size_t n_points = static_cast<std::size_t>(points_base.rows());
  if (link_of_point.size() != n_points) {
    throw std::invalid_argument("link_of_point: length " + std::to_string(link_of_point.size()) +
                                " differs from the number of points " + std::to_string(n_points));
  }
  if (!points_base.allFinite()) throw std::invalid_argument("points_base: must be finite");
  const std::size_t n_motions = state.motions.size();
  // Which motion moves each point (-1: none).
  std::vector<std::vector<int>> points_of(n_motions);
  std::vector<int> fixed_points;
  for (std::size_t i = 0; i < n_points; ++i) {
    const int link = link_of_point[i];
    if (link < 0 || static_cast<std::size_t>(link) >= state.link_motion.size()) {
      throw std::invalid_argument("link_of_point: link " + std::to_string(link) + " of point " + std::to_string(i) +
                                  " outside state.link_motion (" + std::to_string(state.link_motion.size()) +
                                  " links)");
    }
    const int motion = state.link_motion[link];
    if (motion < -1 || motion >= static_cast<int>(n_motions)) {
      throw std::invalid_argument("state.link_motion: link " + std::to_string(link) + " names motion " +
                                  std::to_string(motion) + " of " + std::to_string(n_motions));
    }
    (motion < 0 ? fixed_points : points_of[motion]).push_back(static_cast<int>(i));
  }
  std::vector<Sweep> sweeps;
  sweeps.reserve(n_motions);
  for (std::size_t j = 0; j < n_motions; ++j) {
    const int parent = state.motions[j].parent_joint;
    if (parent != -1 && (parent <= static_cast<int>(j) || parent >= static_cast<int>(n_motions))) {
      throw std::invalid_argument("state.motions: " + joint_label(state.motions[j], j) + ": parent_joint " +
                                  std::to_string(parent) + " must come later (leaves to root) or be -1");
    }
    sweeps.push_back(prepare(state.motions[j], j, config_.horizon));
  }

  // Internal cell edge h, aligned with the lattice.
  const double r = lattice.resolution();
  double h = r;
  // The whole factor nearest to the target, ties towards the finer cell.
  const double target = config_.sweep_cell > 0.0 ? config_.sweep_cell : r;  // 0: the lattice's own cell
  if (target < r) {
    h = r / std::max(1.0, std::ceil(r / target - 0.5));
  } else {
    h = r * std::max(1.0, std::floor(target / r + 0.5 - 1e-9));
  }
  const double step = config_.step_fraction * h;
  const double pr = config_.point_radius;

  ReachableSet result;
  result.sweep_cell = h;
  result.dims = lattice.dims();
  result.min_time.assign(lattice.size(), kInf);
  result.reachable.assign(lattice.size(), 0);

  // Each stage gets its own working grid: conservative bounds of its input and of that input swept
  // through a full turn (or the whole travel), plus a margin for the marking's dilation.
  auto stage_grid = [&](const std::vector<Entry>& cells, const std::vector<int>& ids, const Sweep* sweep) {
    // The polar sweep marks up to ~3 h beyond its footprint, the others ~h + step.
    const bool polar = sweep && !sweep->prismatic && config_.revolute_sweep == RevoluteSweep::polar;
    const double margin = (polar ? 4.0 : 2.0) * h + step + kEps;
    Bounds input;
    for (const Entry& e : cells) {
      input.add(e.cell.cast<double>() * h);
      input.add((e.cell + Vec3i::Ones()).cast<double>() * h);
    }
    for (int i : ids) {
      Bounds b;
      b.add(points_base.row(i).transpose());
      b.grow(pr);
      input.add(b);
    }
    Bounds swept = sweep ? swept_bounds(input, *sweep) : input;
    swept.grow(margin);
    Vec3i lo, dims;
    double cells_total = 1.0;
    for (int a = 0; a < 3; ++a) {
      lo[a] = static_cast<int>(std::floor(swept.lo[a] / h)) - 1;
      const int hi = static_cast<int>(std::floor(swept.hi[a] / h)) + 1;
      dims[a] = hi - lo[a] + 1;
      cells_total *= dims[a];
    }
    if (cells_total > static_cast<double>(config_.max_cells)) {
      std::ostringstream msg;
      msg << "reach: working grid of " << cells_total << " cells of " << h << " m exceeds max_cells "
          << config_.max_cells << " (a set and its sweep span " << (swept.hi - swept.lo).transpose() << " m)";
      throw std::runtime_error(msg.str());
    }
    return WorkGrid(h, lo, dims, t_scratch);
  };

  std::vector<std::vector<Entry>> pending(n_motions);
  std::vector<Entry> roots;
  if (t_scratch.dirty) {  // an earlier call ended in an exception part-way
    std::fill(t_scratch.in.begin(), t_scratch.in.end(), kInf);
    std::fill(t_scratch.out.begin(), t_scratch.out.end(), kInf);
    t_scratch.in_list.clear();
    t_scratch.out_list.clear();
  }
  t_scratch.dirty = true;  // until the stages below leave every grid cell +inf again
  for (std::size_t j = 0; j < n_motions; ++j) {
    const Sweep& sw = sweeps[j];
    if (pending[j].empty() && points_of[j].empty()) continue;
    WorkGrid grid = stage_grid(pending[j], points_of[j], &sw);
    for (const Entry& e : pending[j]) grid.add_input(e);
    std::vector<Entry>().swap(pending[j]);
    const bool exact = config_.aligned_sweep == AlignedSweep::exact && sw.aligned >= 0 &&
                       (sw.prismatic || sw.aligned == 2);
    if (exact) {
      // The accumulated cells are swept exactly; the stage's own points (balls) by sampling, which
      // is tighter for a single point than sweeping the cell that holds it.
      if (sw.prismatic) {
        sweep_prismatic_exact(grid, sw);
      } else {
        sweep_revolute_z_exact(grid, sw);
      }
      grid.clear_input();
      for (int i : points_of[j]) {
        sweep_shape(grid, sw, Shape{points_base.row(i).transpose(), false, pr, Vec3i::Zero()}, 0.0f, step,
                    config_.time_step);
      }
      if (grid.clipped()) throw std::runtime_error("reach: a sweep left its working grid (internal bounds error)");
      const int parent = state.motions[j].parent_joint;
      grid.take_output(parent >= 0 ? pending[parent] : roots);
      continue;
    }
    if (!sw.prismatic && config_.revolute_sweep == RevoluteSweep::polar) {
      for (uint32_t index : grid.input_list()) grid.mark_output(index, grid.input_time(index));  // δ = 0
      sweep_revolute_polar(grid, sw, points_base, points_of[j], pr, config_.time_step);
      grid.clear_input();
      if (grid.clipped()) throw std::runtime_error("reach: a sweep left its working grid (internal bounds error)");
      const int parent = state.motions[j].parent_joint;
      grid.take_output(parent >= 0 ? pending[parent] : roots);
      continue;
    }
    bool axes[3] = {true, true, true};
    if (sw.aligned >= 0) {
      for (int a = 0; a < 3; ++a) axes[a] = sw.prismatic ? (a == sw.aligned) : (a != sw.aligned);
    }
    for (uint32_t index : grid.input_list()) {
      const float t = grid.input_time(index);
      grid.mark_output(index, t);  // δ = 0: the cell itself
      const Vec3i c = grid.cell(index);
      if (!grid.on_boundary(c, t, axes)) continue;
      sweep_shape(grid, sw, Shape{grid.centre(c), true, grid.half_diag(), c}, t, step,
                  config_.time_step);
    }
#ifdef CLOSERANGE_REACH_PROFILE
    {
      std::size_t nb = 0;
      for (uint32_t index : grid.input_list()) nb += grid.on_boundary(grid.cell(index), grid.input_time(index), axes);
      std::fprintf(stderr, "stage %zu %s: input %zu boundary %zu points %zu grid %dx%dx%d\n", j, state.motions[j].name.c_str(),
                   grid.input_list().size(), nb, points_of[j].size(), grid.dims().x(), grid.dims().y(), grid.dims().z());
    }
#endif
    grid.clear_input();
    for (int i : points_of[j]) {
      sweep_shape(grid, sw, Shape{points_base.row(i).transpose(), false, pr, Vec3i::Zero()}, 0.0f, step,
                  config_.time_step);
    }
    if (grid.clipped()) throw std::runtime_error("reach: a sweep left its working grid (internal bounds error)");
    const int parent = state.motions[j].parent_joint;
    grid.take_output(parent >= 0 ? pending[parent] : roots);
  }
  if (!fixed_points.empty()) {
    WorkGrid grid = stage_grid({}, fixed_points, nullptr);
    for (int i : fixed_points) {
      grid.mark(points_base.row(i).transpose(), Vec3::Constant(pr), pr, Vec3i(-1, -1, -1), 0.0f);
    }
    if (grid.clipped()) throw std::runtime_error("reach: a point left its working grid (internal bounds error)");
    grid.take_output(roots);
  }
  t_scratch.dirty = false;

  // Collapse into the lattice: a lattice cell takes the least time of the internal cells meeting it.
  const int sub = static_cast<int>(std::lround(r / h));    // internal cells per lattice cell (h <= r)
  const int super = static_cast<int>(std::lround(h / r));  // lattice cells per internal cell (h >= r)
  for (const Entry& e : roots) {
    if (h <= r) {
      Vec3i cell;
      for (int a = 0; a < 3; ++a) {
        cell[a] = e.cell[a] >= 0 ? e.cell[a] / sub : -((-e.cell[a] + sub - 1) / sub);
      }
      if (!lattice.contains(cell)) continue;
      float& m = result.min_time[lattice.index(cell)];
      m = std::min(m, e.time);
    } else {
      const Vec3i first = e.cell * super;
      for (int z = 0; z < super; ++z) {
        for (int y = 0; y < super; ++y) {
          for (int x = 0; x < super; ++x) {
            const Vec3i cell = first + Vec3i(x, y, z);
            if (!lattice.contains(cell)) continue;
            float& m = result.min_time[lattice.index(cell)];
            m = std::min(m, e.time);
          }
        }
      }
    }
  }
  for (std::size_t i = 0; i < result.min_time.size(); ++i) result.reachable[i] = result.min_time[i] < kInf;
  return result;
}

}  // namespace closerange::reach
