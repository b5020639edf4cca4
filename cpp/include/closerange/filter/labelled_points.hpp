#pragma once
//! A self-filtered sensor frame as points in B with their labels (pictures, recordings).
#include <closerange/core/types.hpp>
#include <closerange/filter/ray_labels.hpp>
#include <closerange/sensor/sensor.hpp>

#include <vector>

namespace closerange::filter {

//! The measured points of a frame: points_base (N, 3) [m] in B, label (N,) per point.
struct LabelledPoints {
  Points3 points_base = Points3(0, 3);
  std::vector<RayLabel> label;
};

//! Every ray of `rays` with a finite value, as the point T_base_sensor · (value · ray(u, v)) and
//! its label, in row-major ray order (v, then u). Rays without a return (NaN) are left out.
//! Throws std::invalid_argument when the rays' size is not the model's.
LabelledPoints labelled_points(const sensor::SensorModel& model, const Isometry3& T_base_sensor,
                               const LabelledRays& rays);

}  // namespace closerange::filter
