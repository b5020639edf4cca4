#include <nanobind/stl/optional.h>
#include <nanobind/stl/string.h>
#include <nanobind/stl/variant.h>
#include <closerange/sensor/sensor.hpp>

#include <cmath>
#include <limits>

#include "bindings.hpp"
#include "convert.hpp"
#include "render_convert.hpp"

namespace closerange::python {
namespace {

using namespace closerange::sensor;
using Points3Ref = Eigen::Ref<const Points3>;

//! (H, W, 3) float64 ray directions of a model (cameras: z = 1; scanners: unit).
template <class Model>
nb::ndarray<nb::numpy, double> rays_array(const Model& model) {
  const int w = model.width_rays(), h = model.height_rays();
  std::vector<double> out(static_cast<std::size_t>(w) * h * 3);
  for (int v = 0; v < h; ++v)
    for (int u = 0; u < w; ++u) {
      const Vec3 r = model.ray(u, v);
      for (int k = 0; k < 3; ++k) out[(static_cast<std::size_t>(v) * w + u) * 3 + k] = r[k];
    }
  return to_numpy(std::move(out), {static_cast<std::size_t>(h), static_cast<std::size_t>(w), 3});
}

//! (N, 3) float64 (u, v, value) per point; NaN rows where a point does not project.
template <class Model>
nb::ndarray<nb::numpy, double> project_array(const Model& model, const Points3Ref& points) {
  std::vector<double> out(static_cast<std::size_t>(points.rows()) * 3, std::numeric_limits<double>::quiet_NaN());
  for (Eigen::Index i = 0; i < points.rows(); ++i)
    if (const auto p = model.project(points.row(i).transpose())) {
      out[3 * i] = p->u;
      out[3 * i + 1] = p->v;
      out[3 * i + 2] = p->value;
    }
  return to_numpy(std::move(out), {static_cast<std::size_t>(points.rows()), 3});
}

nb::ndarray<nb::numpy, float> range_array(RangeImage&& image) {
  const auto h = static_cast<std::size_t>(image.height), w = static_cast<std::size_t>(image.width);
  return to_numpy(std::move(image.value), {h, w});
}

template <class Class>
void bind_common(Class& c) {
  using Model = typename Class::Type;
  c.def_prop_ro("width_rays", &Model::width_rays, "columns of the ray grid")
      .def_prop_ro("height_rays", &Model::height_rays, "rows of the ray grid")
      .def_rw("range_min", &Model::range_min, "[m] (cameras: z-depth; scanners: along the beam)")
      .def_rw("range_max", &Model::range_max, "[m]")
      .def("rays", &rays_array<Model>,
           "(H, W, 3) float64 ray directions in the sensor frame (cameras: z = 1; scanners: unit)")
      .def("project", &project_array<Model>, nb::arg("points"),
           "points (N, 3) [m] in the sensor frame -> (N, 3) float64 (u, v, value); NaN rows where not projectable");
}

}  // namespace

void bind_sensor(nb::module_& m) {
  auto camera =
      nb::class_<DepthCamera>(m, "DepthCamera", "Pinhole depth camera, optical frame (z forward, x right, y down).");
  camera.def(nb::init<>())
      .def(
          "__init__",
          [](DepthCamera* self, int width, int height, double fx, double fy, double cx, double cy, double range_min,
             double range_max) { new (self) DepthCamera{width, height, fx, fy, cx, cy, range_min, range_max}; },
          nb::arg("width"), nb::arg("height"), nb::arg("fx"), nb::arg("fy"), nb::arg("cx"), nb::arg("cy"),
          nb::arg("range_min"), nb::arg("range_max"), "Intrinsics [px]; range bounds the z-depth [m].")
      .def_static("from_fov", &DepthCamera::from_fov, nb::arg("width"), nb::arg("height"), nb::arg("horizontal_rad"),
                  nb::arg("vertical_rad"), nb::arg("range_min"), nb::arg("range_max"),
                  "Intrinsics from opening angles [rad]: fx = (w/2)/tan(h/2), cx = (w − 1)/2.")
      .def_rw("width", &DepthCamera::width)
      .def_rw("height", &DepthCamera::height)
      .def_rw("fx", &DepthCamera::fx)
      .def_rw("fy", &DepthCamera::fy)
      .def_rw("cx", &DepthCamera::cx)
      .def_rw("cy", &DepthCamera::cy);
  bind_common(camera);

  auto scanner = nb::class_<LaserScanner>(m, "LaserScanner",
                                          "Planar laser scanner (x forward, z up); beam k at angle_min + k·increment.");
  scanner
      .def(
          "__init__",
          [](LaserScanner* self, double angle_min, double angle_increment, int count, double range_min,
             double range_max) {
            new (self) LaserScanner{angle_min, angle_increment, count, range_min, range_max};
          },
          nb::arg("angle_min"), nb::arg("angle_increment"), nb::arg("count"), nb::arg("range_min"),
          nb::arg("range_max"), "Angles [rad], ranges along the beam [m].")
      .def_rw("angle_min", &LaserScanner::angle_min)
      .def_rw("angle_increment", &LaserScanner::angle_increment)
      .def_rw("count", &LaserScanner::count);
  bind_common(scanner);

  auto lidar =
      nb::class_<Lidar>(m, "Lidar", "Multi-beam spherical lidar (x forward, z up): azimuth columns × elevation rows.");
  lidar
      .def(
          "__init__",
          [](Lidar* self, double azimuth_min, double azimuth_increment, int azimuth_count, double elevation_min,
             double elevation_increment, int elevation_count, double range_min, double range_max) {
            new (self) Lidar{azimuth_min,         azimuth_increment, azimuth_count, elevation_min,
                             elevation_increment, elevation_count,   range_min,     range_max};
          },
          nb::arg("azimuth_min"), nb::arg("azimuth_increment"), nb::arg("azimuth_count"), nb::arg("elevation_min"),
          nb::arg("elevation_increment"), nb::arg("elevation_count"), nb::arg("range_min"), nb::arg("range_max"),
          "Angles [rad], ranges along the beam [m].")
      .def_rw("azimuth_min", &Lidar::azimuth_min)
      .def_rw("azimuth_increment", &Lidar::azimuth_increment)
      .def_rw("azimuth_count", &Lidar::azimuth_count)
      .def_rw("elevation_min", &Lidar::elevation_min)
      .def_rw("elevation_increment", &Lidar::elevation_increment)
      .def_rw("elevation_count", &Lidar::elevation_count);
  bind_common(lidar);

  nb::enum_<InvalidPolicy>(m, "InvalidPolicy", "What a ray without a return proves (SPEC §3.1 `invalid`).")
      .value("unknown", InvalidPolicy::unknown)
      .value("free", InvalidPolicy::free)
      .value("obstacle", InvalidPolicy::obstacle);

  nb::class_<NoiseModel>(m, "NoiseModel", "σ = s0 + s1·z + s2·z² [m]; free space ends k·σ short of a return.")
      .def(nb::init<double, double, double, double>(), nb::arg("s0") = 0.0, nb::arg("s1") = 0.0, nb::arg("s2") = 0.0,
           nb::arg("k") = 3.0)
      .def_rw("s0", &NoiseModel::s0)
      .def_rw("s1", &NoiseModel::s1)
      .def_rw("s2", &NoiseModel::s2)
      .def_rw("k", &NoiseModel::k)
      .def("sigma", &NoiseModel::sigma, nb::arg("range"));

  nb::class_<Sensor>(m, "Sensor", "A mounted sensor: its model, the link it is on and its pose there.")
      .def(
          "__init__",
          [](Sensor* self, const std::string& name, const SensorModel& model, const std::string& frame,
             const Eigen::Matrix4d& T_frame_sensor, InvalidPolicy invalid, const NoiseModel& noise, double timeout) {
            new (self)
                Sensor{name, model, frame, to_isometry(T_frame_sensor, "T_frame_sensor"), invalid, noise, timeout};
          },
          nb::arg("name"), nb::arg("model"), nb::arg("frame"), nb::arg("T_frame_sensor"),
          nb::arg("invalid") = InvalidPolicy::unknown, nb::arg("noise") = NoiseModel{}, nb::arg("timeout") = 0.5,
          "model: DepthCamera | LaserScanner | Lidar; T_frame_sensor (4, 4): the sensor frame in `frame`; timeout [s]")
      .def_rw("name", &Sensor::name)
      .def_rw("model", &Sensor::model)
      .def_rw("frame", &Sensor::frame)
      .def_prop_rw(
          "T_frame_sensor", [](const Sensor& s) { return to_matrix(s.T_frame_sensor); },
          [](Sensor& s, const Eigen::Matrix4d& T) { s.T_frame_sensor = to_isometry(T, "T_frame_sensor"); },
          "(4, 4) float64")
      .def_rw("invalid", &Sensor::invalid)
      .def_rw("noise", &Sensor::noise)
      .def_rw("timeout", &Sensor::timeout, "[s]");

  m.def(
      "depth_image_to_range",
      [](const DepthCamera& model, int width, int height, const std::string& encoding, bool is_bigendian, int step,
         nb::bytes data) {
        const std::span<const uint8_t> bytes(static_cast<const uint8_t*>(data.data()), data.size());
        return range_array(from_depth_image(model, width, height, encoding, is_bigendian, step, bytes));
      },
      nb::arg("camera"), nb::arg("width"), nb::arg("height"), nb::arg("encoding"), nb::arg("is_bigendian"),
      nb::arg("step"), nb::arg("data"),
      "REP 118 depth image (32FC1 m or 16UC1 mm) -> (H, W) float32 z-depth [m], NaN = no return. "
      "ValueError for a wrong size, unknown encoding or data cut short.");
  m.def(
      "laser_scan_to_range",
      [](const LaserScanner& model, nb::ndarray<const float, nb::ndim<1>, nb::c_contig, nb::device::cpu> ranges) {
        return range_array(from_laser_scan(model, std::span<const float>(ranges.data(), ranges.shape(0))));
      },
      nb::arg("scanner"), nb::arg("ranges"),
      "LaserScan ranges (N,) float32 [m] -> (1, N) float32; NaN, inf, above range_max -> NaN.");
  m.def(
      "point_cloud_to_range",
      [](const Lidar& model, const Points3Ref& points) { return range_array(from_point_cloud(model, points)); },
      nb::arg("lidar"), nb::arg("points"),
      "Points (N, 3) [m] in the lidar frame -> (H, W) float32 distance, nearest point per beam, NaN = none.");
}

}  // namespace closerange::python
