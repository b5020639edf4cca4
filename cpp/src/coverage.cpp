// Per-frame helpers of sensor placement evaluation (SPEC §3.3 `closerange coverage`).
#include <closerange/coverage.hpp>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <numeric>
#include <stdexcept>

namespace closerange::coverage {

namespace {

//! The lattice position of increasing flat indices without a division per cell: the row (k / nx) and its
//! y and z follow the cells with forward steps, at most one per row of the lattice over a whole pass.
struct RowCursor {
  int64_t nx, ny;
  int64_t row_start = 0, y = 0, z = 0;  //!< of the row holding the last cell: its first index, y, z
  //! Moves to the row of k (≥ the last cell's); then k − row_start is k's x.
  void advance(int64_t k) {
    while (k >= row_start + nx) {
      row_start += nx;
      if (++y == ny) {
        y = 0;
        ++z;
      }
    }
  }
};

//! The squared distance from p to the segment [a, b].
double segment_sq(const Vec3& p, const Vec3& a, const Vec3& b) {
  const Vec3 ab = b - a;
  const double len = ab.squaredNorm();
  const double t = len > 0.0 ? std::clamp((p - a).dot(ab) / len, 0.0, 1.0) : 0.0;
  return (p - a - t * ab).squaredNorm();
}

//! The squared distance from p to the triangle (a, b, c): the closest point by its Voronoi region (Ericson, Real-Time
//! Collision Detection, 5.1.5); a degenerate triangle is its edges.
double triangle_sq(const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c) {
  const Vec3 ab = b - a, ac = c - a, ap = p - a;
  const double d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0.0 && d2 <= 0.0) return ap.squaredNorm();
  const Vec3 bp = p - b;
  const double d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0.0 && d4 <= d3) return bp.squaredNorm();
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0) return segment_sq(p, a, b);
  const Vec3 cp = p - c;
  const double d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0.0 && d5 <= d6) return cp.squaredNorm();
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0) return segment_sq(p, a, c);
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0.0 && d4 - d3 >= 0.0 && d5 - d6 >= 0.0) return segment_sq(p, b, c);
  const double sum = va + vb + vc;
  if (!(sum > 0.0)) return std::min({segment_sq(p, a, b), segment_sq(p, a, c), segment_sq(p, b, c)});
  const double v = vb / sum, w = vc / sum;
  return (ap - v * ab - w * ac).squaredNorm();
}

//! Triangles per leaf of MeshDistance's hierarchy
constexpr int32_t kLeaf = 4;
//! [m] the moving links are searched up to this far beyond the static ones' distance: a cell whose moving distance
//! lies beyond stays exact (the static one) until the links have moved this far
constexpr double kSearchMargin = 0.1;

}  // namespace

MeshDistance::MeshDistance(const TriangleMesh& mesh) {
  const auto nv = static_cast<std::size_t>(mesh.vertices.rows());
  for (std::size_t i = 0; i < nv; ++i) vertices_.push_back(mesh.vertices.row(static_cast<Eigen::Index>(i)).transpose());
  Eigen::AlignedBox3d all;
  for (const Vec3& v : vertices_) all.extend(v);
  if (!vertices_.empty()) centre_ = all.center();
  for (const Vec3& v : vertices_) radius_ = std::max(radius_, (v - centre_).norm());
  const auto nf = static_cast<int32_t>(mesh.faces.rows());
  if (nf == 0) return;
  std::vector<int32_t> order(static_cast<std::size_t>(nf));
  std::iota(order.begin(), order.end(), 0);
  std::vector<Vec3> centroid;
  for (int32_t f = 0; f < nf; ++f) {
    Vec3 sum = Vec3::Zero();
    for (int e = 0; e < 3; ++e) sum += vertices_.at(static_cast<std::size_t>(mesh.faces(f, e)));
    centroid.push_back(sum / 3.0);
  }
  nodes_.emplace_back();
  build(0, 0, nf, order, centroid);
  for (const int32_t f : order) {
    a_.push_back(vertices_[static_cast<std::size_t>(mesh.faces(f, 0))]);
    b_.push_back(vertices_[static_cast<std::size_t>(mesh.faces(f, 1))]);
    c_.push_back(vertices_[static_cast<std::size_t>(mesh.faces(f, 2))]);
  }
  // the boxes, from the leaves up (children come after their parent)
  for (std::size_t n = nodes_.size(); n-- > 0;) {
    Node& node = nodes_[n];
    if (node.count > 0) {
      for (int32_t t = node.first; t < node.first + node.count; ++t) {
        const auto i = static_cast<std::size_t>(t);
        node.box.extend(a_[i]).extend(b_[i]).extend(c_[i]);
      }
    } else {
      node.box = nodes_[static_cast<std::size_t>(node.first)].box;
      node.box.extend(nodes_[static_cast<std::size_t>(node.first) + 1].box);
    }
  }
}

