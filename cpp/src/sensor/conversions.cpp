//! ROS data -> RangeImage (SPEC §1.3): REP 118 depth images, LaserScan ranges, PointCloud2 points.
#include <closerange/sensor/sensor.hpp>

#include <bit>
#include <cmath>
#include <cstring>
#include <limits>
#include <numbers>
#include <stdexcept>
#include <string>

namespace closerange::sensor {
namespace {

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();

template <class T>
T read_value(const uint8_t* p, bool swap) {
  T value;
  if (!swap) {
    std::memcpy(&value, p, sizeof(T));
    return value;
  }
  uint8_t bytes[sizeof(T)];
  for (std::size_t k = 0; k < sizeof(T); ++k) bytes[k] = p[sizeof(T) - 1 - k];
  std::memcpy(&value, bytes, sizeof(T));
  return value;
}

std::string size_text(int width, int height) { return std::to_string(width) + " x " + std::to_string(height); }

}  // namespace

RangeImage from_depth_image(const DepthCamera& camera, int width, int height, const std::string& encoding,
                            bool is_bigendian, int step, std::span<const uint8_t> data) {
  if (width != camera.width || height != camera.height) {
    throw std::invalid_argument("depth image: size " + size_text(width, height) + " differs from the camera's " +
                                size_text(camera.width, camera.height));
  }
  int bytes = 0;
  if (encoding == "32FC1") {
    bytes = 4;
  } else if (encoding == "16UC1") {
    bytes = 2;
  } else {
    throw std::invalid_argument("depth image: unknown encoding '" + encoding + "' (expected 32FC1 or 16UC1)");
  }
  if (step < width * bytes) {
    throw std::invalid_argument("depth image: step " + std::to_string(step) + " is less than width x " +
                                std::to_string(bytes) + " bytes = " + std::to_string(width * bytes));
  }
  const std::size_t needed = static_cast<std::size_t>(step) * static_cast<std::size_t>(height);
  if (data.size() < needed) {
    throw std::invalid_argument("depth image: data cut short: " + std::to_string(data.size()) +
                                " bytes, step x height = " + std::to_string(needed));
  }
  const bool swap = is_bigendian != (std::endian::native == std::endian::big);
  RangeImage image;
  image.width = width;
  image.height = height;
  image.value.resize(static_cast<std::size_t>(width) * height);
  const auto range_max = static_cast<float>(camera.range_max);
  for (int v = 0; v < height; ++v) {
    const uint8_t* row = data.data() + static_cast<std::size_t>(v) * step;
    float* out = image.value.data() + static_cast<std::size_t>(v) * width;
    if (bytes == 4) {
      for (int u = 0; u < width; ++u) {
        const float z = read_value<float>(row + 4 * u, swap);
        // 0, NaN, ±inf, negative and above range max are no return.
        out[u] = (std::isfinite(z) && z > 0.0f && z <= range_max) ? z : kNaN;
      }
    } else {
      for (int u = 0; u < width; ++u) {
        const uint16_t mm = read_value<uint16_t>(row + 2 * u, swap);
        const float z = static_cast<float>(mm) * 0.001f;
        out[u] = (mm != 0 && z <= range_max) ? z : kNaN;
      }
    }
  }
  return image;
}

RangeImage from_laser_scan(const LaserScanner& scanner, std::span<const float> ranges) {
  if (static_cast<long>(ranges.size()) != scanner.count) {
    throw std::invalid_argument("laser scan: " + std::to_string(ranges.size()) + " ranges but the scanner has " +
                                std::to_string(scanner.count) + " beams");
  }
  RangeImage image;
  image.width = scanner.count;
  image.height = 1;
  image.value.resize(ranges.size());
  const auto range_max = static_cast<float>(scanner.range_max);
  for (std::size_t i = 0; i < ranges.size(); ++i) {
    const float r = ranges[i];
    // NaN, ±inf, negative and above range max: no return; below range min stays (a too-close return).
    image.value[i] = (std::isfinite(r) && r >= 0.0f && r <= range_max) ? r : kNaN;
  }
  return image;
}

RangeImage from_point_cloud(const Lidar& lidar, const Points3& points_sensor) {
  if (lidar.azimuth_count <= 0 || lidar.elevation_count <= 0 || !(lidar.azimuth_increment > 0.0) ||
      !(lidar.elevation_increment > 0.0)) {
    throw std::invalid_argument("point cloud: the lidar model has no beams (counts and increments must be > 0)");
  }
  if (!std::isfinite(lidar.azimuth_min) || !std::isfinite(lidar.elevation_min) ||
      !std::isfinite(lidar.azimuth_increment) || !std::isfinite(lidar.elevation_increment)) {
    throw std::invalid_argument("point cloud: the lidar model's angles must be finite");
  }
  RangeImage image;
  image.width = lidar.azimuth_count;
  image.height = lidar.elevation_count;
  image.value.assign(static_cast<std::size_t>(image.width) * image.height, std::numeric_limits<float>::infinity());
  const double turn = 2.0 * std::numbers::pi / lidar.azimuth_increment;  // columns per full turn
  const double last = lidar.azimuth_count - 1;
  const auto range_max = static_cast<float>(lidar.range_max);
  for (Eigen::Index i = 0; i < points_sensor.rows(); ++i) {
    const Vec3 p = points_sensor.row(i).transpose();
    if (!p.allFinite()) continue;
    const auto projection = lidar.project(p);  // u in [0, turn): azimuth from azimuth_min, wrapped
    if (!projection) continue;
    const double row = std::round(projection->v);
    // NaN-safe: a projection that is not a number (a tiny increment overflowing) is no beam.
    if (!(row >= 0.0 && row < lidar.elevation_count) || !std::isfinite(projection->u)) continue;
    // Nearest beam in azimuth: column round(u), or across the wrap the first column.
    double column = std::round(projection->u);
    if (projection->u > last + 0.5 || column > last) {
      const double to_last = projection->u - last;
      const double to_first = turn - projection->u;
      if (std::min(to_last, to_first) > 0.5 + 1e-9) continue;  // outside a partial azimuth grid
      column = to_first < to_last ? 0.0 : last;
    }
    const float distance = static_cast<float>(projection->value);
    if (!(distance <= range_max)) continue;
    float& slot = image.value[static_cast<std::size_t>(row) * image.width + static_cast<std::size_t>(column)];
    slot = std::min(slot, distance);
  }
  for (auto& value : image.value)
    if (value == std::numeric_limits<float>::infinity()) value = kNaN;
  return image;
}

}  // namespace closerange::sensor
