#include <closerange/filter/self_filter.hpp>
#include <closerange/render/render.hpp>

#include <algorithm>
#include <array>
#include <bit>
#include <cmath>
#include <limits>
#include <numbers>
#include <stdexcept>
#include <string>
#include <type_traits>

namespace closerange::filter {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kTwoPi = 2.0 * std::numbers::pi;
constexpr double kGridTolerance = 1e-6;  // px or beams: slack when mapping a footprint to ray indices
constexpr double kBoxSlack = 1e-9;       // m: added to the inflated boxes against rounding
constexpr double kSplitExtent = 2.0;     // a BVH box is split for the candidate grid while wider than this × padding
constexpr double kAnchorSlack = 1e-9;    // m: kept from the padding when a point is accepted by the anchor
// A point found farther than the padding from every link of its tile clears a ball around it (see
// pass 2); its search looks this far beyond the padding [m] for the bound (farther costs more boxes).
constexpr double kClearBeyond = 0.03;
// Pass 1 writes the labels as bits: valid (obstacle) | floor << 1.
static_assert(static_cast<uint8_t>(RayLabel::none) == 0 && static_cast<uint8_t>(RayLabel::obstacle) == 1 &&
              static_cast<uint8_t>(RayLabel::floor) == 3);

//! Where a box (sensor frame) may be seen: up to three ray rectangles (columns wrap around for
//! scanners) and the interval of values there.
struct Footprint {
  struct Rect {
    int u0, u1, v0, v1;  // inclusive
  };
  std::array<Rect, 3> rects{};
  int count = 0;
  double lo = 0.0, hi = 0.0;
  double area = 0.0;  // rays covered; 0 when nothing to stamp
  void add(int u0, int u1, int v0, int v1) {
    rects[count++] = Rect{u0, u1, v0, v1};
    area += static_cast<double>(u1 - u0 + 1) * (v1 - v0 + 1);
  }
};

//! Conservative virtual range image of the padded robot: per tile, [near, far] of every value a
//! measurement within the padding can take there, and which links were stamped there (bit
//! k % 64 for placed link k). Tiles are tile × tile rays.
struct CandidateGrid {
  int width = 0, height = 0, tile = 1, tiles_u = 0, tiles_v = 0;
  std::vector<double> near, far;
  std::vector<uint64_t> links;

