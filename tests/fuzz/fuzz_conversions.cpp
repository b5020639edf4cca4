//! libFuzzer harness: sensor data -> RangeImage (cpp/src/sensor/conversions.cpp). The input's
//! first bytes choose the conversion and the claimed sizes; the rest is the message data. Every
//! input must end in a RangeImage or std::invalid_argument: never a crash, a read past the data
//! (ASan) or undefined behaviour (UBSan).
#include <closerange/sensor/sensor.hpp>

#include <cstdint>
#include <cstring>
#include <span>
#include <stdexcept>
#include <string>

using namespace closerange;
using namespace closerange::sensor;

namespace {

struct Reader {
  const uint8_t* data;
  std::size_t size;
  template <class T>
  T take() {
    T value{};
    const std::size_t n = std::min(sizeof(T), size);
    std::memcpy(&value, data, n);
    data += n;
    size -= n;
    return value;
  }
};

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* bytes, std::size_t size) {
  Reader in{bytes, size};
  const uint8_t kind = in.take<uint8_t>() % 3;
  try {
    if (kind == 0) {  // depth image: claimed width, height, step, encoding, byte order
      const int width = in.take<uint16_t>() % 512, height = in.take<uint16_t>() % 512;
      const int step = in.take<int32_t>();
      const uint8_t flags = in.take<uint8_t>();
      static const char* const kEncodings[] = {"32FC1", "16UC1", "mono8", "", "32fc1"};
      DepthCamera camera;
      camera.width = (flags & 8) ? width : std::max(1, width);
      camera.height = (flags & 16) ? height : std::max(1, height);
      camera.fx = camera.fy = 100.0;
      camera.cx = camera.width / 2.0;
      camera.cy = camera.height / 2.0;
      camera.range_min = 0.1;
      camera.range_max = (flags & 32) ? 1e30 : 5.0;
      const RangeImage image = from_depth_image(camera, width, height, kEncodings[flags % 5], (flags & 64) != 0, step,
                                                std::span<const uint8_t>(in.data, in.size));
      if (image.value.size() != static_cast<std::size_t>(width) * height) __builtin_trap();
    } else if (kind == 1) {  // laser scan: the scanner's beams, the data as floats
      LaserScanner scanner;
      scanner.count = in.take<uint16_t>() % 4096;
      scanner.angle_min = in.take<float>();
      scanner.angle_increment = in.take<float>();
      scanner.range_min = 0.05;
      scanner.range_max = in.take<float>();
      std::vector<float> ranges(in.size / sizeof(float));
      if (!ranges.empty()) std::memcpy(ranges.data(), in.data, ranges.size() * sizeof(float));
      from_laser_scan(scanner, ranges);
    } else {  // point cloud: a lidar grid from the input, points from the rest (NaN, inf, anything)
      Lidar lidar;
      lidar.azimuth_count = in.take<uint16_t>() % 2048;
      lidar.elevation_count = in.take<uint8_t>() % 128;
      lidar.azimuth_min = in.take<float>();
      lidar.azimuth_increment = in.take<float>();
      lidar.elevation_min = in.take<float>();
      lidar.elevation_increment = in.take<float>();
      lidar.range_min = 0.1;
      lidar.range_max = in.take<float>();
      const std::size_t n = in.size / (3 * sizeof(double));
      Points3 points(static_cast<Eigen::Index>(n), 3);
      for (std::size_t i = 0; i < n; ++i)
        for (int a = 0; a < 3; ++a) points(static_cast<Eigen::Index>(i), a) = in.take<double>();
      const RangeImage image = from_point_cloud(lidar, points);
      if (image.value.size() != static_cast<std::size_t>(lidar.azimuth_count) * lidar.elevation_count) __builtin_trap();
    }
  } catch (const std::invalid_argument&) {
  }
  return 0;
}
