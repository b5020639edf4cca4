#include <gtest/gtest.h>
#include <closerange/dist/min_distance.hpp>

#include "dist/geometry.hpp"

#include <array>
#include <cmath>
#include <limits>
#include <random>
#include <tuple>

namespace closerange::dist {
namespace {

// A sphere as a subdivided octahedron, vertices on the sphere (a triangle soup).
TriangleMesh sphere_mesh(const Vec3& centre, double radius, int subdivisions) {
  std::vector<std::array<Vec3, 3>> tris;
  const Vec3 X = Vec3::UnitX(), Y = Vec3::UnitY(), Z = Vec3::UnitZ();
  for (int sx : {-1, 1})
    for (int sy : {-1, 1})
      for (int sz : {-1, 1}) tris.push_back({sx * X, sy * Y, sz * Z});
  for (int s = 0; s < subdivisions; ++s) {
    std::vector<std::array<Vec3, 3>> next;
    for (const auto& t : tris) {
      const Vec3 a = (t[0] + t[1]).normalized(), b = (t[1] + t[2]).normalized(), c = (t[2] + t[0]).normalized();
      next.push_back({t[0], a, c});
      next.push_back({a, t[1], b});
      next.push_back({c, b, t[2]});
      next.push_back({a, b, c});
    }
    tris = next;
  }
  TriangleMesh mesh;
  mesh.vertices.resize(static_cast<Eigen::Index>(3 * tris.size()), 3);
  mesh.faces.resize(static_cast<Eigen::Index>(tris.size()), 3);
  for (std::size_t f = 0; f < tris.size(); ++f) {
    for (int k = 0; k < 3; ++k) {
      mesh.vertices.row(static_cast<Eigen::Index>(3 * f + k)) = (centre + radius * tris[f][k]).transpose();
      mesh.faces(static_cast<Eigen::Index>(f), k) = static_cast<int32_t>(3 * f + k);
    }
  }
  return mesh;
}

// Dense samples of a triangle on a barycentric grid of n steps: every point of the triangle is
// within (longest edge) / n of a sample.
std::vector<Vec3> dense_samples(const Vec3& a, const Vec3& b, const Vec3& c, int n) {
  std::vector<Vec3> out;
  for (int i = 0; i <= n; ++i)
    for (int j = 0; i + j <= n; ++j) out.push_back(a + (b - a) * (double(i) / n) + (c - a) * (double(j) / n));
  return out;
}

Points3 to_points(const std::vector<Vec3>& v) {
  Points3 p(static_cast<Eigen::Index>(v.size()), 3);
  for (std::size_t i = 0; i < v.size(); ++i) p.row(static_cast<Eigen::Index>(i)) = v[i].transpose();
  return p;
}

TEST(DistanceGeometry, TriangleBoxDistanceAgainstDenseSampling) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  int overlapping = 0;
  for (int trial = 0; trial < 300; ++trial) {
    const Vec3 lo(u(rng), u(rng), u(rng));
    const Vec3 hi = lo + Vec3(0.1 + 0.5 * std::abs(u(rng)), 0.1 + 0.5 * std::abs(u(rng)), 0.1 + 0.5 * std::abs(u(rng)));
    const Vec3 a(u(rng), u(rng), u(rng)), b(u(rng), u(rng), u(rng));
    const Vec3 c = trial % 10 == 0 ? a + 0.5 * (b - a) : Vec3(u(rng), u(rng), u(rng));  // some degenerate
    Vec3 on_tri, on_box;
    const double exact = geometry::distance_triangle_box(a, b, c, lo, hi, on_tri, on_box);
    const int n = 80;
    double sampled = 1e300;
    for (const Vec3& p : dense_samples(a, b, c, n))
      sampled = std::min(sampled, std::sqrt(geometry::squared_distance_point_box(p, lo, hi)));
    const double longest = std::max({(b - a).norm(), (c - b).norm(), (a - c).norm()});
    EXPECT_LE(exact, sampled + 1e-12) << trial;                // never above any real pair
    EXPECT_GE(exact, sampled - longest / n - 1e-12) << trial;  // and within the sampling error
    EXPECT_NEAR((on_tri - on_box).norm(), exact, exact == 0.0 ? 10.0 : 1e-9);
    overlapping += exact == 0.0;
  }
  EXPECT_GT(overlapping, 10);
}

// The search's bound (below2) skips feature pairs only: below it the same distance and points as the full
// test, bit for bit; at or above it a result no nearer than the full one. Random pairs, and triangles parallel
// to the box's faces and edges (ties between feature pairs), at bounds below, at and above the distance.
TEST(DistanceGeometry, TriangleBoxDistanceBelowABoundIsTheFullOne) {
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  int below = 0, above = 0;
  for (int trial = 0; trial < 600; ++trial) {
    const Vec3 lo = trial % 2 == 0 ? Vec3(u(rng), u(rng), u(rng)) : Vec3(0.02 * (trial % 7), 0.0, 0.02);
    const Vec3 hi = lo + Vec3::Constant(trial % 2 == 0 ? 0.05 + 0.3 * std::abs(u(rng)) : 0.02);
    Vec3 a(u(rng), u(rng), u(rng)), b(u(rng), u(rng), u(rng)), c(u(rng), u(rng), u(rng));
    if (trial % 3 == 1) a.z() = b.z() = c.z() = 0.3;                // parallel to a face of the box
    if (trial % 3 == 2) a.y() = b.y() = -0.2, a.z() = b.z() = 0.1;  // an edge parallel to the box's edges
    Vec3 full_tri, full_box;
    const double full = geometry::distance_triangle_box(a, b, c, lo, hi, full_tri, full_box);
    for (const double f : {0.25, 0.999999, 1.0, 1.000001, 4.0}) {
      const double below2 = full == 0.0 ? f : full * full * f;
      Vec3 on_tri, on_box;
      const double got = geometry::distance_triangle_box(a, b, c, lo, hi, on_tri, on_box, below2);
      if (full * full < below2) {
        ++below;
        ASSERT_EQ(got, full) << trial << " " << f;
        ASSERT_EQ(on_tri, full_tri) << trial << " " << f;
        ASSERT_EQ(on_box, full_box) << trial << " " << f;
      } else {
        ++above;
        ASSERT_GE(got, full) << trial << " " << f;
      }
    }
  }
  EXPECT_GT(below, 1000);
  EXPECT_GT(above, 600);
}

struct RandomFrame {
  Lattice lattice;
  VoxelMask obstacle;
  RobotGeometry robot;
};

RandomFrame random_frame(uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  RandomFrame f{Lattice(0.1, Box{Vec3(-1.0, -1.0, 0.0), Vec3(1.0, 1.0, 1.5)}), {}, {}};
  f.obstacle.assign(f.lattice.size(), 0);
  // Blobs (solid, with interior cells) and scattered cells.
  for (int blob = 0; blob < 3; ++blob) {
    const Vec3 c(-1.0 + 2.0 * u(rng), -1.0 + 2.0 * u(rng), 1.5 * u(rng));
    const double radius = 0.1 + 0.3 * u(rng);
    for (std::size_t k = 0; k < f.lattice.size(); ++k)
      if ((f.lattice.centre(f.lattice.cell(k)) - c).norm() < radius) f.obstacle[k] = 1;
  }
  for (int k = 0; k < 30; ++k) f.obstacle[rng() % f.lattice.size()] = 1;
  // Three links, each a small sphere; samples = mesh vertices (on the mesh) plus points outside the box.
  for (int l = 0; l < 3; ++l) {
    const Vec3 c(-1.2 + 2.4 * u(rng), -1.2 + 2.4 * u(rng), -0.2 + 1.9 * u(rng));
    f.robot.link_meshes_base.push_back(sphere_mesh(c, 0.05 + 0.1 * u(rng), 1));
    f.robot.link_names.push_back("link" + std::to_string(l));
  }
  std::vector<Vec3> samples;
  for (int l = 0; l < 3; ++l) {
    const TriangleMesh& m = f.robot.link_meshes_base[l];
    for (Eigen::Index v = 0; v < m.vertices.rows(); v += 2) {
      samples.push_back(m.vertices.row(v).transpose());
      f.robot.link_of_point.push_back(l);
    }
  }
  f.robot.sample_points_base = to_points(samples);
  return f;
}

// Every face against every boundary cell in the index's order through the full triangle–box test, the first
// pair strictly nearer than the best so far taken: (squared distance, point on the mesh, point on the box).
// `best`: the squared distance to beat (the link's sample points' to the boxes, or none).
std::tuple<double, Vec3, Vec3> full_pair_search(const ObstacleIndex& index, const TriangleMesh& mesh,
                                                double best = std::numeric_limits<double>::infinity()) {
  const double h = 0.5 * index.lattice().resolution();
  Vec3 best_tri = Vec3::Zero(), best_box = Vec3::Zero();
  for (Eigen::Index fi = 0; fi < mesh.faces.rows(); ++fi) {
    const Vec3 a = mesh.vertices.row(mesh.faces(fi, 0)).transpose();
    const Vec3 b = mesh.vertices.row(mesh.faces(fi, 1)).transpose();
    const Vec3 c = mesh.vertices.row(mesh.faces(fi, 2)).transpose();
    for (const ObstacleIndex::Block& block : index.blocks()) {
      for (std::size_t i = block.begin; i < block.end; ++i) {
        const Vec3 lo = index.centres()[i] - Vec3::Constant(h), hi = index.centres()[i] + Vec3::Constant(h);
        Vec3 on_tri, on_box;
        const double d = geometry::distance_triangle_box(a, b, c, lo, hi, on_tri, on_box);
        if (d * d < best) {
          best = d * d;
          best_tri = on_tri;
          best_box = on_box;
        }
      }
    }
  }
  return {best, best_tri, best_box};
}

// The mesh search (blocks and cells skipped by bounding boxes, the triangle's slab and the best so far) against
// every face and boundary cell in the index's order through the full triangle–box test: the same distance and
// points, bit for bit. Without sample points (the mesh alone decides), with spheres and with flat quads
// parallel to the lattice (ties between cells).
TEST(MinDistance, MeshBoundEqualsTheFullPairSearch) {
  int compared = 0;
  for (uint32_t seed = 1; seed <= 10; ++seed) {
    RandomFrame f = random_frame(seed);
    const ObstacleIndex index(f.lattice, f.obstacle);
    RobotGeometry robot;
    robot.link_meshes_base = f.robot.link_meshes_base;
    TriangleMesh quad;  // a square at z = 0.71 (between cell faces), over part of the box
    quad.vertices.resize(4, 3);
    quad.vertices << -0.6, -0.6, 0.71, 0.6, -0.6, 0.71, 0.6, 0.6, 0.71, -0.6, 0.6, 0.71;
    quad.faces.resize(2, 3);
    quad.faces << 0, 1, 2, 0, 2, 3;
    robot.link_meshes_base.push_back(quad);
    robot.sample_points_base.resize(0, 3);
    const DistanceResult got = min_distance(robot, index, {});
    for (std::size_t l = 0; l < robot.link_meshes_base.size(); ++l) {
      const TriangleMesh& mesh = robot.link_meshes_base[l];
      bool touches = false;
      for (Eigen::Index v = 0; v < mesh.vertices.rows(); ++v)
        touches = touches || index.in_obstacle(mesh.vertices.row(v).transpose());
      if (touches) continue;  // distance 0 from the vertex test: no pair search
      const auto [best, best_tri, best_box] = full_pair_search(index, mesh);
      ASSERT_TRUE(got.links[l].min_distance_bound) << seed << " " << l;
      EXPECT_EQ(*got.links[l].min_distance_bound, std::sqrt(best)) << seed << " " << l;
      if (got.bound_link && static_cast<std::size_t>(*got.bound_link) == l) {
        EXPECT_EQ(*got.bound_robot_point, best_tri) << seed;
        EXPECT_EQ(*got.bound_obstacle_point, best_box) << seed;
      }
      ++compared;
    }
  }
  EXPECT_GT(compared, 30);
}

// The same on a finer lattice, with finer spheres and tilted squares placed a few cells from the blobs and
// their vertices as sample points (so that the search starts from a near bound, where each skip decides): many
// blocks and cells near the best pair. The same distance and points as the full search
// from the samples' bound, bit for bit.
TEST(MinDistance, MeshBoundEqualsTheFullPairSearchNearObstacles) {
  int compared = 0, near = 0;
  for (uint32_t seed = 1; seed <= 6; ++seed) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<double> u(0.0, 1.0);
    const Lattice lattice(0.04, Box{Vec3(-0.6, -0.6, 0.0), Vec3(0.6, 0.6, 0.8)});
    VoxelMask obstacle(lattice.size(), 0);
    std::vector<std::pair<Vec3, double>> blobs;
    for (int blob = 0; blob < 3; ++blob) {
      blobs.emplace_back(Vec3(-0.4 + 0.8 * u(rng), -0.4 + 0.8 * u(rng), 0.1 + 0.6 * u(rng)), 0.06 + 0.12 * u(rng));
      for (std::size_t k = 0; k < lattice.size(); ++k)
        if ((lattice.centre(lattice.cell(k)) - blobs.back().first).norm() < blobs.back().second) obstacle[k] = 1;
    }
    for (int k = 0; k < 20; ++k) obstacle[rng() % lattice.size()] = 1;
    const ObstacleIndex index(lattice, fuse::pack(obstacle), fuse::CellWindow::all(lattice));
    RobotGeometry robot;
    robot.sample_points_base.resize(0, 3);
    for (const auto& [centre, radius] : blobs) {
      // A sphere and a tilted square, each 0.5–3 cells from the blob's surface in a random direction.
      const Vec3 dir = Vec3(u(rng) - 0.5, u(rng) - 0.5, u(rng) - 0.5).normalized();
      const double sphere = 0.03 + 0.05 * u(rng), gap = 0.04 * (0.5 + 2.5 * u(rng));
      robot.link_meshes_base.push_back(sphere_mesh(centre + (radius + gap + sphere) * dir, sphere, 2));
      const Vec3 e1 = dir.cross(Vec3(u(rng), u(rng), u(rng)).normalized()).normalized(), e2 = dir.cross(e1);
      const Vec3 q = centre + (radius + 0.04 * (0.5 + 2.5 * u(rng))) * dir;
      TriangleMesh square;
      square.vertices.resize(4, 3);
      square.vertices << (q - 0.1 * e1 - 0.1 * e2).transpose(), (q + 0.1 * e1 - 0.1 * e2).transpose(),
          (q + 0.1 * e1 + 0.1 * e2).transpose(), (q - 0.1 * e1 + 0.1 * e2).transpose();
      square.faces.resize(2, 3);
      square.faces << 0, 1, 2, 0, 2, 3;
      robot.link_meshes_base.push_back(square);
    }
    std::vector<Vec3> samples;
    for (std::size_t l = 0; l < robot.link_meshes_base.size(); ++l) {
      for (Eigen::Index v = 0; v < robot.link_meshes_base[l].vertices.rows(); ++v) {
        samples.push_back(robot.link_meshes_base[l].vertices.row(v).transpose());
        robot.link_of_point.push_back(static_cast<int>(l));
      }
    }
    robot.sample_points_base = to_points(samples);
    const DistanceResult got = min_distance(robot, index, {});
    const Vec3 h = Vec3::Constant(0.5 * lattice.resolution());
    for (std::size_t l = 0; l < robot.link_meshes_base.size(); ++l) {
      const TriangleMesh& mesh = robot.link_meshes_base[l];
      bool touches = false;
      for (Eigen::Index v = 0; v < mesh.vertices.rows(); ++v)
        touches = touches || index.in_obstacle(mesh.vertices.row(v).transpose());
      if (touches) continue;
      double from_samples = std::numeric_limits<double>::infinity();
      for (Eigen::Index v = 0; v < mesh.vertices.rows(); ++v)
        for (const Vec3& c : index.centres())
          from_samples = std::min(from_samples,
                                  geometry::squared_distance_point_box(mesh.vertices.row(v).transpose(), c - h, c + h));
      const auto [best, best_tri, best_box] = full_pair_search(index, mesh, from_samples);
      ASSERT_TRUE(got.links[l].min_distance_bound) << seed << " " << l;
      EXPECT_EQ(*got.links[l].min_distance_bound, std::sqrt(best)) << seed << " " << l;
      if (got.bound_link && static_cast<std::size_t>(*got.bound_link) == l && best < from_samples) {
        EXPECT_EQ(*got.bound_robot_point, best_tri) << seed;
        EXPECT_EQ(*got.bound_obstacle_point, best_box) << seed;
      }
      ++compared;
      near += best < from_samples;  // the mesh beat its samples: found by the pair search
    }
  }
  EXPECT_GT(compared, 20);
  EXPECT_GT(near, 15);  // the pair search decided most links, from a near bound
}

