// coverage::MeshDistance and coverage::RobotDistance (closerange coverage's robot distances) against brute-force
// distances to every triangle, found by sampling each triangle densely and refining (an independent method).
#include <gtest/gtest.h>
#include <closerange/coverage.hpp>

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <vector>

namespace closerange {
namespace {

//! The distance from p to triangle (a, b, c) by minimising over a fine barycentric grid, then around the best point
//! on ever finer grids: within 1e-9 m of the exact distance for the triangles here (≤ 1 m).
double sampled_triangle(const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c) {
  double best = std::numeric_limits<double>::infinity(), bu = 0.0, bv = 0.0, step = 1.0 / 64;
  auto at = [&](double u, double v) { return (a + u * (b - a) + v * (c - a) - p).norm(); };
  for (int i = 0; i <= 64; ++i)
    for (int j = 0; i + j <= 64; ++j)
      if (at(i * step, j * step) < best) best = at(bu = i * step, bv = j * step);
  for (int round = 0; round < 40; ++round) {
    const double cu = bu, cv = bv;
    for (int i = -4; i <= 4; ++i)
      for (int j = -4; j <= 4; ++j) {
        const double u = std::max(0.0, cu + i * step / 4), v = std::max(0.0, cv + j * step / 4);
        if (u + v > 1.0) continue;
        const double d = at(u, v);
        if (d < best) {
          best = d;
          bu = u;
          bv = v;
        }
      }
    step /= 2;
  }
  return best;
}

double brute(const Vec3& p, const TriangleMesh& mesh) {
  double best = std::numeric_limits<double>::infinity();
  for (Eigen::Index f = 0; f < mesh.faces.rows(); ++f) {
    const Vec3 a = mesh.vertices.row(mesh.faces(f, 0)).transpose(), b = mesh.vertices.row(mesh.faces(f, 1)).transpose(),
               c = mesh.vertices.row(mesh.faces(f, 2)).transpose();
    best = std::min(best, sampled_triangle(p, a, b, c));
  }
  return best;
}

TriangleMesh random_mesh(std::mt19937& rng, int triangles) {
  std::uniform_real_distribution<double> u(-0.3, 0.3);
  TriangleMesh mesh;
  mesh.vertices.resize(3 * triangles, 3);
  mesh.faces.resize(triangles, 3);
  for (int t = 0; t < triangles; ++t) {
    const Vec3 centre(u(rng), u(rng), u(rng));
    for (int k = 0; k < 3; ++k) {
      mesh.vertices.row(3 * t + k) = (centre + 0.3 * Vec3(u(rng), u(rng), u(rng))).transpose();
      mesh.faces(t, k) = 3 * t + k;
    }
  }
  mesh.vertices.row(2) = mesh.vertices.row(1);  // one degenerate triangle (two corners equal)
  return mesh;
}

TEST(CoverageDistance, MeshDistanceIsTheNearestTriangle) {
  std::mt19937 rng(7);
  const TriangleMesh mesh = random_mesh(rng, 30);
  const coverage::MeshDistance index(mesh);
  std::uniform_real_distribution<double> u(-0.8, 0.8);
  for (int i = 0; i < 60; ++i) {
    const Vec3 p(u(rng), u(rng), u(rng));
    const double want = brute(p, mesh);
    int32_t nearest = -1;
    EXPECT_NEAR(index.below(p, std::numeric_limits<double>::infinity(), &nearest), want, 1e-9);
    ASSERT_GE(nearest, 0);
    EXPECT_NEAR(index.to_triangle(p, nearest), want, 1e-9);
    EXPECT_EQ(index.below(p, 0.5 * want), 0.5 * want);  // nothing below the bound: the bound
  }
  EXPECT_TRUE(std::isinf(coverage::MeshDistance(TriangleMesh{}).below(Vec3::Zero(), 1.0)));
}

TEST(CoverageDistance, RobotDistanceIsExactOrWithinItsTolerance) {
  // A static link and a moving one turning about z and sliding: with tolerance 0 every distance is exact, with 0.01
  // within 0.01 · (0.5 m + d) of it, and some are reused (fewer searches).
  std::mt19937 rng(11);
  const std::vector<TriangleMesh> links{random_mesh(rng, 12), random_mesh(rng, 12)};
  const Lattice lattice(0.1, Box{Vec3(-1.0, -1.0, -0.5), Vec3(1.0, 1.0, 0.5)});
  coverage::RobotDistance exact(links, lattice, 0.0, 0.5), loose(links, lattice, 0.01, 0.5);
  std::vector<int64_t> cells;
  for (int64_t k = 0; k < static_cast<int64_t>(lattice.size()); k += 7) cells.push_back(k);
  const Vec3i dims = lattice.dims();
  for (int frame = 0; frame < 12; ++frame) {
    std::vector<Isometry3> T(2, Isometry3::Identity());
    T[1].rotate(Eigen::AngleAxisd(0.004 * frame * frame, Vec3::UnitZ()));
    T[1].pretranslate(Vec3(0.5 + 0.003 * frame, 0.0, 0.0));
    const std::vector<double> a = exact.distances(T, cells), b = loose.distances(T, cells);
    for (std::size_t c = 0; c < cells.size(); c += 11) {
      const int64_t k = cells[c];
      const Vec3 p = lattice.centre(Vec3i(static_cast<int>(k % dims.x()), static_cast<int>((k / dims.x()) % dims.y()),
                                          static_cast<int>(k / (dims.x() * dims.y()))) +
                                    lattice.min_cell());
      const double want =
          std::min(brute(p, links[0]), brute(T[1].linear().transpose() * (p - T[1].translation()), links[1]));
      EXPECT_NEAR(a[c], want, 1e-9) << "frame " << frame;
    }
    for (std::size_t c = 0; c < cells.size(); ++c) EXPECT_LE(std::abs(b[c] - a[c]), 0.01 * (0.5 + b[c]) + 1e-12);
  }
  EXPECT_LT(loose.moving_searches, exact.moving_searches);
  // once per cell at the first frame (both links had not moved yet) and once after the second link's first move
  EXPECT_EQ(loose.static_searches, exact.static_searches);
  EXPECT_EQ(exact.static_searches, 2 * static_cast<int64_t>(cells.size()));
  EXPECT_THROW(exact.distances({Isometry3::Identity()}, cells), std::invalid_argument);
  EXPECT_THROW(exact.distances(std::vector<Isometry3>(2, Isometry3::Identity()), std::vector<int64_t>{-1}),
               std::invalid_argument);
}

}  // namespace
}  // namespace closerange