void MeshDistance::build(int32_t at, int32_t begin, int32_t end, std::vector<int32_t>& order,
                         const std::vector<Vec3>& centroid) {
  if (end - begin <= kLeaf) {
    nodes_[static_cast<std::size_t>(at)].first = begin;
    nodes_[static_cast<std::size_t>(at)].count = end - begin;
    return;
  }
  // split at the median centroid along the widest extent of the centroids
  Eigen::AlignedBox3d box;
  for (int32_t i = begin; i < end; ++i)
    box.extend(centroid[static_cast<std::size_t>(order[static_cast<std::size_t>(i)])]);
  Eigen::Index axis = 0;
  box.sizes().maxCoeff(&axis);
  const int32_t mid = begin + (end - begin) / 2;
  std::nth_element(order.begin() + begin, order.begin() + mid, order.begin() + end, [&](int32_t x, int32_t y) {
    return centroid[static_cast<std::size_t>(x)][axis] < centroid[static_cast<std::size_t>(y)][axis];
  });
  const auto children = static_cast<int32_t>(nodes_.size());  // next to each other, after their parent
  nodes_.emplace_back();
  nodes_.emplace_back();
  nodes_[static_cast<std::size_t>(at)].first = children;
  build(children, begin, mid, order, centroid);
  build(children + 1, mid, end, order, centroid);
}

double MeshDistance::below(const Vec3& p, double bound, int32_t* nearest) const {
  if (a_.empty()) return std::numeric_limits<double>::infinity();
  double best = bound * bound;
  int32_t found = -1;
  std::pair<int32_t, double> stack[64];  // nodes with their boxes' squared distance
  int depth = 0;
  stack[depth++] = {0, nodes_[0].box.squaredExteriorDistance(p)};
  while (depth > 0) {
    const auto [at, box_sq] = stack[--depth];
    if (box_sq >= best) continue;
    const Node& node = nodes_[static_cast<std::size_t>(at)];
    if (node.count > 0) {
      for (int32_t t = node.first; t < node.first + node.count; ++t) {
        const auto i = static_cast<std::size_t>(t);
        const double sq = triangle_sq(p, a_[i], b_[i], c_[i]);
        if (sq < best) {
          best = sq;
          found = t;
        }
      }
      continue;
    }
    const auto l = static_cast<std::size_t>(node.first);
    const double left = nodes_[l].box.squaredExteriorDistance(p), right = nodes_[l + 1].box.squaredExteriorDistance(p);
    if (left <= right) {  // the nearer child on top
      if (right < best) stack[depth++] = {node.first + 1, right};
      if (left < best) stack[depth++] = {node.first, left};
    } else {
      if (left < best) stack[depth++] = {node.first, left};
      if (right < best) stack[depth++] = {node.first + 1, right};
    }
  }
  if (found < 0) return bound;
  if (nearest) *nearest = found;
  return std::sqrt(best);
}

double MeshDistance::to_triangle(const Vec3& p, int32_t t) const {
  const auto i = static_cast<std::size_t>(t);
  return std::sqrt(triangle_sq(p, a_[i], b_[i], c_[i]));
}

RobotDistance::RobotDistance(const std::vector<TriangleMesh>& links, const Lattice& lattice, double tolerance,
                             double weight_length)
    : lattice_(lattice), tolerance_(tolerance), weight_length_(weight_length) {
  if (!(tolerance >= 0.0) || !(weight_length > 0.0))
    throw std::invalid_argument("RobotDistance: tolerance must be ≥ 0 and weight_length > 0");
  for (const TriangleMesh& mesh : links) links_.emplace_back(mesh);
  const Box box = lattice.bounds();
  // no cell lies farther than the box's diagonal from a robot within it: a larger δ never passes again
  largest_tolerance_ = tolerance * (weight_length + (box.max - box.min).norm());
}

