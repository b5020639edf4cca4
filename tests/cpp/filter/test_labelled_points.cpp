#include <gtest/gtest.h>
#include <closerange/filter/labelled_points.hpp>

#include <cmath>
#include <limits>
#include <stdexcept>

namespace closerange::filter {
namespace {

TEST(LabelledPoints, FiniteRaysBecomePointsInBaseWithTheirLabels) {
  // A 3-beam scanner looking along x at -90°, 0°, +90°, mounted 1 m up and turned 90° about z.
  const sensor::LaserScanner scanner{-M_PI / 2, M_PI / 2, 3, 0.05, 8.0};
  Isometry3 T_base_sensor = Isometry3::Identity();
  T_base_sensor.linear() = Eigen::AngleAxisd(M_PI / 2, Vec3::UnitZ()).toRotationMatrix();
  T_base_sensor.translation() = Vec3(0.0, 0.0, 1.0);
  LabelledRays rays;
  rays.range = sensor::RangeImage{3, 1, {2.0f, std::numeric_limits<float>::quiet_NaN(), 0.5f}};
  rays.label = {RayLabel::obstacle, RayLabel::none, RayLabel::robot};
  const LabelledPoints out = labelled_points(scanner, T_base_sensor, rays);
  ASSERT_EQ(out.points_base.rows(), 2);
  // beam 0 points along the sensor's -y, which is B's +x; beam 2 along sensor +y = B's -x.
  EXPECT_TRUE(out.points_base.row(0).isApprox(Eigen::RowVector3d(2.0, 0.0, 1.0), 1e-12));
  EXPECT_TRUE(out.points_base.row(1).isApprox(Eigen::RowVector3d(-0.5, 0.0, 1.0), 1e-12));
  EXPECT_EQ(out.label, (std::vector<RayLabel>{RayLabel::obstacle, RayLabel::robot}));
}

TEST(LabelledPoints, EveryRayOfADepthCameraIsValueTimesItsRay) {
  const auto camera = sensor::DepthCamera::from_fov(4, 3, 60.0, 45.0, 0.3, 5.0);
  LabelledRays rays;
  rays.range = sensor::RangeImage{4, 3, std::vector<float>(12, 1.5f)};
  rays.label.assign(12, RayLabel::obstacle);
  const LabelledPoints out = labelled_points(camera, Isometry3::Identity(), rays);
  ASSERT_EQ(out.points_base.rows(), 12);
  for (int v = 0; v < 3; ++v)
    for (int u = 0; u < 4; ++u)
      EXPECT_TRUE(out.points_base.row(v * 4 + u).transpose().isApprox(1.5 * camera.ray(u, v), 1e-12));
}

TEST(LabelledPoints, RaysOfAnotherSizeThanTheModelAreRefused) {
  const sensor::LaserScanner scanner{0.0, 0.1, 5, 0.05, 8.0};
  LabelledRays rays;
  rays.range = sensor::RangeImage{3, 1, {1.0f, 1.0f, 1.0f}};
  rays.label.assign(3, RayLabel::obstacle);
  EXPECT_THROW(labelled_points(scanner, Isometry3::Identity(), rays), std::invalid_argument);
}

}  // namespace
}  // namespace closerange::filter
