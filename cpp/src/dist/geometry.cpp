#include "dist/geometry.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

namespace closerange::dist::geometry {

Vec3 closest_point_segment(const Vec3& p, const Vec3& a, const Vec3& b) {
  const Vec3 ab = b - a;
  const double len2 = ab.squaredNorm();
  if (len2 <= 0.0) return a;
  const double t = std::clamp((p - a).dot(ab) / len2, 0.0, 1.0);
  return a + t * ab;
}

Vec3 closest_point_triangle(const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c) {
  const Vec3 ab = b - a, ac = c - a;
  const double area2 = ab.cross(ac).squaredNorm();
  const double scale = std::max({ab.squaredNorm(), ac.squaredNorm(), (c - b).squaredNorm()});
  if (!(area2 > 1e-24 * scale * scale)) {
    // Degenerate: the closest of its three edges.
    const std::array<Vec3, 3> q = {closest_point_segment(p, a, b), closest_point_segment(p, b, c),
                                   closest_point_segment(p, c, a)};
    int best = 0;
    for (int k = 1; k < 3; ++k)
      if ((p - q[k]).squaredNorm() < (p - q[best]).squaredNorm()) best = k;
    return q[best];
  }
  // Ericson, Real-Time Collision Detection, §5.1.5 (Voronoi regions of the triangle).
  const Vec3 ap = p - a;
  const double d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0.0 && d2 <= 0.0) return a;
  const Vec3 bp = p - b;
  const double d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0.0 && d4 <= d3) return b;
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0) return a + (d1 / (d1 - d3)) * ab;
  const Vec3 cp = p - c;
  const double d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0.0 && d5 <= d6) return c;
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0) return a + (d2 / (d2 - d6)) * ac;
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0) {
    return b + ((d4 - d3) / ((d4 - d3) + (d5 - d6))) * (c - b);
  }
  const double denom = 1.0 / (va + vb + vc);
  return a + ab * (vb * denom) + ac * (vc * denom);
}

double closest_points_segments(const Vec3& p1, const Vec3& q1, const Vec3& p2, const Vec3& q2, Vec3& c1, Vec3& c2) {
  // Ericson §5.1.9.
  const Vec3 d1 = q1 - p1, d2 = q2 - p2, r = p1 - p2;
  const double a = d1.squaredNorm(), e = d2.squaredNorm(), f = d2.dot(r);
  constexpr double kEps = 1e-30;
  double s = 0.0, t = 0.0;
  if (a <= kEps && e <= kEps) {
    c1 = p1;
    c2 = p2;
    return (c1 - c2).squaredNorm();
  }
  if (a <= kEps) {
    t = std::clamp(f / e, 0.0, 1.0);
  } else {
    const double c = d1.dot(r);
    if (e <= kEps) {
      s = std::clamp(-c / a, 0.0, 1.0);
    } else {
      const double b = d1.dot(d2), denom = a * e - b * b;
      s = denom > 0.0 ? std::clamp((b * f - c * e) / denom, 0.0, 1.0) : 0.0;
      t = (b * s + f) / e;
      if (t < 0.0) {
        t = 0.0;
        s = std::clamp(-c / a, 0.0, 1.0);
      } else if (t > 1.0) {
        t = 1.0;
        s = std::clamp((b - c) / a, 0.0, 1.0);
      }
    }
  }
  c1 = p1 + d1 * s;
  c2 = p2 + d2 * t;
  return (c1 - c2).squaredNorm();
}

