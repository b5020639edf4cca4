#pragma once
//! Triangle meshes of simple solids for the render and filter tests.
#include <closerange/core/types.hpp>

#include <cmath>
#include <numbers>
#include <random>

namespace closerange::test {

//! Axis-aligned box [lo, hi], 12 triangles.
inline TriangleMesh box_mesh(const Vec3& lo, const Vec3& hi) {
  TriangleMesh mesh;
  mesh.vertices.resize(8, 3);
  for (int i = 0; i < 8; ++i)
    mesh.vertices.row(i) << (i & 1 ? hi.x() : lo.x()), (i & 2 ? hi.y() : lo.y()), (i & 4 ? hi.z() : lo.z());
  mesh.faces.resize(12, 3);
  mesh.faces << 0, 2, 1, 1, 2, 3, 4, 5, 6, 5, 7, 6, 0, 1, 4, 1, 5, 4, 2, 6, 3, 3, 6, 7, 0, 4, 2, 2, 4, 6, 1, 3, 5, 3, 7,
      5;
  return mesh;
}

//! Quad z = z0 over [-half, half]², 2 triangles.
inline TriangleMesh plane_mesh(double z0, double half) {
  TriangleMesh mesh;
  mesh.vertices.resize(4, 3);
  mesh.vertices << -half, -half, z0, half, -half, z0, half, half, z0, -half, half, z0;
  mesh.faces.resize(2, 3);
  mesh.faces << 0, 1, 2, 0, 2, 3;
  return mesh;
}

//! Cylinder about the z axis through `centre`, `segments` sides, z in [z0, z1], with caps.
inline TriangleMesh cylinder_mesh(const Vec3& centre, double radius, double z0, double z1, int segments) {
  TriangleMesh mesh;
  mesh.vertices.resize(2 * segments + 2, 3);
  for (int k = 0; k < segments; ++k) {
    const double a = 2.0 * std::numbers::pi * k / segments;
    const double x = centre.x() + radius * std::cos(a), y = centre.y() + radius * std::sin(a);
    mesh.vertices.row(2 * k) << x, y, z0;
    mesh.vertices.row(2 * k + 1) << x, y, z1;
  }
  mesh.vertices.row(2 * segments) << centre.x(), centre.y(), z0;
  mesh.vertices.row(2 * segments + 1) << centre.x(), centre.y(), z1;
  mesh.faces.resize(4 * segments, 3);
  for (int k = 0; k < segments; ++k) {
    const int a = 2 * k, b = 2 * ((k + 1) % segments);
    mesh.faces.row(4 * k) << a, b, a + 1;
    mesh.faces.row(4 * k + 1) << b, b + 1, a + 1;
    mesh.faces.row(4 * k + 2) << 2 * segments, b, a;
    mesh.faces.row(4 * k + 3) << 2 * segments + 1, a + 1, b + 1;
  }
  return mesh;
}

//! UV sphere, `rings` × `segments` quads split into triangles.
inline TriangleMesh sphere_mesh(const Vec3& centre, double radius, int rings, int segments) {
  TriangleMesh mesh;
  mesh.vertices.resize((rings + 1) * segments, 3);
  for (int r = 0; r <= rings; ++r)
    for (int s = 0; s < segments; ++s) {
      const double th = std::numbers::pi * r / rings, ph = 2.0 * std::numbers::pi * s / segments;
      mesh.vertices.row(r * segments + s) =
          (centre + radius * Vec3(std::sin(th) * std::cos(ph), std::sin(th) * std::sin(ph), std::cos(th))).transpose();
    }
  mesh.faces.resize(2 * rings * segments, 3);
  int f = 0;
  for (int r = 0; r < rings; ++r)
    for (int s = 0; s < segments; ++s) {
      const int a = r * segments + s, b = r * segments + (s + 1) % segments;
      const int c = a + segments, d = b + segments;
      mesh.faces.row(f++) << a, b, c;
      mesh.faces.row(f++) << b, d, c;
    }
  return mesh;
}

//! `count` random triangles with vertices in the box [lo, hi] (seeded).
inline TriangleMesh random_triangles(int count, const Vec3& lo, const Vec3& hi, double size, std::mt19937& rng) {
  std::uniform_real_distribution<double> unit(0.0, 1.0), offset(-size, size);
  TriangleMesh mesh;
  mesh.vertices.resize(3 * count, 3);
  mesh.faces.resize(count, 3);
  for (int t = 0; t < count; ++t) {
    const Vec3 c(lo.x() + unit(rng) * (hi.x() - lo.x()), lo.y() + unit(rng) * (hi.y() - lo.y()),
                 lo.z() + unit(rng) * (hi.z() - lo.z()));
    for (int k = 0; k < 3; ++k)
      mesh.vertices.row(3 * t + k) = (c + Vec3(offset(rng), offset(rng), offset(rng))).transpose();
    mesh.faces.row(t) << 3 * t, 3 * t + 1, 3 * t + 2;
  }
  return mesh;
}

}  // namespace closerange::test
