#pragma once
//! Exact distance primitives for the distance stage (private header).
#include <closerange/core/types.hpp>

#include <limits>

namespace closerange::dist::geometry {

//! Closest point to p in the axis-aligned box [lo, hi].
inline Vec3 closest_point_box(const Vec3& p, const Vec3& lo, const Vec3& hi) { return p.cwiseMax(lo).cwiseMin(hi); }

//! Squared distance from p to the box [lo, hi] (0 inside).
inline double squared_distance_point_box(const Vec3& p, const Vec3& lo, const Vec3& hi) {
  return (p - closest_point_box(p, lo, hi)).squaredNorm();
}

//! Squared distance between two boxes (0 when they touch or overlap).
inline double squared_distance_box_box(const Vec3& lo_a, const Vec3& hi_a, const Vec3& lo_b, const Vec3& hi_b) {
  const Vec3 gap = (lo_b - hi_a).cwiseMax(lo_a - hi_b).cwiseMax(0.0);
  return gap.squaredNorm();
}

//! Closest point to p on the segment [a, b].
Vec3 closest_point_segment(const Vec3& p, const Vec3& a, const Vec3& b);

//! Closest point to p on the triangle (a, b, c); degenerate triangles handled as segments.
Vec3 closest_point_triangle(const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c);

//! Closest points between segments [p1, q1] and [p2, q2]; returns the squared distance.
double closest_points_segments(const Vec3& p1, const Vec3& q1, const Vec3& p2, const Vec3& q2, Vec3& c1, Vec3& c2);

//! Whether the triangle touches or overlaps the box [lo, hi] (separating-axis test, 13 axes).
bool triangle_overlaps_box(const Vec3& a, const Vec3& b, const Vec3& c, const Vec3& lo, const Vec3& hi);

//! Exact distance between a triangle and a box, with a closest point on each (equal when they
//! overlap: then both are a point of the triangle inside the box, or the best feature pair).
//! `below2`: a squared distance only results below which matter. The result and its points are the same
//! as without it when the squared distance is below `below2`; else the result is at least `below2`'s root
//! (feature pairs no nearer than it are skipped).
double distance_triangle_box(const Vec3& a, const Vec3& b, const Vec3& c, const Vec3& lo, const Vec3& hi,
                             Vec3& on_triangle, Vec3& on_box, double below2 = std::numeric_limits<double>::infinity());

}  // namespace closerange::dist::geometry