TEST(MinDistance, CentreDistanceEqualsAllPairsBruteForce) {
  for (uint32_t seed = 1; seed <= 12; ++seed) {
    const RandomFrame f = random_frame(seed);
    const ObstacleIndex index(f.lattice, f.obstacle);
    const DistanceResult fast = min_distance(f.robot, index, {});
    const DistanceResult slow = min_distance_brute_force(f.robot, f.lattice, f.obstacle);
    ASSERT_TRUE(fast.min_distance && slow.min_distance);
    EXPECT_NEAR(*fast.min_distance, *slow.min_distance, 1e-12) << "seed " << seed;
    EXPECT_LT(index.boundary_voxels(), index.obstacle_voxels());  // interior cells were pruned
    ASSERT_EQ(fast.links.size(), 3u);
    for (int l = 0; l < 3; ++l) EXPECT_NEAR(*fast.links[l].min_distance, *slow.links[l].min_distance, 1e-12);
    EXPECT_NEAR((*fast.robot_point - *fast.obstacle_point).norm(), *fast.min_distance, 1e-12);
    EXPECT_EQ(*fast.link_name, "link" + std::to_string(*fast.link));
  }
}

// Equal distances (bit for bit) and the same boundary cells, in the same order.
void expect_same_index_and_distances(const ObstacleIndex& a, const ObstacleIndex& b, const RobotGeometry& robot,
                                     uint32_t seed) {
  EXPECT_EQ(a.obstacle_voxels(), b.obstacle_voxels()) << "seed " << seed;
  ASSERT_EQ(a.centres().size(), b.centres().size()) << "seed " << seed;
  for (std::size_t i = 0; i < a.centres().size(); ++i) ASSERT_EQ(a.centres()[i], b.centres()[i]) << "seed " << seed;
  const DistanceResult da = min_distance(robot, a), db = min_distance(robot, b);
  EXPECT_EQ(da.min_distance, db.min_distance) << "seed " << seed;
  EXPECT_EQ(da.min_distance_bound, db.min_distance_bound) << "seed " << seed;
  EXPECT_EQ(da.bound_obstacle_point, db.bound_obstacle_point) << "seed " << seed;
}