  CandidateGrid(int w, int h, int t) : width(w), height(h), tile(t) {
    tiles_u = (w + t - 1) / t;
    tiles_v = (h + t - 1) / t;
    near.assign(static_cast<std::size_t>(tiles_u) * tiles_v, kInf);
    far.assign(near.size(), -kInf);
    links.assign(near.size(), 0);
  }
  //! Ray columns [u0, u1] × rows [v0, v1] (inclusive) may hold values in [lo, hi] near placed link `link`.
  void stamp(int u0, int u1, int v0, int v1, double lo, double hi, int link) {
    const uint64_t bit = uint64_t{1} << (link % 64);
    const int tu0 = u0 / tile, tu1 = u1 / tile;
    for (int tv = v0 / tile; tv <= v1 / tile; ++tv) {
      const std::size_t row = static_cast<std::size_t>(tv) * tiles_u;
      double* near_row = near.data() + row;
      double* far_row = far.data() + row;
      uint64_t* links_row = links.data() + row;
      for (int tu = tu0; tu <= tu1; ++tu) {  // vectorised
        near_row[tu] = std::min(near_row[tu], lo);
        far_row[tu] = std::max(far_row[tu], hi);
        links_row[tu] |= bit;
      }
    }
  }
  void stamp(const Footprint& f, int link) {
    for (int k = 0; k < f.count; ++k)
      stamp(f.rects[k].u0, f.rects[k].u1, f.rects[k].v0, f.rects[k].v1, f.lo, f.hi, link);
  }
};

int floor_index(double x) { return static_cast<int>(std::floor(std::clamp(x, -1e9, 1e9))); }
int ceil_index(double x) { return static_cast<int>(std::ceil(std::clamp(x, -1e9, 1e9))); }

//! Footprint of a box on a camera: pixel rectangle and z-depth interval, for points of the box
//! with z >= z_clip (every valid measurement has z >= z_clip).
Footprint camera_footprint(const sensor::DepthCamera& camera, const Vec3& lo, const Vec3& hi, double z_clip) {
  Footprint out;
  if (hi.z() < z_clip) return out;
  const double z0 = std::max(lo.z(), z_clip), z1 = hi.z();
  // u is linear-fractional in the point: its extremes over the box are at corners.
  const double iz0 = 1.0 / z0, iz1 = 1.0 / z1;
  const double xa = lo.x() * iz0, xb = lo.x() * iz1, xc = hi.x() * iz0, xd = hi.x() * iz1;
  const double ya = lo.y() * iz0, yb = lo.y() * iz1, yc = hi.y() * iz0, yd = hi.y() * iz1;
  const double umin = camera.fx * std::min(std::min(xa, xb), std::min(xc, xd)) + camera.cx;
  const double umax = camera.fx * std::max(std::max(xa, xb), std::max(xc, xd)) + camera.cx;
  const double vmin = camera.fy * std::min(std::min(ya, yb), std::min(yc, yd)) + camera.cy;
  const double vmax = camera.fy * std::max(std::max(ya, yb), std::max(yc, yd)) + camera.cy;
  const int u0 = std::max(0, ceil_index(umin - kGridTolerance));
  const int u1 = std::min(camera.width - 1, floor_index(umax + kGridTolerance));
  const int v0 = std::max(0, ceil_index(vmin - kGridTolerance));
  const int v1 = std::min(camera.height - 1, floor_index(vmax + kGridTolerance));
  if (u0 > u1 || v0 > v1) return out;
  out.add(u0, u1, v0, v1);
  out.lo = z0;
  out.hi = z1;
  return out;
}

//! Azimuth interval [a_lo, a_hi] of a box about the z axis; false when it spans the full turn.
bool azimuth_interval(const Vec3& lo, const Vec3& hi, double& a_lo, double& a_hi) {
  if (lo.x() <= 0.0 && hi.x() >= 0.0 && lo.y() <= 0.0 && hi.y() >= 0.0) return false;
  const double centre = std::atan2(0.5 * (lo.y() + hi.y()), 0.5 * (lo.x() + hi.x()));
  double dmin = kInf, dmax = -kInf;
  for (double x : {lo.x(), hi.x()})
    for (double y : {lo.y(), hi.y()}) {
      double d = std::atan2(y, x) - centre;
      d = std::remainder(d, kTwoPi);  // (−π, π]: the rectangle, off the origin, spans less than π
      dmin = std::min(dmin, d);
      dmax = std::max(dmax, d);
    }
  a_lo = centre + dmin;
  a_hi = centre + dmax;
  return true;
}

//! Beam columns of a grid (angle_min + c·increment, c < count) inside [a_lo, a_hi] modulo 2π.
template <class F>
void for_columns(double angle_min, double increment, int count, bool full, double a_lo, double a_hi, F&& f) {
  if (full) return f(0, count - 1);
  double base = std::fmod(a_lo - angle_min, kTwoPi);
  if (base < 0.0) base += kTwoPi;
  const double span = a_hi - a_lo;
  for (int k = -1; k <= 1; ++k) {
    const double lo = (base + k * kTwoPi) / increment, hi = (base + span + k * kTwoPi) / increment;
    const int c0 = std::max(0, ceil_index(lo - kGridTolerance));
    const int c1 = std::min(count - 1, floor_index(hi + kGridTolerance));
    if (c0 <= c1) f(c0, c1);
  }
}

//! Distance interval from the origin to the points of a box.
void distance_interval(const Vec3& lo, const Vec3& hi, double& d_lo, double& d_hi) {
  d_lo = (lo.cwiseMax(-hi)).cwiseMax(0.0).norm();  // distance from the origin to the box
  d_hi = lo.cwiseAbs().cwiseMax(hi.cwiseAbs()).norm();
}

Footprint laser_footprint(const sensor::LaserScanner& scanner, const Vec3& lo, const Vec3& hi) {
  Footprint out;
  if (lo.z() > 0.0 || hi.z() < 0.0) return out;  // laser points lie in the plane z = 0
  double a_lo = 0.0, a_hi = 0.0;
  const bool full = !azimuth_interval(lo, hi, a_lo, a_hi);
  distance_interval(lo, hi, out.lo, out.hi);
  for_columns(scanner.angle_min, scanner.angle_increment, scanner.count, full, a_lo, a_hi,
              [&](int c0, int c1) { out.add(c0, c1, 0, 0); });
  return out;
}

Footprint lidar_footprint(const sensor::Lidar& lidar, const Vec3& lo, const Vec3& hi) {
  Footprint out;
  double a_lo = 0.0, a_hi = 0.0;
  const bool full = !azimuth_interval(lo, hi, a_lo, a_hi);
  distance_interval(lo, hi, out.lo, out.hi);
  // Elevation atan2(z, ρ) is monotone in z and, for fixed z, in ρ: extremes at ρ_min or ρ_max.
  const double rho_min = Eigen::Vector2d(std::max({lo.x(), -hi.x(), 0.0}), std::max({lo.y(), -hi.y(), 0.0})).norm();
  const double rho_max =
      Eigen::Vector2d(std::max(std::abs(lo.x()), std::abs(hi.x())), std::max(std::abs(lo.y()), std::abs(hi.y())))
          .norm();
  const double e_hi = std::atan2(hi.z(), hi.z() >= 0.0 ? rho_min : rho_max);
  const double e_lo = std::atan2(lo.z(), lo.z() >= 0.0 ? rho_max : rho_min);
  const int r0 = std::max(0, ceil_index((e_lo - lidar.elevation_min) / lidar.elevation_increment - kGridTolerance));
  const int r1 = std::min(lidar.elevation_count - 1,
                          floor_index((e_hi - lidar.elevation_min) / lidar.elevation_increment + kGridTolerance));
  if (r0 > r1) return out;
  for_columns(lidar.azimuth_min, lidar.azimuth_increment, lidar.azimuth_count, full, a_lo, a_hi,
              [&](int c0, int c1) { out.add(c0, c1, r0, r1); });
  return out;
}

//! Compiles a hot loop twice, for AVX2 and the baseline, chosen at load time (GCC on x86-64). AVX2
//! without FMA: the same IEEE operations in the same order, so both clones give the same results.
#if defined(__GNUC__) && !defined(__clang__) && defined(__x86_64__) && !defined(__SANITIZE_ADDRESS__)
#define CLOSERANGE_FILTER_SIMD_CLONES __attribute__((target_clones("avx2", "default")))
#else
#define CLOSERANGE_FILTER_SIMD_CLONES
#endif

//! What pass 1 tests a measurement against (see first_pass_row).
struct RowLimits {
  bool camera;         //!< a camera's valid values are > 0, a scanner's >= 0
  bool floor;          //!< whether there is a floor
  float value_max;     //!< the largest float <= range_max (m <= it iff m <= range_max; rejects +inf, NaN)
  float range_min_up;  //!< the smallest float >= range_min (m < it iff m < range_min)
  float range_min;     //!< what a too-close value becomes
};

//! The floor test of one row: m · g < below with g = scale · col_term[u] + offset, in float for
//! speed (pf = the same products in float, below_f = below in float). `tol` bounds |pf − below_f
//! − (m · g − below)| for every valid m (see first_pass); a test within tol of the boundary is
//! left to the exact one in double.
struct RowFloor {
  const float* col_term = nullptr;
  float scale = 1.0f, offset = 0.0f, below = 0.0f, tol = 0.0f;
};

//! Pass 1 over one row of n rays, branch-free (vectorised): value[u] is the measurement, moved up
//! to range_min when too close, NaN when not valid; label[u] is none / obstacle / floor (0 / 1 / 3),
//! floor when valid and the float floor test says so. Returns the smallest valid measurement's bit
//! pattern (valid values are >= 0: their bits order as integers), that of +inf when there is none;
//! `ambiguous` is set when some valid ray's float floor test lay within tol of the boundary.
CLOSERANGE_FILTER_SIMD_CLONES
int32_t first_pass_row(const float* __restrict in, float* __restrict value, uint8_t* __restrict label, int n,
                       const RowLimits& limits, const RowFloor& floor, bool& ambiguous) {
  const int32_t inf_bits = std::bit_cast<int32_t>(std::numeric_limits<float>::infinity());
  const float nan_f = std::numeric_limits<float>::quiet_NaN();
  const float value_max = limits.value_max, range_min_up = limits.range_min_up, range_min = limits.range_min;
  const bool zero_valid = !limits.camera;
  int32_t min_bits = inf_bits;
  if (!limits.floor) {
    for (int u = 0; u < n; ++u) {
      const float m = in[u];
      const bool ok = ((m > 0.0f) | (zero_valid & (m == 0.0f))) & (m <= value_max);
      value[u] = ok ? (m < range_min_up ? range_min : m) : nan_f;
      min_bits = std::min(min_bits, ok ? std::bit_cast<int32_t>(m) : inf_bits);
      label[u] = static_cast<uint8_t>(ok);
    }
    return min_bits;
  }
  const float* __restrict col_term = floor.col_term;
  const float scale = floor.scale, offset = floor.offset, below = floor.below, tol = floor.tol;
  int any = 0;
  for (int u = 0; u < n; ++u) {
    const float m = in[u];
    const bool ok = ((m > 0.0f) | (zero_valid & (m == 0.0f))) & (m <= value_max);
    value[u] = ok ? (m < range_min_up ? range_min : m) : nan_f;
    min_bits = std::min(min_bits, ok ? std::bit_cast<int32_t>(m) : inf_bits);
    const float p = m * (scale * col_term[u] + offset);
    const bool on_floor = p < below;
    any |= static_cast<int>(ok & !(std::abs(p - below) > tol));
    label[u] = static_cast<uint8_t>(static_cast<uint8_t>(ok) | static_cast<uint8_t>((ok & on_floor) << 1));
  }
  ambiguous = any != 0;
  return min_bits;
}

//! The rays of a model from per-column and per-row tables: the same values as model.ray(u, v).
struct RayTable {
  std::vector<double> col_x, col_y, row_x, row_z;  // camera: col_x, row_x(=y); scanners: cos/sin
  int kind = 0;                                    // 0 camera, 1 laser, 2 lidar
  explicit RayTable(const sensor::DepthCamera& c) : kind(0) {
    col_x.resize(c.width);
    row_x.resize(c.height);
    for (int u = 0; u < c.width; ++u) col_x[u] = (u - c.cx) / c.fx;
    for (int v = 0; v < c.height; ++v) row_x[v] = (v - c.cy) / c.fy;
  }
  explicit RayTable(const sensor::LaserScanner& l) : kind(1) {
    col_x.resize(l.count);
    col_y.resize(l.count);
    for (int u = 0; u < l.count; ++u) {
      const double a = l.angle_min + u * l.angle_increment;
      col_x[u] = std::cos(a);
      col_y[u] = std::sin(a);
    }
  }
  explicit RayTable(const sensor::Lidar& l) : kind(2) {
    col_x.resize(l.azimuth_count);
    col_y.resize(l.azimuth_count);
    row_x.resize(l.elevation_count);
    row_z.resize(l.elevation_count);
    for (int u = 0; u < l.azimuth_count; ++u) {
      const double a = l.azimuth_min + u * l.azimuth_increment;
      col_x[u] = std::cos(a);
      col_y[u] = std::sin(a);
    }
    for (int v = 0; v < l.elevation_count; ++v) {
      const double e = l.elevation_min + v * l.elevation_increment;
      row_x[v] = std::cos(e);
      row_z[v] = std::sin(e);
    }
  }
  Vec3 ray(int u, int v) const {
    if (kind == 0) return Vec3(col_x[u], row_x[v], 1.0);
    if (kind == 1) return Vec3(col_x[u], col_y[u], 0.0);
    return Vec3(row_x[v] * col_x[u], row_x[v] * col_y[u], row_z[v]);
  }
};

//! A link placed in the sensor frame for one frame.
struct PlacedLink {
  const SelfFilter::Link* link;
  Isometry3 T_link_sensor, T_sensor_link;
  Vec3 centre_sensor;
  double radius;         // of the bounding sphere [m]
  double reach_squared;  // (radius + padding)²
};

//! A ball of points of which none lies within the padding of the links in `links` (tile link bits):
//! a point whose distance to each of them is known to be at least d clears the ball around it of
//! radius d − padding (the triangle inequality), less a slack against rounding.
struct ClearBall {
  Vec3 centre = Vec3::Constant(kInf);
  double radius_squared = -1.0;
  uint64_t links = 0;
  bool holds(const Vec3& p, uint64_t mask) const {
    return (mask & ~links) == 0 && (p - centre).squaredNorm() < radius_squared;
  }
};

template <class Model>
void apply_model(const Model& model, double padding, const std::vector<SelfFilter::Link>& links,
                 const std::vector<Isometry3>& T_base_link, const Isometry3& T_base_sensor,
                 const sensor::RangeImage& range, const std::optional<Floor>& floor, LabelledRays& out) {
  constexpr bool kCamera = std::is_same_v<Model, sensor::DepthCamera>;
  const int width = model.width_rays(), height = model.height_rays();
  if (range.width != width || range.height != height ||
      range.value.size() != static_cast<std::size_t>(width) * static_cast<std::size_t>(height)) {
    throw std::invalid_argument("self filter: range image " + std::to_string(range.width) + " x " +
                                std::to_string(range.height) + " (" + std::to_string(range.value.size()) +
                                " values) differs from the sensor's " + std::to_string(width) + " x " +
                                std::to_string(height));
  }
  const std::size_t n = range.value.size();
  out.range.width = width;
  out.range.height = height;
  out.range.value.resize(n);  // every element is written by pass 1 (of the same size: no allocation)
  out.label.resize(n);
  const RayTable rays(model);

  // Pass 1, every ray: valid measurements (finite, within range max; cameras > 0, scanners >= 0)
  // are obstacle or floor; too-close values move to range_min.
  const double value_max = model.range_max, range_min = model.range_min;
  const float range_min_f = static_cast<float>(range_min);
  const float* in = range.value.data();
  float* value_out = out.range.value.data();
  RayLabel* label_out = out.label.data();
  // The tests in float: m <= value_max iff m <= the largest float <= value_max (which also
  // rejects +inf), m < range_min iff m < the smallest float >= range_min.
  float value_max_f = static_cast<float>(std::min(value_max, static_cast<double>(std::numeric_limits<float>::max())));
  if (static_cast<double>(value_max_f) > value_max)
    value_max_f = std::nextafter(value_max_f, -std::numeric_limits<float>::infinity());
  float range_min_up = static_cast<float>(range_min);
  if (static_cast<double>(range_min_up) < range_min)
    range_min_up = std::nextafter(range_min_up, std::numeric_limits<float>::infinity());
  const int32_t inf_bits = std::bit_cast<int32_t>(std::numeric_limits<float>::infinity());
  // Floor: a valid measured point m · ray less than `margin` above the plane, tested before the
  // move to range_min: z_B = t_z + m · (b · ray) with b the third row of the rotation, so the test
  // is m · (b · ray) < below. b · ray = scale · col_term[u] + offset: for cameras and lasers a
  // column term plus a row term (scale 1, exact), for the lidar cos e · (b_x cos a + b_y sin a) +
  // b_z sin e. The definition is that product in double; pass 1 computes it in float and redoes,
  // in double, the rays of a row whose float test lies within `tol` of the boundary.
  const Eigen::RowVector3d b = T_base_sensor.linear().row(2);
  const double below = floor ? floor->z + floor->margin - T_base_sensor.translation().z() : 0.0;
  std::vector<double> col_term(static_cast<std::size_t>(width));
  if constexpr (kCamera) {
    for (int u = 0; u < width; ++u) col_term[u] = b.x() * rays.col_x[u];
  } else {
    for (int u = 0; u < width; ++u) col_term[u] = b.x() * rays.col_x[u] + b.y() * rays.col_y[u];
  }
  std::vector<float> col_term_f(col_term.begin(), col_term.end());
  double col_term_max = 0.0;
  for (const double c : col_term) col_term_max = std::max(col_term_max, std::abs(c));
  const RowLimits limits{kCamera, floor.has_value(), value_max_f, range_min_up, range_min_f};
  int32_t value_min_bits = inf_bits;
  for (int v = 0; v < height; ++v) {
    const std::size_t row = static_cast<std::size_t>(v) * static_cast<std::size_t>(width);
    double scale = 1.0, offset = 0.0;
    if constexpr (kCamera) {
      offset = b.y() * rays.row_x[v] + b.z();
    } else if constexpr (std::is_same_v<Model, sensor::Lidar>) {
      scale = rays.row_x[v];
      offset = b.z() * rays.row_z[v];
    }
    // With u = 2^-24: the float products err by at most 5.1 u · m · (|scale| max|col_term| + |offset|),
    // below_f by u · |below|, the double ones by far less; 8 u of the sum, rounded up, bounds it all.
    const double bound =
        8.0 * 0x1p-24 * (value_max * (std::abs(scale) * col_term_max + std::abs(offset)) + std::abs(below));
    const RowFloor row_floor{col_term_f.data(), static_cast<float>(scale), static_cast<float>(offset),
                             static_cast<float>(below), static_cast<float>(1.001 * bound + 1e-30)};
    uint8_t* label_row = reinterpret_cast<uint8_t*>(label_out + row);
    bool ambiguous = false;
    value_min_bits = std::min(
        value_min_bits, first_pass_row(in + row, value_out + row, label_row, width, limits, row_floor, ambiguous));
    if (!ambiguous) continue;
    for (int u = 0; u < width; ++u) {  // the exact test where the float one could be wrong
      const float m = in[row + static_cast<std::size_t>(u)];
      if (label_row[u] == 0) continue;
      const float p = m * (row_floor.scale * row_floor.col_term[u] + row_floor.offset);
      if (std::abs(p - row_floor.below) > 2.0f * row_floor.tol) continue;
      const bool on_floor = static_cast<double>(m) * (scale * col_term[u] + offset) < below;
      label_row[u] = on_floor ? 3 : 1;
    }
  }
  const float value_min_f = std::bit_cast<float>(value_min_bits);
  const double value_min = value_min_f == std::numeric_limits<float>::infinity() ? kInf : value_min_f;
  if (value_min == kInf) return;

  // Links in the sensor frame; the virtual range image of the padded robot: per link a cut through
  // its BVH, boxes inflated by the padding, as sensor-frame boxes (exact bounds of the moved box),
  // stamped into the tiles as per-link intervals.
  const Isometry3 T_sensor_base = T_base_sensor.inverse();
  const double inflate = padding + kBoxSlack;
  const double max_area = kCamera ? 1024.0 : 16.0;
  CandidateGrid grid(width, height, kCamera ? 8 : 1);
  std::vector<PlacedLink> placed;
  std::vector<int32_t> stack;
  for (std::size_t l = 0; l < links.size(); ++l) {
    const SelfFilter::Link& link = links[l];
    if (link.radius < 0.0) continue;
    const Isometry3 T_sensor_link = T_sensor_base * T_base_link[l];
    const Eigen::Matrix3d R = T_sensor_link.linear(), R_abs = R.cwiseAbs();
    const auto& nodes = link.bvh.nodes();
    const auto index = static_cast<int>(placed.size());
    bool seen = false;
    stack.assign(1, 0);
    while (!stack.empty()) {
      const auto& node = nodes[stack.back()];
      stack.pop_back();
      const Vec3 centre = T_sensor_link * (0.5 * (node.lo + node.hi));
      const Vec3 half = R_abs * (0.5 * (node.hi - node.lo)) + Vec3::Constant(inflate);
      const Vec3 lo = centre - half, hi = centre + half;
      Footprint f;
      if constexpr (kCamera)
        f = camera_footprint(model, lo, hi, value_min);
      else if constexpr (std::is_same_v<Model, sensor::LaserScanner>)
        f = laser_footprint(model, lo, hi);
      else
        f = lidar_footprint(model, lo, hi);
      if (f.area == 0.0) continue;
      seen = true;
      // Children help only while the box is large against the padding it is inflated by.
      if (node.count == 0 && f.area > max_area && (node.hi - node.lo).maxCoeff() > kSplitExtent * padding) {
        stack.push_back(node.first);
        stack.push_back(node.first + 1);
      } else {
        grid.stamp(f, index);
      }
    }
    if (!seen) continue;  // no ray can hold a point within the padding of this link
    const double reach = link.radius + padding + kBoxSlack;
    placed.push_back(PlacedLink{&link, T_sensor_link.inverse(), T_sensor_link, T_sensor_link * link.centre, link.radius,
                                reach * reach});
  }
  if (placed.empty()) return;

  // Pass 2, candidate rays only (tile by tile): robot iff some triangle lies within the padding.
  // Neighbouring rays are tested first against the anchor, the point of the robot's surface nearest
  // to the last robot point on the triangle found for it (a point within the padding of it is
  // robot), then against that triangle, then by a search of the BVHs of the links stamped in the
  // tile (the link of the anchor first) whose bounding spheres, inflated by the padding, hold it.
  // A candidate that is no robot point (a person reaching close to the arm) clears a ball around
  // it, the same way: its search also bounds its distance to every link stamped in its tile, and
  // a later candidate inside the ball, in a tile stamped with no other link, is no robot point
  // either — without a search. Both kinds of anchor are kept per row and per column.
  const int np = static_cast<int>(placed.size());
  int hint_link = -1;
  int32_t hint_triangle = -1;
  Vec3 anchor = Vec3::Constant(kInf);
  const double anchor_reach = padding - kAnchorSlack;
  const double anchor_reach_squared = anchor_reach > 0.0 ? anchor_reach * anchor_reach : -1.0;
  // The wider search that bounds the distance only after a candidate that was no robot point
  // (the next is likely none either): robot points are most rays, and for them it would cost boxes.
  bool wide = false;
  // Whether p_sensor is within the padding of link l; if not, `bound` becomes at most a lower bound
  // of its distance to the link.
  auto search = [&](const Vec3& p_sensor, int l, double& bound) {
    const PlacedLink& link = placed[static_cast<std::size_t>(l)];
    const double centre_squared = (p_sensor - link.centre_sensor).squaredNorm();
    if (centre_squared > link.reach_squared) {
      bound = std::min(bound, std::sqrt(centre_squared) - link.radius);  // every vertex is in the sphere
      return false;
    }
    Vec3 q_link;
    double link_bound = 0.0;
    const int32_t t = link.link->bvh.find_within_or_bound(link.T_link_sensor * p_sensor, padding,
                                                          wide ? padding + kClearBeyond : padding,
                                                          l == hint_link ? hint_triangle : -1, &q_link, link_bound);
    if (t < 0) {
      bound = std::min(bound, link_bound);
      return false;
    }
    hint_link = l;
    hint_triangle = t;
    anchor = link.T_sensor_link * q_link;  // a point of the robot's surface
    return true;
  };
  std::vector<Vec3> above(static_cast<std::size_t>(width), Vec3::Constant(kInf));
  ClearBall clear;
  std::vector<ClearBall> clear_above(static_cast<std::size_t>(width));
  auto is_robot_point = [&](const Vec3& p_sensor, uint64_t mask, int u) {
    if ((p_sensor - anchor).squaredNorm() <= anchor_reach_squared) return above[u] = anchor, true;
    if ((p_sensor - above[u]).squaredNorm() <= anchor_reach_squared) return anchor = above[u], true;
    if (clear.holds(p_sensor, mask)) return clear_above[u] = clear, false;
    if (clear_above[u].holds(p_sensor, mask)) return clear = clear_above[u], false;
    double bound = kInf;  // of the distance to the links of the tile searched so far
    if (hint_link >= 0 && (mask >> (hint_link % 64) & 1) && search(p_sensor, hint_link, bound))
      return above[u] = anchor, true;
    for (uint64_t m = mask; m != 0; m &= m - 1)
      for (int l = std::countr_zero(m); l < np; l += 64)
        if (l != hint_link && search(p_sensor, l, bound)) return above[u] = anchor, true;
    // No link of the tile within the padding, each at least `bound` away.
    const double radius = bound - padding - kAnchorSlack;
    clear = ClearBall{p_sensor, radius > 0.0 ? radius * radius : -1.0, mask};
    clear_above[u] = clear;
    return false;
  };
  auto is_robot = [&](const Vec3& p_sensor, uint64_t mask, int u) {
    wide = !is_robot_point(p_sensor, mask, u);
    return !wide;
  };
  for (int tv = 0; tv < grid.tiles_v; ++tv)
    for (int tu = 0; tu < grid.tiles_u; ++tu) {
      const std::size_t tile = static_cast<std::size_t>(tv) * grid.tiles_u + tu;
      const double near = grid.near[tile], far = grid.far[tile];
      if (!(near <= far)) continue;
      const uint64_t mask = grid.links[tile];
      const int v_end = std::min(height, (tv + 1) * grid.tile), u_end = std::min(width, (tu + 1) * grid.tile);
      for (int v = tv * grid.tile; v < v_end; ++v)
        for (int u = tu * grid.tile; u < u_end; ++u) {
          const std::size_t i = static_cast<std::size_t>(v) * width + u;
          if (label_out[i] == RayLabel::none) continue;
          const double m = in[i];
          if (m < near || m > far) continue;
          if (is_robot(m * rays.ray(u, v), mask, u)) label_out[i] = RayLabel::robot;
        }
    }
}

}  // namespace