double RobotDistance::static_distance(const Vec3& p, double bound) const {
  double best = bound;
  for (std::size_t j = 0; j < links_.size(); ++j) {
    if (moving_[j] || links_[j].empty()) continue;
    const Isometry3& T = static_T_[j];
    if ((p - centre_[j]).norm() - links_[j].radius() >= best) continue;
    best = links_[j].below(T.linear().transpose() * (p - T.translation()), best);
  }
  return best;
}

double RobotDistance::moving_distance(const Vec3& p, double bound, const std::vector<Isometry3>& T,
                                      std::pair<int32_t, int32_t>& nearest) const {
  double best = bound;
  for (std::size_t j = 0; j < links_.size(); ++j) {
    if (!moving_[j] || links_[j].empty()) continue;
    if ((p - centre_[j]).norm() - links_[j].radius() >= best) continue;
    int32_t t = -1;
    best = links_[j].below(T[j].linear().transpose() * (p - T[j].translation()), best, &t);
    if (t >= 0) nearest = {static_cast<int32_t>(j), t};
  }
  return best;
}

std::vector<double> RobotDistance::distances(const std::vector<Isometry3>& T, std::span<const int64_t> cells) {
  if (T.size() != links_.size()) throw std::invalid_argument("RobotDistance: one pose per link");
  const std::size_t size = lattice_.size();
  if (first_.empty()) {
    first_ = T;
    static_T_ = T;
    moving_.assign(links_.size(), 0);
    static_d_.assign(size, std::numeric_limits<double>::quiet_NaN());
    moving_d_.assign(size, 0.0);
    generation_.assign(size, -1);
    nearest_.assign(size, {-1, -1});
  }
  bool started = false;  // a link moved for the first time: the static links' distances no longer hold
  for (std::size_t j = 0; j < links_.size(); ++j) {
    if (!moving_[j] && T[j].matrix() != first_[j].matrix()) {
      moving_[j] = 1;
      started = true;
    }
  }
  if (started) {
    std::fill(static_d_.begin(), static_d_.end(), std::numeric_limits<double>::quiet_NaN());
    std::fill(generation_.begin(), generation_.end(), -1);
    std::fill(nearest_.begin(), nearest_.end(), std::pair<int32_t, int32_t>{-1, -1});
    generations_.clear();
  }
  bool any_moving = false;
  for (const uint8_t m : moving_) any_moving = any_moving || m != 0;
  // each link's bounding sphere centre in B at this frame, once per frame instead of once per cell and link (the same
  // product: the same doubles)
  centre_.resize(links_.size());
  for (std::size_t j = 0; j < links_.size(); ++j) centre_[j] = (moving_[j] ? T[j] : static_T_[j]) * links_[j].centre();
  for (Generation& g : generations_) {
    if (!g.live) continue;
    g.moved = 0.0;  // the largest vertex displacement: it bounds every surface point's (displacement is affine)
    g.link_moved.assign(links_.size(), 0.0);
    for (std::size_t j = 0; j < links_.size(); ++j) {
      if (!moving_[j]) continue;
      const Eigen::Matrix3d dR = T[j].linear() - g.T[j].linear();
      const Vec3 dt = T[j].translation() - g.T[j].translation();
      // the largest squared displacement, then one square root: sqrt is correctly rounded and monotonic, so this is
      // the largest of the vertices' norms to the bit
      double largest_sq = 0.0;
      for (const Vec3& v : links_[j].vertices()) largest_sq = std::max(largest_sq, (dR * v + dt).squaredNorm());
      g.link_moved[j] = std::sqrt(largest_sq);
      g.moved = std::max(g.moved, g.link_moved[j]);
    }
    g.live = g.moved <= largest_tolerance_;
  }
  int32_t current = -1;
  auto current_generation = [&]() {
    if (current < 0) {
      if (!generations_.empty() && generations_.back().live && generations_.back().moved == 0.0) {
        current = static_cast<int32_t>(generations_.size()) - 1;
      } else {
        generations_.push_back(Generation{T, 0.0, std::vector<double>(links_.size(), 0.0), true});
        current = static_cast<int32_t>(generations_.size()) - 1;
      }
    }
    return current;
  };
  const Vec3i dims = lattice_.dims();
  const int64_t nx = dims.x(), ny = dims.y();
  std::vector<double> out(cells.size());
  // d is 1-Lipschitz: the last cell searched exactly bounds this one's by its own plus the step between them, a tight
  // bound that lets the searches skip most of the triangles
  const double inf = std::numeric_limits<double>::infinity();
  Vec3 last_static_p = Vec3::Zero(), last_moving_p = Vec3::Zero();
  double last_static = inf, last_moving = inf;
  RowCursor row{nx, ny};  // increasing cells (C(t)'s members) find their row without a division
  int64_t previous = -1;
  for (std::size_t c = 0; c < cells.size(); ++c) {
    const int64_t k = cells[c];
    if (k < 0 || k >= static_cast<int64_t>(size))
      throw std::invalid_argument("RobotDistance: a cell outside the lattice");
    const auto at = static_cast<std::size_t>(k);
    if (k < previous) row = RowCursor{nx, ny};  // back to the lattice's start: any order is allowed
    previous = k;
    row.advance(k);
    const Vec3 p =
        lattice_.centre(Vec3i(static_cast<int>(k - row.row_start), static_cast<int>(row.y), static_cast<int>(row.z)) +
                        lattice_.min_cell());
    if (std::isnan(static_d_[at])) {
      static_d_[at] = static_distance(p, last_static + (p - last_static_p).norm());
      ++static_searches;
    }
    const double ds = static_d_[at];
    last_static = ds;  // exact, searched now or before
    last_static_p = p;
    if (!any_moving) {
      out[c] = ds;
      continue;
    }
    // the search's bound, tightened below; the Lipschitz term only once a search is sure (a square root per cell)
    double bound = ds + kSearchMargin;
    const int32_t g = generation_[at];
    if (g >= 0 && generations_[static_cast<std::size_t>(g)].live) {
      const double moved = generations_[static_cast<std::size_t>(g)].moved, a = moving_d_[at];
      if (a - moved >= ds) {  // the moving links are surely no nearer than the static ones: d is exact
        out[c] = ds;
        continue;
      }
      const double d = std::min(ds, a);
      if (moved <= tolerance_ * (weight_length_ + d)) {
        out[c] = d;
        continue;
      }
      if (nearest_[at].first >= 0 && a < ds + kSearchMargin) {
        // per link: the nearest one (a's) moved by its own δ, and another is no nearer now than a less its own δ nor
        // than its bounding sphere: the moving distance lies in [low, a + δ_nearest]
        const Generation& gen = generations_[static_cast<std::size_t>(g)];
        double low = a;
        for (std::size_t j = 0; j < links_.size(); ++j) {
          if (!moving_[j] || links_[j].empty() || a - gen.link_moved[j] >= low) continue;
          const double sphere = (p - centre_[j]).norm() - links_[j].radius();
          low = std::min(low, std::max(a - gen.link_moved[j], sphere));
        }
        const double error = std::max(a - low, gen.link_moved[static_cast<std::size_t>(nearest_[at].first)]);
        if (error <= tolerance_ * (weight_length_ + d)) {
          out[c] = d;
          continue;
        }
      }
      if (a < ds + kSearchMargin) bound = std::min(bound, a + moved);  // a exact then: now within `moved` of it
    }
    auto& nearest = nearest_[at];
    if (nearest.first >= 0) {  // the triangle nearest at the last search: its distance now bounds d, mostly is d
      const Isometry3& Tl = T[static_cast<std::size_t>(nearest.first)];
      const double to = links_[static_cast<std::size_t>(nearest.first)].to_triangle(
          Tl.linear().transpose() * (p - Tl.translation()), nearest.second);
      if (g >= 0 && generations_[static_cast<std::size_t>(g)].live && moving_d_[at] < ds + kSearchMargin) {
        // the moving links' distance now lies in [a − moved, to]: when that is narrow, `to` stands for it
        const double low = moving_d_[at] - generations_[static_cast<std::size_t>(g)].moved;
        const double d = std::min(ds, to);
        if (to - low <= tolerance_ * (weight_length_ + d)) {
          out[c] = d;
          continue;
        }
      }
      bound = std::min(bound, std::nextafter(to, inf));  // not below it: a search finds that triangle again
    }
    bound = std::min(bound, last_moving + (p - last_moving_p).norm());
    nearest = {-1, -1};  // found anew (a search bounded by that triangle finds it again), or none
    const double a = moving_distance(p, bound, T, nearest);
    ++moving_searches;
    moving_d_[at] = a;
    generation_[at] = current_generation();
    out[c] = std::min(ds, a);
    if (a < ds + kSearchMargin) {  // exact (else only a lower bound)
      last_moving = a;
      last_moving_p = p;
    }
  }
  return out;
}