// The windowed constructors (the pipeline's fast paths) against the index of the whole mask.
TEST(MinDistance, WindowedIndexEqualsTheWholeMasksIndex) {
  for (uint32_t seed = 1; seed <= 8; ++seed) {
    const RandomFrame f = random_frame(seed);
    const ObstacleIndex whole(f.lattice, f.obstacle);
    // (a) A window holding every member, reading the whole-lattice mask.
    const fuse::CellWindow w = fuse::bounding_window(f.lattice, f.obstacle);
    expect_same_index_and_distances(ObstacleIndex(f.lattice, f.obstacle, w), whole, f.robot, seed);
    // (b) The same members as a window-local mask, in a window one cell larger where the lattice allows.
    const fuse::CellWindow grown =
        fuse::CellWindow{w.lo - Vec3i::Ones(), w.hi + Vec3i::Ones()}.intersect(fuse::CellWindow::all(f.lattice));
    VoxelMask local(grown.size(), 0);
    const Vec3i gd = grown.hi - grown.lo;
    for (std::size_t k = 0; k < f.lattice.size(); ++k) {
      if (!f.obstacle[k]) continue;
      const Vec3i r = f.lattice.cell(k) - f.lattice.min_cell() - grown.lo;
      local[(static_cast<std::size_t>(r.z()) * gd.y() + r.y()) * gd.x() + r.x()] = 1;
    }
    expect_same_index_and_distances(ObstacleIndex(f.lattice, grown, local), whole, f.robot, seed);
  }
  // A window's own faces bound its set: the members of a sub-window are indexed as that set alone.
  const RandomFrame f = random_frame(3);
  const fuse::CellWindow half{Vec3i::Zero(),
                              Vec3i(f.lattice.dims().x() / 2, f.lattice.dims().y(), f.lattice.dims().z())};
  VoxelMask clipped(f.lattice.size(), 0), local(half.size(), 0);
  for (std::size_t k = 0; k < f.lattice.size(); ++k) {
    const Vec3i r = f.lattice.cell(k) - f.lattice.min_cell();
    if (!f.obstacle[k] || !half.contains(r)) continue;
    clipped[k] = 1;
    local[(static_cast<std::size_t>(r.z()) * half.hi.y() + r.y()) * half.hi.x() + r.x()] = 1;
  }
  expect_same_index_and_distances(ObstacleIndex(f.lattice, half, local), ObstacleIndex(f.lattice, clipped), f.robot, 0);
  EXPECT_THROW(ObstacleIndex(f.lattice, half, VoxelMask(half.size() + 1)), std::invalid_argument);
  EXPECT_THROW(ObstacleIndex(f.lattice, f.obstacle, fuse::CellWindow{-Vec3i::Ones(), f.lattice.dims()}),
               std::invalid_argument);
  EXPECT_TRUE(ObstacleIndex(f.lattice, fuse::CellWindow{}, VoxelMask{}).empty());
}

