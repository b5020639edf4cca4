#include <closerange/filter/labelled_points.hpp>

#include <cmath>
#include <stdexcept>
#include <string>
#include <utility>
#include <variant>

namespace closerange::filter {

LabelledPoints labelled_points(const sensor::SensorModel& model, const Isometry3& T_base_sensor,
                               const LabelledRays& rays) {
  const int width = rays.range.width, height = rays.range.height;
  const auto [model_width, model_height] = std::visit(
      [](const auto& m) {
        return std::pair{m.width_rays(), m.height_rays()};
      },
      model);
  const auto cells = static_cast<std::size_t>(width) * static_cast<std::size_t>(height);
  if (width != model_width || height != model_height || rays.range.value.size() != cells ||
      rays.label.size() != cells) {
    throw std::invalid_argument("labelled_points: the rays are " + std::to_string(width) + "x" +
                                std::to_string(height) + ", the sensor model " + std::to_string(model_width) + "x" +
                                std::to_string(model_height));
  }
  std::size_t finite = 0;
  for (const float value : rays.range.value) finite += std::isfinite(value) ? 1 : 0;
  LabelledPoints out;
  out.points_base.resize(static_cast<Eigen::Index>(finite), 3);
  out.label.reserve(finite);
  Eigen::Index row = 0;
  for (int v = 0; v < height; ++v) {
    for (int u = 0; u < width; ++u) {
      const std::size_t i = static_cast<std::size_t>(v) * static_cast<std::size_t>(width) + static_cast<std::size_t>(u);
      const float value = rays.range.value[i];
      if (!std::isfinite(value)) continue;
      const Vec3 ray = std::visit([&](const auto& m) { return m.ray(u, v); }, model);
      out.points_base.row(row++) = (T_base_sensor * (static_cast<double>(value) * ray)).transpose();
      out.label.push_back(rays.label[i]);
    }
  }
  return out;
}

}  // namespace closerange::filter
