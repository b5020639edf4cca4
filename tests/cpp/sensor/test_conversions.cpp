#include <gtest/gtest.h>
#include <closerange/render/render.hpp>
#include <closerange/sensor/sensor.hpp>

#include <cmath>
#include <cstring>
#include <limits>
#include <numbers>

#include "render/test_meshes.hpp"

namespace closerange::sensor {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;
constexpr float kNaNf = std::numeric_limits<float>::quiet_NaN();
constexpr float kInff = std::numeric_limits<float>::infinity();

//! Encodes depths [m] as a ROS image: 32FC1 metres or 16UC1 millimetres, given endianness, `pad` extra bytes a row.
std::vector<uint8_t> encode(const std::vector<float>& depth, int width, int height, bool sixteen, bool big, int pad) {
  const int bytes = sixteen ? 2 : 4;
  const int step = width * bytes + pad;
  std::vector<uint8_t> data(static_cast<std::size_t>(step) * height, 0xAB);
  for (int v = 0; v < height; ++v)
    for (int u = 0; u < width; ++u) {
      uint8_t b[4];
      const float z = depth[v * width + u];
      if (sixteen) {
        const uint16_t mm = std::isfinite(z) ? static_cast<uint16_t>(std::lround(z * 1000.0f)) : 0;
        std::memcpy(b, &mm, 2);
      } else {
        std::memcpy(b, &z, 4);
      }
      if (big) std::reverse(b, b + bytes);  // this machine is little endian
      std::memcpy(&data[static_cast<std::size_t>(v) * step + u * bytes], b, bytes);
    }
  return data;
}

TEST(FromDepthImage, RenderedPlaneRoundTripsInBothEncodingsAndEndians) {
  const auto camera = DepthCamera::from_fov(64, 48, 57.0 * kDeg, 43.0 * kDeg, 0.6, 7.0);
  const auto rendered = render::render(camera, {test::plane_mesh(2.345, 10.0)});
  for (bool sixteen : {false, true})
    for (bool big : {false, true})
      for (int pad : {0, 6}) {
        const auto data = encode(rendered.range.value, 64, 48, sixteen, big, pad);
        const int step = 64 * (sixteen ? 2 : 4) + pad;
        const auto image = from_depth_image(camera, 64, 48, sixteen ? "16UC1" : "32FC1", big, step, data);
        ASSERT_EQ(image.width, 64);
        ASSERT_EQ(image.height, 48);
        for (float z : image.value) ASSERT_FLOAT_EQ(z, 2.345f) << sixteen << big << pad;
      }
}

TEST(FromDepthImage, InvalidValuesBecomeNaN) {
  DepthCamera camera = DepthCamera::from_fov(6, 1, 1.0, 1.0, 0.6, 7.0);
  const std::vector<float> depth{0.0f, kNaNf, kInff, -kInff, 0.3f, 7.5f};
  const auto image = from_depth_image(camera, 6, 1, "32FC1", false, 24, encode(depth, 6, 1, false, false, 0));
  for (int i = 0; i < 4; ++i) EXPECT_TRUE(std::isnan(image.value[i])) << i;
  EXPECT_FLOAT_EQ(image.value[4], 0.3f);    // below range min: a too-close return, kept
  EXPECT_TRUE(std::isnan(image.value[5]));  // above range max: no return
  const std::vector<float> mm{0.0f, 1.0f, 0.3f, 2.0f, 0.001f, 8.0f};
  const auto image16 = from_depth_image(camera, 6, 1, "16UC1", true, 12, encode(mm, 6, 1, true, true, 0));
  EXPECT_TRUE(std::isnan(image16.value[0]));
  EXPECT_FLOAT_EQ(image16.value[1], 1.0f);
  EXPECT_FLOAT_EQ(image16.value[4], 0.001f);
  EXPECT_TRUE(std::isnan(image16.value[5]));
}

TEST(FromDepthImage, ErrorsNameTheProblem) {
  const auto camera = DepthCamera::from_fov(4, 3, 1.0, 1.0, 0.6, 7.0);
  const std::vector<uint8_t> data(4 * 4 * 3, 0);
  auto message = [&](int w, int h, const char* enc, int step, std::size_t size) {
    try {
      from_depth_image(camera, w, h, enc, false, step, std::span<const uint8_t>(data.data(), size));
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_NE(message(5, 3, "32FC1", 20, 60).find("size 5 x 3"), std::string::npos);
  EXPECT_NE(message(4, 3, "rgb8", 16, 48).find("encoding 'rgb8'"), std::string::npos);
  EXPECT_NE(message(4, 3, "32FC1", 12, 48).find("step 12"), std::string::npos);
  EXPECT_NE(message(4, 3, "32FC1", 16, 47).find("cut short"), std::string::npos);
  EXPECT_EQ(message(4, 3, "16UC1", 8, 24), "no error");
  for (const auto& m : {message(5, 3, "32FC1", 20, 60), message(4, 3, "32FC1", 16, 1)})
    EXPECT_EQ(m.find('\n'), std::string::npos);
}

TEST(FromLaserScan, NoReturnsAndTooCloseReturns) {
  const LaserScanner scanner{-1.0, 0.5, 5, 0.05, 8.0};
  const std::vector<float> ranges{kNaNf, kInff, 9.0f, 0.01f, 2.5f};
  const auto image = from_laser_scan(scanner, ranges);
  EXPECT_EQ(image.width, 5);
  EXPECT_EQ(image.height, 1);
  EXPECT_TRUE(std::isnan(image.value[0]));
  EXPECT_TRUE(std::isnan(image.value[1]));
  EXPECT_TRUE(std::isnan(image.value[2]));
  EXPECT_FLOAT_EQ(image.value[3], 0.01f);  // below range_min stays: something that close
  EXPECT_FLOAT_EQ(image.value[4], 2.5f);
  const std::vector<float> short_scan{1.0f, 2.0f};
  EXPECT_THROW(from_laser_scan(scanner, short_scan), std::invalid_argument);
}

TEST(FromLaserScan, RenderedCircleGivesItsRadius) {
  // A scanner at the centre of a 128-gon wall of circumradius 3: every beam hits between the apothem and 3.
  const LaserScanner scanner{-135.0 * kDeg, 0.5 * kDeg, 541, 0.05, 8.0};
  const auto rendered = render::render(scanner, {test::cylinder_mesh(Vec3::Zero(), 3.0, -1.0, 1.0, 128)});
  const auto image = from_laser_scan(scanner, rendered.range.value);
  for (float r : image.value) {
    EXPECT_LE(r, 3.0f + 1e-5f);
    EXPECT_GE(r, 3.0f * std::cos(std::numbers::pi / 128) - 1e-5f);
  }
}

TEST(FromPointCloud, BinsToNearestBeamWithWrapAndNearestWins) {
  const Lidar lidar{-180.0 * kDeg, 1.0 * kDeg, 360, -15.0 * kDeg, 2.0 * kDeg, 16, 0.2, 10.0};
  auto point = [](double azimuth_deg, double elevation_deg, double distance) {
    const double a = azimuth_deg * kDeg, e = elevation_deg * kDeg;
    return Vec3(distance * std::cos(e) * std::cos(a), distance * std::cos(e) * std::sin(a), distance * std::sin(e));
  };
  Points3 points(8, 3);
  points.row(0) = point(179.7, 0.6, 4.0).transpose();   // nearer to -180° (column 0) than to 179° (359); row 8
  points.row(1) = point(179.4, 1.2, 5.0).transpose();   // column 359, row 8
  points.row(2) = point(10.2, -14.9, 3.0).transpose();  // column 190, row 0
  points.row(3) = point(10.4, -15.3, 2.0).transpose();  // nearer, same beam: wins
  points.row(4) = point(0.0, 17.0, 2.0).transpose();    // above the elevation grid: dropped
  points.row(5) << std::nan(""), 1.0, 1.0;              // NaN: ignored
  points.row(6) = point(-90.0, 0.0, 12.0).transpose();  // beyond range max: no return
  points.row(7) = point(-90.0, 0.0, 6.0).transpose();  // column 90, row 7 (elevation -1°) or 8 (+1°): 0° is half-way
  const auto image = from_point_cloud(lidar, points);
  auto at = [&](int u, int v) { return image.value[v * 360 + u]; };
  EXPECT_NEAR(at(0, 8), 4.0f, 1e-5);
  EXPECT_NEAR(at(359, 8), 5.0f, 1e-5);
  EXPECT_NEAR(at(190, 0), 2.0f, 1e-5);
  int finite = 0;
  for (float v : image.value) finite += std::isfinite(v);
  EXPECT_EQ(finite, 4);
  EXPECT_TRUE(std::isfinite(at(90, 7)) || std::isfinite(at(90, 8)));
}

TEST(FromPointCloud, PartialAzimuthGridDropsPointsOutsideIt) {
  const Lidar lidar{-45.0 * kDeg, 1.0 * kDeg, 91, 0.0, 1.0 * kDeg, 1, 0.2, 10.0};
  Points3 points(3, 3);
  points << 1.0, 0.0, 0.0, -1.0, 0.0, 0.0, std::cos(45.4 * kDeg), std::sin(45.4 * kDeg), 0.0;
  const auto image = from_point_cloud(lidar, points);
  EXPECT_NEAR(image.value[45], 1.0f, 1e-6);
  EXPECT_NEAR(image.value[90], 1.0f, 1e-6);  // 45.4° rounds to the last beam at 45°
  int finite = 0;
  for (float v : image.value) finite += std::isfinite(v);
  EXPECT_EQ(finite, 2);  // the point behind (180°) lies outside the grid
}

// Regression (fuzz_conversions, 2026-12-18, UBSan): a NaN elevation_min, or an increment so small that
// the projection overflows, gave a NaN row that passed the range check and was cast to an index.
TEST(FromPointCloud, NonFiniteModelAnglesAreRefusedAndOverflowingProjectionsAreNoBeam) {
  Points3 points(2, 3);
  points << 1.0, 0.0, 0.0, 0.0, 2.0, 0.1;
  const Lidar nan_elevation{-180.0 * kDeg, 10.0 * kDeg, 36, std::nan(""), 3.76e-37, 3, 0.2, 10.0};
  EXPECT_THROW(from_point_cloud(nan_elevation, points), std::invalid_argument);
  const Lidar tiny{-180.0 * kDeg, 1e-300, 36, -10.0 * kDeg, 1e-300, 3, 0.2, 10.0};
  const auto image = from_point_cloud(tiny, points);
  ASSERT_EQ(image.value.size(), 36u * 3u);
  for (float v : image.value) EXPECT_TRUE(std::isnan(v));  // no point maps to a beam of this grid
}

}  // namespace
}  // namespace closerange::sensor