bool triangle_overlaps_box(const Vec3& a, const Vec3& b, const Vec3& c, const Vec3& lo, const Vec3& hi) {
  // Akenine-Möller's separating-axis test; touching counts as overlap.
  const Vec3 centre = 0.5 * (lo + hi), h = 0.5 * (hi - lo);
  const std::array<Vec3, 3> v = {a - centre, b - centre, c - centre};
  // Box face normals: the triangle's bounding box against the box.
  for (int k = 0; k < 3; ++k) {
    const double mn = std::min({v[0][k], v[1][k], v[2][k]}), mx = std::max({v[0][k], v[1][k], v[2][k]});
    if (mn > h[k] || mx < -h[k]) return false;
  }
  const std::array<Vec3, 3> e = {v[1] - v[0], v[2] - v[1], v[0] - v[2]};
  auto separated = [&](const Vec3& axis) {
    const double p0 = axis.dot(v[0]), p1 = axis.dot(v[1]), p2 = axis.dot(v[2]);
    const double r = h.dot(axis.cwiseAbs());
    return std::min({p0, p1, p2}) > r || std::max({p0, p1, p2}) < -r;
  };
  // Triangle normal.
  if (separated(e[0].cross(e[1]))) return false;
  // Cross products of the box axes and the triangle edges.
  for (int i = 0; i < 3; ++i) {
    for (const Vec3& edge : e) {
      if (separated(Vec3::Unit(i).cross(edge))) return false;
    }
  }
  return true;
}

double distance_triangle_box(const Vec3& a, const Vec3& b, const Vec3& c, const Vec3& lo, const Vec3& hi,
                             Vec3& on_triangle, Vec3& on_box, double below2) {
  const std::array<Vec3, 3> tri = {a, b, c};
  const std::array<Vec3, 8> corner = {Vec3(lo.x(), lo.y(), lo.z()), Vec3(hi.x(), lo.y(), lo.z()),
                                      Vec3(lo.x(), hi.y(), lo.z()), Vec3(hi.x(), hi.y(), lo.z()),
                                      Vec3(lo.x(), lo.y(), hi.z()), Vec3(hi.x(), lo.y(), hi.z()),
                                      Vec3(lo.x(), hi.y(), hi.z()), Vec3(hi.x(), hi.y(), hi.z())};
  if (triangle_overlaps_box(a, b, c, lo, hi)) {
    // A point of the triangle inside the box: the one closest to the box centre, if inside.
    const Vec3 q = closest_point_triangle(0.5 * (lo + hi), a, b, c);
    on_triangle = q;
    on_box = closest_point_box(q, lo, hi);
    return 0.0;
  }
  // Disjoint convex polytopes: the closest pair lies on a vertex–face or edge–edge feature pair.
  double best = std::numeric_limits<double>::infinity();
  auto consider = [&](const Vec3& pt, const Vec3& pb) {
    const double d2 = (pt - pb).squaredNorm();
    if (d2 < best) {
      best = d2;
      on_triangle = pt;
      on_box = pb;
    }
  };
  // A pair whose bounding boxes lie farther apart than both the best pair so far and `below2` is skipped:
  // it would not be taken (strict <), so the first pair at the minimum is taken as without skipping, whenever
  // the minimum is below `below2`. The factor and the tiny term cover the rounding of either distance.
  auto far = [&](double lower2) { return lower2 > std::min(best, below2) * (1.0 + 1e-9) + 1e-18; };
  const Vec3 tri_lo = a.cwiseMin(b).cwiseMin(c), tri_hi = a.cwiseMax(b).cwiseMax(c);
  for (const Vec3& v : tri) consider(v, closest_point_box(v, lo, hi));
  for (const Vec3& k : corner) {
    if (far(squared_distance_point_box(k, tri_lo, tri_hi))) continue;
    consider(closest_point_triangle(k, a, b, c), k);
  }
  static constexpr std::array<std::array<int, 2>, 12> kBoxEdges = {
      {{0, 1}, {2, 3}, {4, 5}, {6, 7}, {0, 2}, {1, 3}, {4, 6}, {5, 7}, {0, 4}, {1, 5}, {2, 6}, {3, 7}}};
  for (int i = 0; i < 3; ++i) {
    const Vec3& p = tri[i];
    const Vec3& q = tri[(i + 1) % 3];
    const Vec3 edge_lo = p.cwiseMin(q), edge_hi = p.cwiseMax(q);
    for (const auto& be : kBoxEdges) {
      // A box edge's bounding box is the edge itself (axis-aligned: corner be[0] is its low end).
      if (far(squared_distance_box_box(edge_lo, edge_hi, corner[be[0]], corner[be[1]]))) continue;
      Vec3 ct, cb;
      closest_points_segments(p, q, corner[be[0]], corner[be[1]], ct, cb);
      consider(ct, cb);
    }
  }
  return std::sqrt(best);
}

}  // namespace closerange::dist::geometry