// The index of a bit set through a window (the pipeline's O(t) and unseen set) against the masks' indexes.
TEST(MinDistance, BitSetIndexEqualsTheMasksIndex) {
  for (uint32_t seed = 1; seed <= 8; ++seed) {
    const RandomFrame f = random_frame(seed);
    const fuse::CellBits bits = fuse::pack(f.obstacle);
    const ObstacleIndex whole(f.lattice, f.obstacle);
    const fuse::CellWindow w = fuse::bounding_window(f.lattice, f.obstacle);
    expect_same_index_and_distances(ObstacleIndex(f.lattice, bits, fuse::CellWindow::all(f.lattice)), whole, f.robot,
                                    seed);
    expect_same_index_and_distances(ObstacleIndex(f.lattice, bits, w), whole, f.robot, seed);
    // A sub-window: its members alone, its faces the lattice's (as the window-local mask's index).
    const Vec3i d = f.lattice.dims();
    const fuse::CellWindow part{Vec3i(1, 2, 0), Vec3i(d.x() - 3, d.y() / 2 + 1, d.z() - 2)};
    VoxelMask local(part.size(), 0);
    const Vec3i pd = part.hi - part.lo;
    for (std::size_t k = 0; k < f.lattice.size(); ++k) {
      const Vec3i r = f.lattice.cell(k) - f.lattice.min_cell();
      if (!f.obstacle[k] || !part.contains(r)) continue;
      const Vec3i l = r - part.lo;
      local[(static_cast<std::size_t>(l.z()) * pd.y() + l.y()) * pd.x() + l.x()] = 1;
    }
    expect_same_index_and_distances(ObstacleIndex(f.lattice, bits, part), ObstacleIndex(f.lattice, part, local),
                                    f.robot, seed);
  }
  const RandomFrame f = random_frame(1);
  EXPECT_TRUE(ObstacleIndex(f.lattice, fuse::pack(f.obstacle), fuse::CellWindow{}).empty());
  EXPECT_THROW(ObstacleIndex(f.lattice, fuse::CellBits(f.lattice.size() - 1), fuse::CellWindow::all(f.lattice)),
               std::invalid_argument);
  EXPECT_THROW(ObstacleIndex(f.lattice, fuse::pack(f.obstacle), fuse::CellWindow{-Vec3i::Ones(), f.lattice.dims()}),
               std::invalid_argument);
}

