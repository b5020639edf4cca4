#include <gtest/gtest.h>
#include <closerange/sensor/sensor.hpp>

#include <numbers>

namespace closerange::sensor {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

TEST(DepthCamera, FovIntrinsicsFollowSpec) {
  const auto camera = DepthCamera::from_fov(640, 480, 57.0 * kDeg, 43.0 * kDeg, 0.6, 7.0);
  EXPECT_NEAR(camera.fx, 320.0 / std::tan(28.5 * kDeg), 1e-9);
  EXPECT_NEAR(camera.fy, 240.0 / std::tan(21.5 * kDeg), 1e-9);
  EXPECT_DOUBLE_EQ(camera.cx, 319.5);
  EXPECT_DOUBLE_EQ(camera.cy, 239.5);
}

TEST(DepthCamera, OpticalFrameConvention) {
  const auto camera = DepthCamera::from_fov(640, 480, 57.0 * kDeg, 43.0 * kDeg, 0.6, 7.0);
  // x right -> larger u, y down -> larger v, z forward is the depth.
  const auto right = camera.project(Vec3(0.1, 0.0, 1.0));
  const auto down = camera.project(Vec3(0.0, 0.1, 1.0));
  ASSERT_TRUE(right && down);
  EXPECT_GT(right->u, camera.cx);
  EXPECT_GT(down->v, camera.cy);
  EXPECT_DOUBLE_EQ(right->value, 1.0);
  EXPECT_FALSE(camera.project(Vec3(0.0, 0.0, -1.0)));
  // ray() and project() are inverse: pixel (u, v) at depth z projects back to (u, v).
  for (int u : {0, 100, 639})
    for (int v : {0, 333, 479}) {
      const auto p = camera.project(2.5 * camera.ray(u, v));
      ASSERT_TRUE(p);
      EXPECT_NEAR(p->u, u, 1e-9);
      EXPECT_NEAR(p->v, v, 1e-9);
      EXPECT_NEAR(p->value, 2.5, 1e-12);
    }
}

TEST(LaserScanner, BeamConvention) {
  LaserScanner scanner{-135.0 * kDeg, 0.5 * kDeg, 541, 0.05, 8.0};
  EXPECT_NEAR(scanner.ray(270).x(), 1.0, 1e-12);  // beam at 0° looks along x
  EXPECT_NEAR(scanner.ray(450).y(), 1.0, 1e-12);  // +90° about z is +y
  const auto p = scanner.project(Vec3(0.0, 2.0, 0.0));
  ASSERT_TRUE(p);
  EXPECT_NEAR(p->u, 450.0, 1e-9);
  EXPECT_NEAR(p->v, 0.0, 1e-12);
  EXPECT_NEAR(p->value, 2.0, 1e-12);
}

TEST(Lidar, AzimuthWrapsAtPi) {
  Lidar lidar{-180.0 * kDeg, 1.0 * kDeg, 360, -15.0 * kDeg, 2.0 * kDeg, 16, 0.2, 10.0};
  for (int u : {0, 1, 180, 359})
    for (int v : {0, 7, 15}) {
      const auto p = lidar.project(3.0 * lidar.ray(u, v));
      ASSERT_TRUE(p);
      EXPECT_NEAR(p->u, u, 1e-9) << u << "," << v;
      EXPECT_NEAR(p->v, v, 1e-9);
      EXPECT_NEAR(p->value, 3.0, 1e-12);
    }
  // Just below +180° is column ~360 (next to column 0 = −180°).
  const auto back = lidar.project(Vec3(-1.0, -1e-9, 0.0));
  ASSERT_TRUE(back);
  EXPECT_NEAR(back->u, 0.0, 1e-6);
}

}  // namespace
}  // namespace closerange::sensor