SelfFilter::SelfFilter(const Config& config, std::vector<TriangleMesh> link_meshes_link) : config_(config) {
  if (!(std::isfinite(config.padding) && config.padding >= 0.0)) {
    throw std::invalid_argument("self filter: padding must be finite and >= 0, got " + std::to_string(config.padding));
  }
  links_.reserve(link_meshes_link.size());
  for (std::size_t l = 0; l < link_meshes_link.size(); ++l) {
    const TriangleMesh& mesh = link_meshes_link[l];
    std::optional<render::RayCaster> bvh;
    try {
      bvh.emplace(std::vector<TriangleMesh>{mesh});
    } catch (const std::invalid_argument& e) {
      throw std::invalid_argument("self filter: link " + std::to_string(l) + ": " + e.what());
    }
    Link link{std::move(*bvh), Vec3::Zero(), -1.0};
    if (!link.bvh.nodes().empty()) {
      const auto& root = link.bvh.nodes()[0];
      link.centre = 0.5 * (root.lo + root.hi);
      double r2 = 0.0;
      for (Eigen::Index f = 0; f < mesh.faces.rows(); ++f)
        for (int k = 0; k < 3; ++k)
          r2 = std::max(r2, (mesh.vertices.row(mesh.faces(f, k)).transpose() - link.centre).squaredNorm());
      link.radius = std::sqrt(r2);
    }
    links_.push_back(std::move(link));
  }
}

void SelfFilter::apply(const std::vector<Isometry3>& T_base_link, const sensor::SensorModel& model,
                       const Isometry3& T_base_sensor, const sensor::RangeImage& range,
                       const std::optional<Floor>& floor, LabelledRays& out) const {
  if (T_base_link.size() != links_.size()) {
    throw std::invalid_argument("self filter: T_base_link has " + std::to_string(T_base_link.size()) +
                                " poses, the filter has " + std::to_string(links_.size()) + " links");
  }
  std::visit(
      [&](const auto& m) { apply_model(m, config_.padding, links_, T_base_link, T_base_sensor, range, floor, out); },
      model);
}

LabelledRays SelfFilter::apply(const std::vector<Isometry3>& T_base_link, const sensor::SensorModel& model,
                               const Isometry3& T_base_sensor, const sensor::RangeImage& range,
                               const std::optional<Floor>& floor) const {
  LabelledRays out;
  apply(T_base_link, model, T_base_sensor, range, floor, out);
  return out;
}

}  // namespace closerange::filter
