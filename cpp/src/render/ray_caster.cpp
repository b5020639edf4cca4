#include <closerange/render/render.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

namespace closerange::render {
namespace {

constexpr int kBins = 12;
constexpr int kLeafSize = 4;
constexpr int kStackSize = 128;

struct BuildTriangle {
  Vec3 lo, hi, centroid;
};

double box_area(const Vec3& lo, const Vec3& hi) {
  const Vec3 d = (hi - lo).cwiseMax(0.0);
  return 2.0 * (d.x() * d.y() + d.y() * d.z() + d.z() * d.x());
}

struct Builder {
  const std::vector<BuildTriangle>& tris;
  std::vector<int32_t>& order;
  std::vector<RayCaster::Node>& nodes;

  void build(int32_t node_index, int32_t begin, int32_t end, int depth) {
    Vec3 lo = Vec3::Constant(std::numeric_limits<double>::infinity()), hi = -lo;
    Vec3 clo = lo, chi = hi;
    for (int32_t i = begin; i < end; ++i) {
      const auto& t = tris[order[i]];
      lo = lo.cwiseMin(t.lo);
      hi = hi.cwiseMax(t.hi);
      clo = clo.cwiseMin(t.centroid);
      chi = chi.cwiseMax(t.centroid);
    }
    nodes[node_index].lo = lo;
    nodes[node_index].hi = hi;
    const int32_t n = end - begin;
    auto make_leaf = [&] {
      nodes[node_index].first = begin;
      nodes[node_index].count = n;
    };
    if (n <= kLeafSize || depth >= kStackSize - 8) return make_leaf();
    int axis = 0;
    (chi - clo).maxCoeff(&axis);
    const double extent = chi[axis] - clo[axis];
    if (!(extent > 0.0)) return make_leaf();  // all centroids coincide

    // Binned SAH along the axis of largest centroid extent.
    std::array<int, kBins> count{};
    std::array<Vec3, kBins> blo, bhi;
    blo.fill(Vec3::Constant(std::numeric_limits<double>::infinity()));
    bhi.fill(Vec3::Constant(-std::numeric_limits<double>::infinity()));
    auto bin_of = [&](const BuildTriangle& t) {
      const int b = static_cast<int>(kBins * (t.centroid[axis] - clo[axis]) / extent);
      return std::clamp(b, 0, kBins - 1);
    };
    for (int32_t i = begin; i < end; ++i) {
      const auto& t = tris[order[i]];
      const int b = bin_of(t);
      ++count[b];
      blo[b] = blo[b].cwiseMin(t.lo);
      bhi[b] = bhi[b].cwiseMax(t.hi);
    }
    std::array<double, kBins - 1> left_cost{};
    {
      Vec3 l = blo[0], h = bhi[0];
      int c = 0;
      for (int b = 0; b < kBins - 1; ++b) {
        l = l.cwiseMin(blo[b]);
        h = h.cwiseMax(bhi[b]);
        c += count[b];
        left_cost[b] = c == 0 ? 0.0 : c * box_area(l, h);
      }
    }
    double best_cost = std::numeric_limits<double>::infinity();
    int best_split = -1;
    {
      Vec3 l = blo[kBins - 1], h = bhi[kBins - 1];
      int c = 0;
      for (int b = kBins - 1; b > 0; --b) {
        l = l.cwiseMin(blo[b]);
        h = h.cwiseMax(bhi[b]);
        c += count[b];
        const double cost = left_cost[b - 1] + (c == 0 ? 0.0 : c * box_area(l, h));
        if (c > 0 && c < n && cost < best_cost) {
          best_cost = cost;
          best_split = b;
        }
      }
    }
    int32_t mid;
    if (best_split < 0) {
      mid = begin + n / 2;
      std::nth_element(order.begin() + begin, order.begin() + mid, order.begin() + end,
                       [&](int32_t a, int32_t b) { return tris[a].centroid[axis] < tris[b].centroid[axis]; });
    } else {
      mid = static_cast<int32_t>(std::partition(order.begin() + begin, order.begin() + end,
                                                [&](int32_t i) { return bin_of(tris[i]) < best_split; }) -
                                 order.begin());
    }
    const auto left = static_cast<int32_t>(nodes.size());
    nodes.emplace_back();
    nodes.emplace_back();
    nodes[node_index].first = left;
    nodes[node_index].count = 0;
    build(left, begin, mid, depth + 1);
    build(left + 1, mid, end, depth + 1);
  }
};

//! Entry distance of a ray into a box, or +inf when it misses within [0, t_max].
inline double box_entry(const RayCaster::Node& node, const Vec3& origin, const Vec3& inverse, double t_max) {
  const Vec3 t0 = (node.lo - origin).cwiseProduct(inverse);
  const Vec3 t1 = (node.hi - origin).cwiseProduct(inverse);
  const double t_near = std::max(0.0, t0.cwiseMin(t1).maxCoeff());
  const double t_far = std::min(t_max, t0.cwiseMax(t1).minCoeff());
  return t_near <= t_far ? t_near : std::numeric_limits<double>::infinity();
}

inline double box_distance_squared(const RayCaster::Node& node, const Vec3& p) {
  const Vec3 d = (node.lo - p).cwiseMax(p - node.hi).cwiseMax(0.0);
  return d.squaredNorm();
}

}  // namespace

RayCaster::RayCaster(const std::vector<TriangleMesh>& meshes) {
  std::vector<BuildTriangle> tris;
  std::vector<Vec3> v0, e1, e2;
  std::vector<int32_t> mesh_of, face_of;
  for (std::size_t m = 0; m < meshes.size(); ++m) {
    const auto& mesh = meshes[m];
    const auto nv = static_cast<int32_t>(mesh.vertices.rows());
    for (Eigen::Index f = 0; f < mesh.faces.rows(); ++f) {
      std::array<Vec3, 3> p;
      for (int k = 0; k < 3; ++k) {
        const int32_t i = mesh.faces(f, k);
        if (i < 0 || i >= nv) {
          throw std::invalid_argument("mesh " + std::to_string(m) + ": face " + std::to_string(f) +
                                      " refers to vertex " + std::to_string(i) + " but the mesh has " +
                                      std::to_string(nv) + " vertices");
        }
        p[k] = mesh.vertices.row(i).transpose();
      }
      if (!(p[0].allFinite() && p[1].allFinite() && p[2].allFinite())) {
        throw std::invalid_argument("mesh " + std::to_string(m) + ": face " + std::to_string(f) +
                                    " has a non-finite vertex");
      }
      BuildTriangle t;
      t.lo = p[0].cwiseMin(p[1]).cwiseMin(p[2]);
      t.hi = p[0].cwiseMax(p[1]).cwiseMax(p[2]);
      t.centroid = (p[0] + p[1] + p[2]) / 3.0;
      tris.push_back(t);
      v0.push_back(p[0]);
      e1.push_back(p[1] - p[0]);
      e2.push_back(p[2] - p[0]);
      mesh_of.push_back(static_cast<int32_t>(m));
      face_of.push_back(static_cast<int32_t>(f));
    }
  }
  if (tris.empty()) return;
  std::vector<int32_t> order(tris.size());
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = static_cast<int32_t>(i);
  nodes_.reserve(2 * tris.size() / kLeafSize + 2);
  nodes_.emplace_back();
  Builder{tris, order, nodes_}.build(0, 0, static_cast<int32_t>(tris.size()), 0);
  // Parents of the nodes and leaves of the triangles (find_within's hinted search goes upwards).
  parent_.assign(nodes_.size(), -1);
  leaf_of_.resize(order.size());
  for (std::size_t i = 0; i < nodes_.size(); ++i) {
    const Node& node = nodes_[i];
    if (node.count > 0) {
      for (int32_t t = node.first; t < node.first + node.count; ++t) leaf_of_[t] = static_cast<int32_t>(i);
    } else {
      parent_[node.first] = parent_[node.first + 1] = static_cast<int32_t>(i);
    }
  }
  v0_.resize(order.size());
  e1_.resize(order.size());
  e2_.resize(order.size());
  mesh_of_.resize(order.size());
  face_of_.resize(order.size());
  for (std::size_t i = 0; i < order.size(); ++i) {
    v0_[i] = v0[order[i]];
    e1_[i] = e1[order[i]];
    e2_[i] = e2[order[i]];
    mesh_of_[i] = mesh_of[order[i]];
    face_of_[i] = face_of[order[i]];
  }
}

std::optional<RayCaster::Hit> RayCaster::cast(const Vec3& origin, const Vec3& direction, double max_distance) const {
  if (nodes_.empty() || !(max_distance > 0.0)) return std::nullopt;
  // A zero direction component becomes a tiny one: slabs then give huge finite values, never NaN.
  Vec3 inverse;
  for (int k = 0; k < 3; ++k) {
    const double d = direction[k] == 0.0 ? 1e-300 : direction[k];
    inverse[k] = 1.0 / d;
  }
  double best = max_distance;
  int32_t best_index = -1;
  std::array<int32_t, kStackSize> stack;
  int top = 0;
  if (box_entry(nodes_[0], origin, inverse, best) == std::numeric_limits<double>::infinity()) return std::nullopt;
  stack[top++] = 0;
  while (top > 0) {
    const Node& node = nodes_[stack[--top]];
    if (node.count > 0) {
      for (int32_t i = node.first; i < node.first + node.count; ++i) {
        // Möller–Trumbore.
        const Vec3 pvec = direction.cross(e2_[i]);
        const double det = e1_[i].dot(pvec);
        if (det == 0.0) continue;
        const double inv_det = 1.0 / det;
        const Vec3 tvec = origin - v0_[i];
        const double u = tvec.dot(pvec) * inv_det;
        if (u < 0.0 || u > 1.0) continue;
        const Vec3 qvec = tvec.cross(e1_[i]);
        const double v = direction.dot(qvec) * inv_det;
        if (v < 0.0 || u + v > 1.0) continue;
        const double t = e2_[i].dot(qvec) * inv_det;
        if (t > 0.0 && t <= best) {
          best = t;
          best_index = i;
        }
      }
      continue;
    }
    const int32_t a = node.first, b = node.first + 1;
    const double ta = box_entry(nodes_[a], origin, inverse, best);
    const double tb = box_entry(nodes_[b], origin, inverse, best);
    // Push the farther child first so that the nearer is visited first.
    if (ta <= tb) {
      if (tb != std::numeric_limits<double>::infinity()) stack[top++] = b;
      if (ta != std::numeric_limits<double>::infinity()) stack[top++] = a;
    } else {
      if (ta != std::numeric_limits<double>::infinity()) stack[top++] = a;
      stack[top++] = b;
    }
  }
  if (best_index < 0) return std::nullopt;
  return Hit{best, mesh_of_[best_index], face_of_[best_index]};
}

std::optional<Closest> RayCaster::closest(const Vec3& point, double max_distance) const {
  if (nodes_.empty() || !(max_distance >= 0.0)) return std::nullopt;
  double best = max_distance * max_distance;
  int32_t best_index = -1;
  Vec3 best_point = Vec3::Zero();
  std::array<int32_t, kStackSize> stack;
  int top = 0;
  if (box_distance_squared(nodes_[0], point) > best) return std::nullopt;
  stack[top++] = 0;
  while (top > 0) {
    const Node& node = nodes_[stack[--top]];
    if (box_distance_squared(node, point) > best) continue;
    if (node.count > 0) {
      for (int32_t i = node.first; i < node.first + node.count; ++i) {
        Vec3 q;
        const double d2 = point_triangle_distance_squared(point, v0_[i], v0_[i] + e1_[i], v0_[i] + e2_[i], &q);
        if (d2 <= best) {
          best = d2;
          best_index = i;
          best_point = q;
        }
      }
      continue;
    }
    const int32_t a = node.first, b = node.first + 1;
    const double da = box_distance_squared(nodes_[a], point);
    const double db = box_distance_squared(nodes_[b], point);
    if (da <= db) {
      if (db <= best) stack[top++] = b;
      if (da <= best) stack[top++] = a;
    } else {
      if (da <= best) stack[top++] = a;
      if (db <= best) stack[top++] = b;
    }
  }
  if (best_index < 0) return std::nullopt;
  return Closest{std::sqrt(best), best_point, mesh_of_[best_index], face_of_[best_index]};
}

int32_t RayCaster::find_within(const Vec3& point, double max_distance, int32_t hint, Vec3* closest) const {
  if (nodes_.empty() || !(max_distance >= 0.0)) return -1;
  const double r2 = max_distance * max_distance;
  double best = r2;
  return search(point, r2, best, hint, closest);
}

int32_t RayCaster::find_within_or_bound(const Vec3& point, double max_distance, double bound_up_to, int32_t hint,
                                        Vec3* closest, double& distance_bound) const {
  distance_bound = std::numeric_limits<double>::infinity();
  if (nodes_.empty() || !(max_distance >= 0.0)) return -1;
  const double r2 = max_distance * max_distance;
  double best = std::max(r2, bound_up_to * bound_up_to);
  const int32_t t = search(point, r2, best, hint, closest);
  if (t < 0) distance_bound = std::sqrt(best);
  return t;
}

int32_t RayCaster::search(const Vec3& point, double r2, double& best, int32_t hint, Vec3* closest) const {
  // Boxes farther than `best` (>= r2) are pruned, and `best` shrinks to the nearest triangle's
  // squared distance seen, never below r2: the search stops at the first triangle within r2 and
  // never prunes a box within r2, so it finds one exactly when one exists. With best == r2 it is
  // the plain search; a larger `best` visits more boxes to bound the distance.
  auto distance_squared = [&](int32_t i) {
    return point_triangle_distance_squared(point, v0_[i], v0_[i] + e1_[i], v0_[i] + e2_[i], closest);
  };
  const bool hinted = hint >= 0 && hint < static_cast<int32_t>(v0_.size());
  if (hinted) {
    const double d2 = distance_squared(hint);
    if (d2 <= r2) return hint;
    best = std::min(best, d2);
  }
  // Every triangle under `start` (but the hint), nearest boxes first. A node is pushed with its
  // box's squared distance, compared again when popped (best may have shrunk meanwhile).
  struct Entry {
    int32_t node;
    double d2;
  };
  std::array<Entry, kStackSize> stack;
  auto descend = [&](int32_t start) -> int32_t {
    int top = 0;
    stack[top++] = Entry{start, box_distance_squared(nodes_[start], point)};
    while (top > 0) {
      const Entry e = stack[--top];
      if (e.d2 > best) continue;
      const Node& node = nodes_[e.node];
      if (node.count > 0) {
        for (int32_t i = node.first; i < node.first + node.count; ++i) {
          if (i == hint) continue;
          const double d2 = distance_squared(i);
          if (d2 <= r2) return i;
          best = std::min(best, d2);
        }
        continue;
      }
      const int32_t a = node.first, b = node.first + 1;
      const double da = box_distance_squared(nodes_[a], point);
      const double db = box_distance_squared(nodes_[b], point);
      if (da <= db) {
        if (db <= best) stack[top++] = Entry{b, db};
        if (da <= best) stack[top++] = Entry{a, da};
      } else {
        if (da <= best) stack[top++] = Entry{a, da};
        if (db <= best) stack[top++] = Entry{b, db};
      }
    }
    return -1;
  };
  if (!hinted) return descend(0);
  // From the hint's leaf upwards: the leaf, then at each ancestor the subtree on the other side
  // (the triangles near the hint first); every triangle is visited once, as from the root.
  int32_t from = leaf_of_[hint];
  if (const int32_t t = descend(from); t >= 0) return t;
  for (int32_t node = parent_[from]; node >= 0; from = node, node = parent_[node]) {
    const int32_t first = nodes_[node].first;
    if (const int32_t t = descend(first == from ? first + 1 : first); t >= 0) return t;
  }
  return -1;
}

double point_triangle_distance_squared(const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c, Vec3* closest) {
  // Ericson, Real-Time Collision Detection, ClosestPtPointTriangle: Voronoi regions of the triangle.
  const Vec3 ab = b - a, ac = c - a, ap = p - a;
  Vec3 q;
  const double d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0.0 && d2 <= 0.0) {
    q = a;
  } else {
    const Vec3 bp = p - b;
    const double d3 = ab.dot(bp), d4 = ac.dot(bp);
    if (d3 >= 0.0 && d4 <= d3) {
      q = b;
    } else {
      const double vc = d1 * d4 - d3 * d2;
      if (vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0) {
        q = a + (d1 / (d1 - d3)) * ab;
      } else {
        const Vec3 cp = p - c;
        const double d5 = ab.dot(cp), d6 = ac.dot(cp);
        if (d6 >= 0.0 && d5 <= d6) {
          q = c;
        } else {
          const double vb = d5 * d2 - d1 * d6;
          if (vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0) {
            q = a + (d2 / (d2 - d6)) * ac;
          } else {
            const double va = d3 * d6 - d5 * d4;
            if (va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0) {
              q = b + ((d4 - d3) / ((d4 - d3) + (d5 - d6))) * (c - b);
            } else {
              const double denom = va + vb + vc;
              if (!(std::abs(denom) > 0.0)) {
                // Degenerate (zero-area) triangle: nearest of its three edges.
                Vec3 best_q = a;
                double best_d = (p - a).squaredNorm();
                const std::array<std::pair<Vec3, Vec3>, 3> edges{{{a, b}, {b, c}, {c, a}}};
                for (const auto& [s, e] : edges) {
                  const Vec3 se = e - s;
                  const double len2 = se.squaredNorm();
                  const double t = len2 > 0.0 ? std::clamp((p - s).dot(se) / len2, 0.0, 1.0) : 0.0;
                  const Vec3 cand = s + t * se;
                  const double d = (p - cand).squaredNorm();
                  if (d < best_d) {
                    best_d = d;
                    best_q = cand;
                  }
                }
                q = best_q;
              } else {
                const double v = vb / denom, w = vc / denom;
                q = a + ab * v + ac * w;
              }
            }
          }
        }
      }
    }
  }
  if (closest) *closest = q;
  return (p - q).squaredNorm();
}

}  // namespace closerange::render