// Later points of a link search only the blocks near the link's points (after its first point): the same
// distances as searching every block for every point, which a link of one point each does.
TEST(MinDistance, LinkBlockFilterGivesTheDistancesOfTheFullSearch) {
  for (uint32_t seed = 1; seed <= 12; ++seed) {
    const RandomFrame f = random_frame(seed);
    const ObstacleIndex index(f.lattice, f.obstacle);
    RobotGeometry single = f.robot;
    single.link_meshes_base.clear();
    single.link_names.clear();
    RobotGeometry each = single;
    for (std::size_t i = 0; i < each.link_of_point.size(); ++i) each.link_of_point[i] = static_cast<int>(i);
    const DistanceResult grouped = min_distance(single, index, {false});
    const DistanceResult full = min_distance(each, index, {false});
    ASSERT_TRUE(grouped.min_distance && full.min_distance);
    EXPECT_EQ(*grouped.min_distance, *full.min_distance) << "seed " << seed;
    EXPECT_EQ(*grouped.min_distance_bound, *full.min_distance_bound) << "seed " << seed;
    for (int l = 0; l < 3; ++l) {  // each link's minimum: the minimum over its points' own searches
      std::optional<double> centre, bound;
      for (std::size_t i = 0; i < each.link_of_point.size(); ++i) {
        if (single.link_of_point[i] != l) continue;
        const LinkDistance& d = full.links[i];
        if (!centre || *d.min_distance < *centre) centre = d.min_distance;
        if (!bound || *d.min_distance_bound < *bound) bound = d.min_distance_bound;
      }
      EXPECT_EQ(grouped.links[l].min_distance, centre) << "seed " << seed << " link " << l;
      EXPECT_EQ(grouped.links[l].min_distance_bound, bound) << "seed " << seed << " link " << l;
    }
  }
}