std::vector<int64_t> members(const VoxelMask& mask) {
  const std::size_t size = mask.size();
  const uint8_t* data = mask.data();
  std::size_t count = 0;
  for (std::size_t k = 0; k < size; ++k) count += data[k] != 0 ? 1 : 0;
  // branch-free: every cell writes its index, only set ones advance (one spare slot for the last write)
  std::vector<int64_t> out(count + 1);
  std::size_t n = 0;
  for (std::size_t k = 0; k < size && n < count; ++k) {
    out[n] = static_cast<int64_t>(k);
    n += data[k] != 0 ? 1 : 0;
  }
  out.resize(count);
  return out;
}

Components components(std::span<const int64_t> cells, int64_t nx, int64_t ny, int64_t nz) {
  if (nx <= 0 || ny <= 0 || nz <= 0) throw std::invalid_argument("components: the lattice's dims must be positive");
  const std::size_t n = cells.size();
  const int64_t layer = nx * ny;
  for (std::size_t i = 0; i < n; ++i) {
    if (cells[i] < 0 || cells[i] >= layer * nz || (i > 0 && cells[i] <= cells[i - 1]))
      throw std::invalid_argument("components: cells must be strictly increasing lattice indices");
  }
  // Union-find over runs of cells along x (consecutive indices within one row of the lattice), far fewer than the
  // cells; every root is the first (smallest) run of its set, so the first cell of its component.
  struct Run {
    int64_t row_start, x0, x1;  //!< its row's first index, its first and last x
    std::size_t begin, end;     //!< its cells, [begin, end) of `cells`
  };
  std::vector<Run> runs;
  RowCursor at{nx, ny};
  for (std::size_t i = 0; i < n;) {
    const int64_t k = cells[i];
    at.advance(k);
    // the run: the cells that follow k one by one within its row (a test of each against the last and the row's end)
    const int64_t row_end = at.row_start + nx;
    std::size_t j = i + 1;
    while (j < n && cells[j] == cells[j - 1] + 1 && cells[j] < row_end) ++j;
    runs.push_back({at.row_start, k - at.row_start, cells[j - 1] - at.row_start, i, j});
    i = j;
  }
  const std::size_t m = runs.size();
  std::vector<std::size_t> parent(m);
  auto find = [&parent](std::size_t a) {
    while (parent[a] != a) {
      parent[a] = parent[parent[a]];
      a = parent[a];
    }
    return a;
  };
  auto unite = [&](std::size_t a, std::size_t b) {
    a = find(a);
    b = find(b);
    if (a < b) parent[b] = a;
    if (b < a) parent[a] = b;
  };
  // The runs of the −y and −z neighbour rows come in increasing order too: one forward cursor each, joined with
  // every run there whose x range overlaps (face neighbours: the same x).
  std::size_t below_y = 0, below_z = 0;
  auto join = [&](std::size_t r, std::size_t& cursor, int64_t row) {
    const Run& run = runs[r];
    while (cursor < r && (runs[cursor].row_start < row || (runs[cursor].row_start == row && runs[cursor].x1 < run.x0)))
      ++cursor;
    for (std::size_t q = cursor; q < r && runs[q].row_start == row && runs[q].x0 <= run.x1; ++q) unite(r, q);
  };
  for (std::size_t r = 0; r < m; ++r) {
    parent[r] = r;
    const int64_t row_start = runs[r].row_start;
    if ((row_start / nx) % ny > 0) join(r, below_y, row_start - nx);
    if (row_start >= layer) join(r, below_z, row_start - layer);
  }
  Components out;
  out.label.resize(n);
  std::vector<int32_t> run_label(m);
  for (std::size_t r = 0; r < m; ++r) {
    const std::size_t root = find(r);
    if (root == r) {
      run_label[r] = static_cast<int32_t>(out.size.size());
      out.size.push_back(0);
    } else {
      run_label[r] = run_label[root];  // root < r: numbered already
    }
    out.size[static_cast<std::size_t>(run_label[r])] += static_cast<int64_t>(runs[r].end - runs[r].begin);
    std::fill(out.label.begin() + static_cast<std::ptrdiff_t>(runs[r].begin),
              out.label.begin() + static_cast<std::ptrdiff_t>(runs[r].end), run_label[r]);
  }
  return out;
}

