#pragma once
//! Sensor projection models (SPEC §1.3): one ray-based model for every depth sensor.
//! A sensor is a closed set of kinds held in a std::variant; each kind gives its rays,
//! projects a point of its frame onto its ray grid, and converts its ROS data into a
//! RangeImage. Models are plain values: const, thread-safe.
#include <closerange/core/types.hpp>

#include <optional>
#include <span>
#include <string>
#include <variant>
#include <vector>

namespace closerange::sensor {

//! Where a point of the sensor frame falls on the ray grid.
struct Projection {
  double u = 0.0;      //!< continuous column coordinate (pixel centres at integers)
  double v = 0.0;      //!< continuous row coordinate
  double value = 0.0;  //!< the quantity a RangeImage stores for that point: z-depth (camera) or distance (scanners) [m]
};

//! Pinhole depth camera in its optical frame (z forward, x right, y down), ROS/OpenCV conventions:
//! pixel (u, v) looks along ((u − cx)/fx, (v − cy)/fy, 1) and its point is z times that vector.
struct DepthCamera {
  int width = 640;
  int height = 480;
  double fx = 0.0, fy = 0.0, cx = 0.0, cy = 0.0;  //!< [px]
  double range_min = 0.6;                         //!< z-depth [m]
  double range_max = 7.0;                         //!< z-depth [m]

  //! Intrinsics from opening angles [rad]: fx = (w/2)/tan(h/2), cx = (w − 1)/2, likewise y.
  static DepthCamera from_fov(int width, int height, double horizontal, double vertical, double range_min,
                              double range_max);
  int width_rays() const { return width; }
  int height_rays() const { return height; }
  //! Ray of pixel (u, v) such that point = value · ray (z component 1).
  Vec3 ray(int u, int v) const;
  //! Projection of a point in the optical frame; nullopt when z ≤ 0.
  std::optional<Projection> project(const Vec3& p_sensor) const;
};

//! Planar laser scanner in its frame (x forward, z up): beam k points at angle_min + k·increment about z from x.
struct LaserScanner {
  double angle_min = 0.0;        //!< [rad]
  double angle_increment = 0.0;  //!< [rad], > 0
  int count = 0;                 //!< beams: round((max − min)/increment) + 1
  double range_min = 0.05;       //!< along the beam [m]
  double range_max = 8.0;

  int width_rays() const { return count; }
  int height_rays() const { return 1; }
  Vec3 ray(int u, int v = 0) const;  //!< unit direction of beam u
  //! u = (atan2(y, x) − angle_min)/increment, v = elevation/increment (0 in the scan plane).
  std::optional<Projection> project(const Vec3& p_sensor) const;
};

//! Multi-beam spherical lidar in its frame (x forward, z up): azimuth about z from x,
//! elevation above the x-y plane. Ray (u, v): azimuth column u, elevation row v.
struct Lidar {
  double azimuth_min = 0.0, azimuth_increment = 0.0;  //!< [rad]
  int azimuth_count = 0;
  double elevation_min = 0.0, elevation_increment = 0.0;  //!< [rad]
  int elevation_count = 0;
  double range_min = 0.2;
  double range_max = 10.0;

  int width_rays() const { return azimuth_count; }
  int height_rays() const { return elevation_count; }
  Vec3 ray(int u, int v) const;                                   //!< unit direction
  std::optional<Projection> project(const Vec3& p_sensor) const;  //!< azimuth wraps at ±180°
};

using SensorModel = std::variant<DepthCamera, LaserScanner, Lidar>;

//! Most rays a sensor model may have (width × height): 2^24 (16.8 M; a 4K depth camera has 8.3 M).
inline constexpr long kMaxRays = 1L << 24;

//! What a sensor's ray grid measured: one value per ray, row-major (index = v·width + u).
//! value: z-depth (camera) or distance along the beam (scanners) [m]; NaN = no return.
//! A finite value below the model's range_min is a too-close return (SPEC §3.1).
struct RangeImage {
  int width = 0;
  int height = 0;
  std::vector<float> value;
};

//! Range noise: σ = s0 + s1·z + s2·z² [m]; free space along a ray ends k·σ before the measurement.
struct NoiseModel {
  double s0 = 0.0, s1 = 0.0, s2 = 0.0;
  double k = 3.0;
  double sigma(double range) const { return s0 + s1 * range + s2 * range * range; }
  double margin(double range) const { return k * sigma(range); }
};

//! What a ray without a return proves (SPEC §1.5).
enum class InvalidPolicy { unknown, free, obstacle };

//! A configured, mounted sensor.
struct Sensor {
  std::string name;
  SensorModel model;
  std::string frame;                                 //!< link it is mounted on
  Isometry3 T_frame_sensor = Isometry3::Identity();  //!< sensor frame in `frame`
  InvalidPolicy invalid = InvalidPolicy::unknown;
  NoiseModel noise;
  double timeout = 0.5;  //!< s
};

double range_min(const SensorModel& model);
double range_max(const SensorModel& model);
//! Whether a scanner's or lidar's beams wrap onto each other: (count − 1)·increment ≥ a full turn (the
//! classifiers bracket azimuths over one turn only; such a model is rejected). Never for a camera.
bool beams_wrap(const SensorModel& model);

// ---- ROS data -> RangeImage (one-line std::invalid_argument naming what is wrong) ----

//! REP 118 depth image: "32FC1" metres or "16UC1" millimetres; 0, NaN, ±inf invalid -> NaN.
//! Throws on a size that differs from the model, an unknown encoding or data cut short.
RangeImage from_depth_image(const DepthCamera& camera, int width, int height, const std::string& encoding,
                            bool is_bigendian, int step, std::span<const uint8_t> data);
//! sensor_msgs/LaserScan ranges; NaN, inf and values above range_max are no return (NaN).
//! Throws when the beam count or geometry disagrees with the model.
RangeImage from_laser_scan(const LaserScanner& scanner, std::span<const float> ranges);
//! Points of a PointCloud2 in the sensor frame (N, 3) [m], each binned to its nearest beam;
//! the nearest point wins a beam; NaN points ignored; beams without a point stay NaN.
RangeImage from_point_cloud(const Lidar& lidar, const Points3& points_sensor);

}  // namespace closerange::sensor