TEST(MinDistance, BoundNeverExceedsDenseOracleAndIsTight) {
  for (uint32_t seed = 1; seed <= 6; ++seed) {
    const RandomFrame f = random_frame(seed);
    const ObstacleIndex index(f.lattice, f.obstacle);
    const DistanceResult fast = min_distance(f.robot, index, {});
    const double h = 0.05;
    std::vector<std::pair<Vec3, Vec3>> boxes;
    for (std::size_t k = 0; k < f.lattice.size(); ++k)
      if (f.obstacle[k]) {
        const Vec3 c = f.lattice.centre(f.lattice.cell(k));
        boxes.emplace_back(c - Vec3::Constant(h), c + Vec3::Constant(h));
      }
    double global = 1e300;
    for (int l = 0; l < 3; ++l) {
      const TriangleMesh& m = f.robot.link_meshes_base[l];
      double oracle = 1e300, longest = 0.0;
      for (Eigen::Index t = 0; t < m.faces.rows(); ++t) {
        const Vec3 a = m.vertices.row(m.faces(t, 0)).transpose(), b = m.vertices.row(m.faces(t, 1)).transpose(),
                   c = m.vertices.row(m.faces(t, 2)).transpose();
        longest = std::max({longest, (b - a).norm(), (c - b).norm(), (a - c).norm()});
        for (const Vec3& p : dense_samples(a, b, c, 12))
          for (const auto& [lo, hi] : boxes) oracle = std::min(oracle, geometry::squared_distance_point_box(p, lo, hi));
      }
      oracle = std::sqrt(oracle);
      global = std::min(global, oracle);
      const double bound = *fast.links[l].min_distance_bound;
      EXPECT_LE(bound, oracle + 1e-12) << "seed " << seed << " link " << l;
      EXPECT_GE(bound, oracle - longest / 12 - 1e-12) << "seed " << seed << " link " << l;
      // The bound is below the centre distance of the same link (boxes contain their centres).
      EXPECT_LE(bound, *fast.links[l].min_distance + 1e-12);
    }
    EXPECT_LE(*fast.min_distance_bound, global + 1e-12);
    EXPECT_NEAR((*fast.bound_robot_point - *fast.bound_obstacle_point).norm(), *fast.min_distance_bound, 1e-9);
  }
}