std::vector<Spot> largest(const Components& c, std::span<const int64_t> cells, int64_t nx, int64_t ny,
                          const std::array<int64_t, 3>& min_cell, double resolution, std::size_t count) {
  if (c.label.size() != cells.size()) throw std::invalid_argument("largest: one label per cell");
  std::vector<int32_t> order(c.size.size());
  std::iota(order.begin(), order.end(), 0);
  count = std::min(count, order.size());
  std::partial_sort(order.begin(), order.begin() + static_cast<std::ptrdiff_t>(count), order.end(),
                    [&c](int32_t a, int32_t b) {
                      const int64_t sa = c.size[static_cast<std::size_t>(a)], sb = c.size[static_cast<std::size_t>(b)];
                      return sa != sb ? sa > sb : a < b;
                    });
  std::vector<Spot> out(count);
  std::vector<int32_t> slot(c.size.size(), -1);  // label -> its place in out
  for (std::size_t s = 0; s < count; ++s) {
    out[s].label = order[s];
    out[s].size = c.size[static_cast<std::size_t>(order[s])];
    slot[static_cast<std::size_t>(order[s])] = static_cast<int32_t>(s);
  }
  RowCursor at{nx, ny};
  for (std::size_t i = 0; i < cells.size(); ++i) {
    const int32_t s = slot[static_cast<std::size_t>(c.label[i])];
    if (s < 0) continue;
    const int64_t k = cells[i];
    at.advance(k);  // only for the cells summed: a forward jump costs a step per row passed, at most the lattice's rows
    // the cells that follow k one by one within its row and its component: y and z the same, x one more each
    const int64_t row_end = at.row_start + nx;
    std::size_t j = i + 1;
    while (j < cells.size() && cells[j] == cells[j - 1] + 1 && cells[j] < row_end && c.label[j] == c.label[i]) ++j;
    const double y = (static_cast<double>(at.y + min_cell[1]) + 0.5) * resolution;
    const double z = (static_cast<double>(at.z + min_cell[2]) + 0.5) * resolution;
    std::array<double, 3>& sum = out[static_cast<std::size_t>(s)].centroid;
    for (int64_t x = k - at.row_start + min_cell[0], end = x + static_cast<int64_t>(j - i); x < end; ++x) {
      sum[0] += (static_cast<double>(x) + 0.5) * resolution;  // added one by one in index order, as before
      sum[1] += y;
      sum[2] += z;
    }
    i = j - 1;
  }
  for (Spot& spot : out)
    for (double& v : spot.centroid) v /= static_cast<double>(spot.size);
  return out;
}

double pairwise_sum(std::span<const double> a) {
  // numpy's pairwise_sum (loops_utils.h), the order of its additions kept exactly
  const std::size_t n = a.size();
  if (n < 8) {
    double res = 0.0;
    for (const double v : a) res += v;
    return res;
  }
  if (n <= 128) {
    double r[8];
    for (std::size_t j = 0; j < 8; ++j) r[j] = a[j];
    std::size_t i = 8;
    for (; i < n - (n % 8); i += 8)
      for (std::size_t j = 0; j < 8; ++j) r[j] += a[i + j];
    double res = ((r[0] + r[1]) + (r[2] + r[3])) + ((r[4] + r[5]) + (r[6] + r[7]));
    for (; i < n; ++i) res += a[i];
    return res;
  }
  std::size_t half = n / 2;
  half -= half % 8;
  return pairwise_sum(a.first(half)) + pairwise_sum(a.subspan(half));
}

}  // namespace closerange::coverage
