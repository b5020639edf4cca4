#include <gtest/gtest.h>
#include <closerange/render/render.hpp>

#include <cmath>
#include <numbers>
#include <random>

#include "render/test_meshes.hpp"

namespace closerange::render {
namespace {

using sensor::DepthCamera;
using sensor::LaserScanner;
using sensor::Lidar;
constexpr double kDeg = std::numbers::pi / 180.0;

DepthCamera kinect() { return DepthCamera::from_fov(640, 480, 57.0 * kDeg, 43.0 * kDeg, 0.6, 7.0); }

TEST(Render, NoMeshesGivesNothing) {
  const auto r = render(kinect(), std::vector<TriangleMesh>{});
  ASSERT_EQ(r.range.value.size(), 640u * 480u);
  for (std::size_t i = 0; i < r.range.value.size(); ++i) {
    EXPECT_TRUE(std::isnan(r.range.value[i]));
    EXPECT_EQ(r.mesh_id[i], -1);
  }
}

TEST(Render, PlaneAtKnownDistanceGivesExactDepth) {
  const auto r = render(kinect(), {test::plane_mesh(2.5, 10.0)});
  for (std::size_t i = 0; i < r.range.value.size(); ++i) {
    ASSERT_FLOAT_EQ(r.range.value[i], 2.5f) << i;
    ASSERT_EQ(r.mesh_id[i], 0);
  }
}

TEST(Render, TiltedPlaneDepthIsExactAlongEveryPixelRay) {
  // Plane through (0, 0, 2) with normal n: z(u, v) = (n·p0) / (n·ray(u, v)).
  TriangleMesh mesh = test::plane_mesh(0.0, 20.0);
  const Eigen::AngleAxisd tilt(0.4, Vec3(1, 0.5, 0).normalized());
  Isometry3 T = Isometry3::Identity();
  T.linear() = tilt.toRotationMatrix();
  T.translation() = Vec3(0, 0, 2);
  mesh = transformed(mesh, T);
  const Vec3 n = T.linear() * Vec3::UnitZ();
  const auto camera = kinect();
  const auto r = render(camera, {mesh});
  for (int v = 0; v < camera.height; v += 7)
    for (int u = 0; u < camera.width; u += 5) {
      const double expected = n.dot(Vec3(0, 0, 2)) / n.dot(camera.ray(u, v));
      EXPECT_NEAR(r.range.value[v * camera.width + u], expected, 1e-6 * expected) << u << "," << v;
    }
}

TEST(Render, BoxGivesItsSilhouette) {
  // Box [-a, a] x [-b, b] x [z0, z1] on the optical axis: pixel covered iff its ray meets the front face.
  const double a = 0.31, b = 0.17, z0 = 1.5, z1 = 2.2;
  const auto camera = kinect();
  const auto r = render(camera, {test::box_mesh(Vec3(-a, -b, z0), Vec3(a, b, z1))});
  int covered = 0;
  for (int v = 0; v < camera.height; ++v)
    for (int u = 0; u < camera.width; ++u) {
      const Vec3 ray = camera.ray(u, v);
      const bool inside = std::abs(ray.x()) * z0 <= a && std::abs(ray.y()) * z0 <= b;
      const float value = r.range.value[v * camera.width + u];
      if (inside) {
        ++covered;
        EXPECT_NEAR(value, z0, 1e-6) << u << "," << v;
      } else {
        EXPECT_TRUE(std::isnan(value)) << u << "," << v;
      }
    }
  EXPECT_GT(covered, 1000);
}

TEST(Render, TriangleCrossingTheNearPlaneIsClipped) {
  // A large triangle reaching behind the camera: the part in front renders, with exact depths.
  TriangleMesh mesh;
  mesh.vertices.resize(3, 3);
  mesh.vertices << -3.0, -2.0, -1.0, 3.0, -2.0, -1.0, 0.0, 2.5, 4.0;
  mesh.faces.resize(1, 3);
  mesh.faces << 0, 1, 2;
  const auto camera = kinect();
  const auto r = render(camera, {mesh});
  const RayCaster caster({mesh});
  const auto reference = render(camera, caster);
  int covered = 0;
  for (std::size_t i = 0; i < r.range.value.size(); ++i) {
    ASSERT_EQ(std::isnan(r.range.value[i]), std::isnan(reference.range.value[i])) << i;
    if (std::isnan(r.range.value[i])) continue;
    ++covered;
    EXPECT_NEAR(r.range.value[i], reference.range.value[i], 1e-4);
  }
  EXPECT_GT(covered, 10000);
}

TEST(Render, RasteriserEqualsRayCasterOnRandomScene) {
  std::mt19937 rng(7);
  std::vector<TriangleMesh> meshes;
  for (int m = 0; m < 5; ++m)
    meshes.push_back(test::random_triangles(200, Vec3(-2, -1.5, -0.5), Vec3(2, 1.5, 6), 0.4, rng));
  const auto camera = DepthCamera::from_fov(200, 150, 60.0 * kDeg, 45.0 * kDeg, 0.3, 8.0);
  const auto r = render(camera, meshes);
  const auto reference = render(camera, RayCaster(meshes));
  int covered = 0, disagree = 0;
  for (std::size_t i = 0; i < r.range.value.size(); ++i) {
    const bool hit = !std::isnan(r.range.value[i]), hit_ref = !std::isnan(reference.range.value[i]);
    if (hit != hit_ref) ++disagree;
    if (!hit || !hit_ref) continue;
    ++covered;
    ASSERT_NEAR(r.range.value[i], reference.range.value[i], 1e-4) << i;
    EXPECT_EQ(r.mesh_id[i], reference.mesh_id[i]) << i;
  }
  EXPECT_GT(covered, 5000);
  EXPECT_EQ(disagree, 0);
}

//! A triangle of the image plane (pixel coordinates) at depth z, in the optical frame.
Vec3 unproject(const DepthCamera& camera, const Eigen::Vector2d& uv, double z) {
  return z * Vec3((uv.x() - camera.cx) / camera.fx, (uv.y() - camera.cy) / camera.fy, 1.0);
}

TEST(Render, SharedEdgeThroughAPixelCentreLeavesNoHole) {
  // Pairs of triangles on either side of a shared edge that passes (to rounding) through a pixel
  // centre: the centre is covered by at least one of them, whatever the rounding (watertight).
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> angle(0.0, 2.0 * std::numbers::pi), length(0.7, 40.0), depth(0.8, 5.0);
  std::uniform_int_distribution<int> pixel_u(60, 139), pixel_v(45, 104);
  const auto camera = DepthCamera::from_fov(200, 150, 60.0 * kDeg, 45.0 * kDeg, 0.3, 8.0);
  int holes = 0;
  for (int pair = 0; pair < 3000; ++pair) {
    const Eigen::Vector2d c(pixel_u(rng), pixel_v(rng));
    const double a = angle(rng);
    const Eigen::Vector2d d(std::cos(a) / 3.0, std::sin(a) / 7.0);  // not exactly representable
    const Eigen::Vector2d n(-d.y(), d.x());
    const Eigen::Vector2d e0 = c - length(rng) * d, e1 = c + length(rng) * d;
    const Eigen::Vector2d left = c + length(rng) * n + 0.3 * length(rng) * d, right = c - length(rng) * n;
    // One mesh, shared vertices (as a closed mesh has them), each vertex at its own depth.
    TriangleMesh mesh;
    mesh.vertices.resize(4, 3);
    mesh.vertices.row(0) = unproject(camera, e0, depth(rng)).transpose();
    mesh.vertices.row(1) = unproject(camera, e1, depth(rng)).transpose();
    mesh.vertices.row(2) = unproject(camera, left, depth(rng)).transpose();
    mesh.vertices.row(3) = unproject(camera, right, depth(rng)).transpose();
    mesh.faces.resize(2, 3);
    mesh.faces << 0, 1, 2, 1, 0, 3;
    const auto r = render(camera, {mesh});
    holes +=
        std::isnan(r.range.value[static_cast<std::size_t>(c.y()) * camera.width + static_cast<std::size_t>(c.x())]);
  }
  EXPECT_EQ(holes, 0);
}

TEST(Render, SliversEqualRayCasting) {
  // Long triangles narrower than a pixel at every orientation: the same pixel centres as ray casting.
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> unit(0.0, 1.0), angle(0.0, 2.0 * std::numbers::pi);
  const auto camera = DepthCamera::from_fov(200, 150, 60.0 * kDeg, 45.0 * kDeg, 0.3, 8.0);
  TriangleMesh mesh;
  const int count = 400;
  mesh.vertices.resize(3 * count, 3);
  mesh.faces.resize(count, 3);
  for (int t = 0; t < count; ++t) {
    const Eigen::Vector2d c(10.0 + 180.0 * unit(rng), 10.0 + 130.0 * unit(rng));
    const double a = angle(rng), half = 5.0 + 60.0 * unit(rng), width = 0.05 + 0.9 * unit(rng);
    const Eigen::Vector2d d(std::cos(a), std::sin(a)), n(-d.y(), d.x());
    const double z = 1.0 + 4.0 * unit(rng);
    mesh.vertices.row(3 * t) = unproject(camera, c - half * d, z).transpose();
    mesh.vertices.row(3 * t + 1) = unproject(camera, c + half * d, z + 0.5 * unit(rng)).transpose();
    mesh.vertices.row(3 * t + 2) = unproject(camera, c + width * n + (unit(rng) - 0.5) * half * d, z).transpose();
    mesh.faces.row(t) << 3 * t, 3 * t + 1, 3 * t + 2;
  }
  const auto r = render(camera, {mesh});
  const auto reference = render(camera, RayCaster({mesh}));
  int covered = 0, disagree = 0;
  for (std::size_t i = 0; i < r.range.value.size(); ++i) {
    const bool hit = !std::isnan(r.range.value[i]), hit_ref = !std::isnan(reference.range.value[i]);
    disagree += hit != hit_ref;
    if (!hit || !hit_ref) continue;
    ++covered;
    ASSERT_NEAR(r.range.value[i], reference.range.value[i], 1e-4) << i;
  }
  EXPECT_GT(covered, 2000);
  EXPECT_EQ(disagree, 0);
}

TEST(Render, IntoAReusedRenderingEqualsAFreshOne) {
  std::mt19937 rng(11);
  std::vector<TriangleMesh> meshes;
  for (int m = 0; m < 3; ++m)
    meshes.push_back(test::random_triangles(100, Vec3(-2, -1.5, 0.5), Vec3(2, 1.5, 6), 0.4, rng));
  const auto camera = DepthCamera::from_fov(160, 120, 60.0 * kDeg, 45.0 * kDeg, 0.3, 8.0);
  const auto fresh = render(camera, meshes);
  // A dirty buffer: another size, another scene drawn in it before.
  Rendering reused =
      render(DepthCamera::from_fov(200, 150, 60.0 * kDeg, 45.0 * kDeg, 0.3, 8.0), {test::plane_mesh(1.0, 1.0)});
  render(camera, meshes, reused);
  ASSERT_EQ(reused.range.width, 160);
  ASSERT_EQ(reused.range.height, 120);
  ASSERT_EQ(reused.range.value.size(), fresh.range.value.size());
  int covered = 0;
  for (std::size_t i = 0; i < fresh.range.value.size(); ++i) {
    ASSERT_EQ(std::isnan(reused.range.value[i]), std::isnan(fresh.range.value[i])) << i;
    ASSERT_EQ(reused.mesh_id[i], fresh.mesh_id[i]) << i;
    if (std::isnan(fresh.range.value[i])) continue;
    ++covered;
    ASSERT_EQ(reused.range.value[i], fresh.range.value[i]) << i;
  }
  EXPECT_GT(covered, 1000);
}

TEST(Render, LaserAgainstCylinderGivesChordDistances) {
  // Cylinder of radius R at distance d on x: beam at angle φ hits at d·cos φ − sqrt(R² − d² sin² φ).
  const double R = 0.5, d = 2.0;
  const int segments = 4096;
  const LaserScanner scanner{-30.0 * kDeg, 0.25 * kDeg, 241, 0.05, 8.0};
  const auto r = render(scanner, {test::cylinder_mesh(Vec3(d, 0, 0), R, -1.0, 1.0, segments)});
  int hits = 0;
  for (int k = 0; k < scanner.count; ++k) {
    const double phi = scanner.angle_min + k * scanner.angle_increment;
    const double disc = R * R - d * d * std::sin(phi) * std::sin(phi);
    const float value = r.range.value[k];
    if (disc > 0.01 * R * R) {
      ++hits;
      const double expected = d * std::cos(phi) - std::sqrt(disc);
      // The polygon is inscribed: its hit is never nearer, and at most the sagitta / cos(incidence) farther.
      const double sagitta = R * (1.0 - std::cos(std::numbers::pi / segments));
      EXPECT_GE(value, expected - 1e-6) << k;
      EXPECT_LE(value, expected + 10.0 * sagitta + 1e-6) << k;
      EXPECT_EQ(r.mesh_id[k], 0);
    } else if (disc < -0.01 * R * R) {
      EXPECT_TRUE(std::isnan(value)) << k;
    }
  }
  EXPECT_GT(hits, 40);
}

TEST(Render, LidarAgainstBoxAroundIt) {
  // A lidar inside a cube of half size h: every beam's distance is h / max |component of its direction|.
  const Lidar lidar{-180.0 * kDeg, 2.0 * kDeg, 180, -15.0 * kDeg, 2.0 * kDeg, 16, 0.2, 10.0};
  const double h = 3.0;
  const auto r = render(lidar, {test::box_mesh(Vec3::Constant(-h), Vec3::Constant(h))});
  for (int v = 0; v < lidar.elevation_count; ++v)
    for (int u = 0; u < lidar.azimuth_count; ++u) {
      const Vec3 ray = lidar.ray(u, v);
      EXPECT_NEAR(r.range.value[v * lidar.azimuth_count + u], h / ray.cwiseAbs().maxCoeff(), 1e-5);
    }
}

TEST(Render, BadFaceIndexThrows) {
  TriangleMesh mesh = test::plane_mesh(1.0, 1.0);
  mesh.faces(1, 2) = 9;
  EXPECT_THROW(render(kinect(), {mesh}), std::invalid_argument);
  EXPECT_THROW(RayCaster({mesh}), std::invalid_argument);
  EXPECT_THROW(render(DepthCamera{}, {test::plane_mesh(1.0, 1.0)}), std::invalid_argument);  // no intrinsics
}

TEST(RayCaster, CastEqualsBruteForceOnRandomRays) {
  std::mt19937 rng(11);
  const auto mesh = test::random_triangles(500, Vec3(-1, -1, -1), Vec3(1, 1, 1), 0.3, rng);
  const RayCaster caster({mesh});
  std::normal_distribution<double> normal;
  for (int trial = 0; trial < 300; ++trial) {
    const Vec3 origin(2 * normal(rng), 2 * normal(rng), 2 * normal(rng));
    const Vec3 direction = Vec3(normal(rng), normal(rng), normal(rng)).normalized();
    double best = std::numeric_limits<double>::infinity();
    for (Eigen::Index f = 0; f < mesh.faces.rows(); ++f) {
      // Brute force: plane intersection + barycentric inside test.
      const Vec3 a = mesh.vertices.row(mesh.faces(f, 0)), b = mesh.vertices.row(mesh.faces(f, 1)),
                 c = mesh.vertices.row(mesh.faces(f, 2));
      const Vec3 n = (b - a).cross(c - a);
      const double denom = n.dot(direction);
      if (denom == 0.0) continue;
      const double t = n.dot(a - origin) / denom;
      if (!(t > 0.0)) continue;
      const Vec3 p = origin + t * direction;
      if (n.dot((b - a).cross(p - a)) >= 0 && n.dot((c - b).cross(p - b)) >= 0 && n.dot((a - c).cross(p - c)) >= 0)
        best = std::min(best, t);
    }
    const auto hit = caster.cast(origin, direction, 100.0);
    if (std::isinf(best)) {
      EXPECT_FALSE(hit) << trial;
    } else {
      ASSERT_TRUE(hit) << trial;
      EXPECT_NEAR(hit->distance, best, 1e-9);
    }
  }
}

TEST(RayCaster, MaxDistanceAndAxisAlignedRays) {
  const RayCaster caster({test::box_mesh(Vec3(-1, -1, -1), Vec3(1, 1, 1))});
  const auto hit = caster.cast(Vec3(0, 0, -5), Vec3::UnitZ(), 10.0);
  ASSERT_TRUE(hit);
  EXPECT_DOUBLE_EQ(hit->distance, 4.0);
  EXPECT_FALSE(caster.cast(Vec3(0, 0, -5), Vec3::UnitZ(), 3.9));
  EXPECT_FALSE(caster.cast(Vec3(0, 0, -5), -Vec3::UnitZ(), 10.0));
  EXPECT_FALSE(RayCaster({}).cast(Vec3::Zero(), Vec3::UnitX(), 1.0));
}

TEST(RayCaster, PointTriangleDistanceEqualsDenseSampling) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> uni(-1.0, 1.0);
  for (int trial = 0; trial < 200; ++trial) {
    const Vec3 a(uni(rng), uni(rng), uni(rng)), b(uni(rng), uni(rng), uni(rng)), c(uni(rng), uni(rng), uni(rng));
    const Vec3 p = 2.0 * Vec3(uni(rng), uni(rng), uni(rng));
    Vec3 q;
    const double d = std::sqrt(point_triangle_distance_squared(p, a, b, c, &q));
    EXPECT_NEAR((p - q).norm(), d, 1e-12);
    double sampled = std::numeric_limits<double>::infinity();
    const int n = 300;
    for (int i = 0; i <= n; ++i)
      for (int j = 0; i + j <= n; ++j)
        sampled = std::min(sampled, (p - (a + (b - a) * i / n + (c - a) * j / n)).norm());
    EXPECT_LE(d, sampled + 1e-12);                                        // never above any triangle point
    EXPECT_GE(d, sampled - 2.0 * ((b - a).norm() + (c - a).norm()) / n);  // within the sampling step
  }
}

TEST(RayCaster, ClosestEqualsBruteForce) {
  std::mt19937 rng(5);
  const auto mesh_a = test::random_triangles(300, Vec3(-1, -1, -1), Vec3(1, 1, 1), 0.2, rng);
  const auto mesh_b = test::sphere_mesh(Vec3(0.5, 0, 0), 0.4, 12, 24);
  const std::vector<TriangleMesh> meshes{mesh_a, mesh_b};
  const RayCaster caster(meshes);
  std::uniform_real_distribution<double> uni(-1.5, 1.5);
  for (int trial = 0; trial < 300; ++trial) {
    const Vec3 p(uni(rng), uni(rng), uni(rng));
    double best = std::numeric_limits<double>::infinity();
    int best_mesh = -1;
    for (int m = 0; m < 2; ++m)
      for (Eigen::Index f = 0; f < meshes[m].faces.rows(); ++f) {
        const auto& mesh = meshes[m];
        const double d = std::sqrt(point_triangle_distance_squared(p, mesh.vertices.row(mesh.faces(f, 0)),
                                                                   mesh.vertices.row(mesh.faces(f, 1)),
                                                                   mesh.vertices.row(mesh.faces(f, 2))));
        if (d < best) {
          best = d;
          best_mesh = m;
        }
      }
    const auto c = caster.closest(p, 10.0);
    ASSERT_TRUE(c);
    EXPECT_NEAR(c->distance, best, 1e-12);
    EXPECT_EQ(c->mesh, best_mesh);
    EXPECT_EQ(caster.closest(p, best * 0.999).has_value(), false);
    EXPECT_TRUE(caster.closest(p, best * 1.001 + 1e-12));
  }
}

TEST(RayCaster, FindWithinAgreesWithBruteForce) {
  std::mt19937 rng(11);
  const auto mesh_a = test::random_triangles(300, Vec3(-1, -1, -1), Vec3(1, 1, 1), 0.2, rng);
  const auto mesh_b = test::sphere_mesh(Vec3(0.5, 0, 0), 0.4, 12, 24);
  const std::vector<TriangleMesh> meshes{mesh_a, mesh_b};
  const RayCaster caster(meshes);
  std::uniform_real_distribution<double> uni(-1.5, 1.5), radius(0.0, 0.2);
  int found = 0;
  int32_t hint = -1;
  for (int trial = 0; trial < 500; ++trial) {
    const Vec3 p(uni(rng), uni(rng), uni(rng));
    const double r = radius(rng);
    double best = std::numeric_limits<double>::infinity();
    for (int m = 0; m < 2; ++m)
      for (Eigen::Index f = 0; f < meshes[m].faces.rows(); ++f)
        best =
            std::min(best, std::sqrt(point_triangle_distance_squared(p, meshes[m].vertices.row(meshes[m].faces(f, 0)),
                                                                     meshes[m].vertices.row(meshes[m].faces(f, 1)),
                                                                     meshes[m].vertices.row(meshes[m].faces(f, 2)))));
    if (std::abs(best - r) < 1e-9) continue;
    // Found or not as brute force says, whatever the hint (the search starts from its leaf):
    // none, the last one found, any triangle.
    EXPECT_EQ(caster.find_within(p, r) >= 0, best <= r) << "trial " << trial;
    const auto any = static_cast<int32_t>(rng() % caster.triangle_count());
    EXPECT_EQ(caster.find_within(p, r, any) >= 0, best <= r) << "trial " << trial << " hint " << any;
    Vec3 q = Vec3::Constant(1e9);
    const int32_t t = caster.find_within(p, r, hint, &q);
    EXPECT_EQ(t >= 0, best <= r) << "trial " << trial;
    // The bounded search: the same answer; without a triangle within r, a lower bound of the
    // distance, the true one where it is below bound_up_to (else bound_up_to).
    const double up_to = r + radius(rng);
    double bound = -1.0;
    Vec3 q_bound = Vec3::Constant(1e9);
    const int32_t tb = caster.find_within_or_bound(p, r, up_to, any, &q_bound, bound);
    EXPECT_EQ(tb >= 0, best <= r) << "trial " << trial;
    if (tb >= 0) {
      const auto [mb, fb] = caster.triangle(tb);
      const auto& mesh = meshes[mb];
      EXPECT_LE(
          point_triangle_distance_squared(p, mesh.vertices.row(mesh.faces(fb, 0)), mesh.vertices.row(mesh.faces(fb, 1)),
                                          mesh.vertices.row(mesh.faces(fb, 2))),
          r * r + 1e-12);
      EXPECT_NEAR((p - q_bound).norm(),
                  std::sqrt(point_triangle_distance_squared(p, mesh.vertices.row(mesh.faces(fb, 0)),
                                                            mesh.vertices.row(mesh.faces(fb, 1)),
                                                            mesh.vertices.row(mesh.faces(fb, 2)))),
                  1e-9);
    } else {
      EXPECT_NEAR(bound, std::min(best, up_to), 1e-12) << "trial " << trial;
      EXPECT_LE(bound, best + 1e-12) << "trial " << trial;
    }
    if (t < 0) continue;
    ++found;
    // The triangle returned is really within r, with its nearest point reported.
    const auto [m, f] = caster.triangle(t);
    const auto& mesh = meshes[m];
    const double d2_check =
        point_triangle_distance_squared(p, mesh.vertices.row(mesh.faces(f, 0)), mesh.vertices.row(mesh.faces(f, 1)),
                                        mesh.vertices.row(mesh.faces(f, 2)));
    EXPECT_NEAR((p - q).squaredNorm(), d2_check, 1e-12);  // q: the triangle's point nearest to p
    EXPECT_LE(d2_check, r * r + 1e-12);
    hint = t;
  }
  EXPECT_GT(found, 50);
  // A hint within range is returned as it is; an out-of-range hint is ignored.
  ASSERT_GE(hint, 0);
  const auto [m, f] = caster.triangle(hint);
  const Vec3 on = meshes[m].vertices.row(meshes[m].faces(f, 0)).transpose();
  EXPECT_EQ(caster.find_within(on, 0.5, hint), hint);
  EXPECT_GE(caster.find_within(on, 0.5, 1 << 30), 0);
  EXPECT_EQ(caster.find_within(Vec3(10, 10, 10), 0.5), -1);
  EXPECT_EQ(RayCaster({}).find_within(on, 1.0), -1);
  double bound = 0.0;
  EXPECT_EQ(caster.find_within_or_bound(Vec3(10, 10, 10), 0.5, 1.0, -1, nullptr, bound), -1);
  EXPECT_EQ(bound, 1.0);  // nothing within bound_up_to
  EXPECT_EQ(RayCaster({}).find_within_or_bound(on, 1.0, 2.0, -1, nullptr, bound), -1);
  EXPECT_EQ(bound, std::numeric_limits<double>::infinity());
}

}  // namespace
}  // namespace closerange::render