TEST(MinDistance, SphereBeforeAWall) {
  const double r = 0.1;
  const Lattice lattice(r, Box{Vec3(-1.0, -1.0, 0.0), Vec3(1.0, 1.0, 1.0)});
  VoxelMask wall(lattice.size(), 0);
  for (std::size_t k = 0; k < lattice.size(); ++k)
    if (lattice.cell(k).x() == 5) wall[k] = 1;  // the wall's face is the plane x = 0.5
  const ObstacleIndex index(lattice, wall);
  for (const double D : {0.31, 0.5, 0.777}) {
    const double R = 0.2;
    const Vec3 centre(0.5 - D, 0.03, 0.52);
    RobotGeometry robot;
    robot.link_meshes_base.push_back(sphere_mesh(centre, R, 4));
    // Samples on the sphere, about 2 cm apart (a Fibonacci sphere).
    const int n = 1200;
    std::vector<Vec3> s;
    for (int i = 0; i < n; ++i) {
      const double z = 1.0 - 2.0 * (i + 0.5) / n, phi = i * M_PI * (3.0 - std::sqrt(5.0));
      s.push_back(centre + R * Vec3(std::sqrt(1 - z * z) * std::cos(phi), std::sqrt(1 - z * z) * std::sin(phi), z));
      robot.link_of_point.push_back(0);
    }
    robot.sample_points_base = to_points(s);
    const DistanceResult res = min_distance(robot, index, {});
    // The inscribed tessellation lies inside the sphere: its distance is at least D − R, and at most
    // D − R plus the sagitta of its largest face.
    const double sagitta = R * (1.0 - std::cos(M_PI / 2 / 16));
    EXPECT_GE(*res.min_distance_bound, D - R - 1e-12);
    EXPECT_LE(*res.min_distance_bound, D - R + 2 * sagitta + 1e-12);
    // The paper's centre distance is within (√3/2)·r (+ the 2 cm sample spacing) of the true distance.
    EXPECT_LE(std::abs(*res.min_distance - (D - R)), std::sqrt(3.0) / 2 * r + 0.02);
    EXPECT_NEAR(*res.min_distance, D - R + r / 2, 0.01);  // here: centre plane at 0.55
    EXPECT_EQ(*res.link, 0);
  }
}

