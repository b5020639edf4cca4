#include <closerange/dist/separation.hpp>

#include <cmath>
#include <stdexcept>
#include <string>

namespace closerange::dist {
namespace {

void check(double value, const char* name, bool positive = false) {
  if (!std::isfinite(value) || value < 0.0 || (positive && value == 0.0)) {
    throw std::invalid_argument(std::string("separation: ") + name + " must be a finite " +
                                (positive ? "positive" : "non-negative") + " number (got " + std::to_string(value) +
                                ")");
  }
}

}  // namespace

SeparationResult separation(const SeparationConfig& config, const SeparationInput& input) {
  check(config.human_speed, "human_speed");
  check(config.reaction_time, "reaction_time");
  check(config.stopping_time, "stopping_time");
  if (config.stopping_distance) check(*config.stopping_distance, "stopping_distance");
  if (config.robot_deceleration) check(*config.robot_deceleration, "robot_deceleration", true);
  check(config.intrusion_distance, "intrusion_distance");
  check(config.sensor_uncertainty, "sensor_uncertainty");
  check(config.robot_uncertainty, "robot_uncertainty");
  check(config.min_speed_factor, "min_speed_factor");
  if (config.min_speed_factor > 1.0) throw std::invalid_argument("separation: min_speed_factor must be at most 1");
  check(input.resolution, "resolution", true);
  check(input.robot_speed, "robot_speed");
  if (input.distance && std::isnan(*input.distance)) throw std::invalid_argument("separation: distance is NaN");

  SeparationResult r;
  const double v_r = input.robot_speed;
  r.human_term = config.human_speed * (config.reaction_time + config.stopping_time);
  r.reaction_term = v_r * config.reaction_time;
  if (config.stopping_distance) {
    r.stopping_term = *config.stopping_distance;
  } else if (config.robot_deceleration) {
    r.stopping_term = v_r * v_r / (2.0 * *config.robot_deceleration);
  } else {
    r.stopping_term = v_r * config.stopping_time;
  }
  r.intrusion_distance = config.intrusion_distance;
  const double voxel_error = input.kind == DistanceKind::centres ? 0.5 * std::sqrt(3.0) * input.resolution : 0.0;
  r.human_uncertainty = config.sensor_uncertainty + voxel_error;
  r.robot_uncertainty = config.robot_uncertainty;
  const double A = r.human_term + r.intrusion_distance + r.human_uncertainty + r.robot_uncertainty;
  const double B = r.reaction_term + r.stopping_term;
  r.minimum_distance = A;
  r.protective_distance = A + B;
  r.distance = input.distance;
  if (!input.distance) {
    r.speed_factor = 1.0;
  } else {
    const double d = *input.distance;
    r.margin = d - r.protective_distance;
    if (d >= A + B) {
      r.speed_factor = 1.0;
    } else if (d < A) {
      r.speed_factor = 0.0;
    } else {
      r.speed_factor = B > 0.0 ? (d - A) / B : 1.0;  // B = 0 implies d ≥ A + B, handled above
    }
    if (r.speed_factor < config.min_speed_factor) r.speed_factor = 0.0;
  }
  r.allowed_speed = r.speed_factor * v_r;
  return r;
}

}  // namespace closerange::dist