TEST(MinDistance, EmptyObstaclesGiveNone) {
  const RandomFrame f = random_frame(1);
  const ObstacleIndex index(f.lattice, VoxelMask(f.lattice.size(), 0));
  const DistanceResult res = min_distance(f.robot, index, {});
  EXPECT_FALSE(res.min_distance || res.min_distance_bound || res.robot_point || res.obstacle_point || res.link);
  for (const auto& l : res.links) EXPECT_FALSE(l.min_distance || l.min_distance_bound);
  EXPECT_EQ(res.obstacle_voxels, 0u);
}

TEST(MinDistance, RobotInsideObstacleGivesZeroBound) {
  const Lattice lattice(0.1, Box{Vec3(-1, -1, 0), Vec3(1, 1, 1)});
  const VoxelMask all(lattice.size(), 1);
  const ObstacleIndex index(lattice, all);
  EXPECT_EQ(index.boundary_voxels(), lattice.size() - 18u * 18u * 8u);
  RobotGeometry robot;
  robot.link_meshes_base.push_back(sphere_mesh(Vec3(0.01, 0.02, 0.53), 0.1, 1));
  robot.sample_points_base = to_points({Vec3(0.01, 0.02, 0.53)});
  robot.link_of_point = {0};
  const DistanceResult res = min_distance(robot, index, {});
  EXPECT_EQ(*res.min_distance_bound, 0.0);
  EXPECT_NEAR(*res.min_distance, (Vec3(0.01, 0.02, 0.53) - Vec3(0.05, 0.05, 0.55)).norm(), 1e-12);
}

TEST(MinDistance, BadInputNamesTheField) {
  RandomFrame f = random_frame(2);
  const ObstacleIndex index(f.lattice, f.obstacle);
  f.robot.link_of_point.pop_back();
  EXPECT_THROW(min_distance(f.robot, index, {}), std::invalid_argument);
  f.robot.link_of_point.push_back(-1);
  try {
    min_distance(f.robot, index, {});
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("link_of_point"), std::string::npos);
  }
  EXPECT_THROW(ObstacleIndex(f.lattice, VoxelMask(3, 0)), std::invalid_argument);
}

}  // namespace
}  // namespace closerange::dist
