#pragma once
//! What the self filter says of every ray of a sensor frame (SPEC §1.4): the value struct
//! the per-sensor sets are computed from.
#include <closerange/sensor/sensor.hpp>

#include <cstdint>
#include <vector>

namespace closerange::filter {

enum class RayLabel : uint8_t {
  none = 0,      //!< no return (NaN, above range max, 0 in a depth image): the sensor's `invalid` policy applies
  obstacle = 1,  //!< measured point outside the padded robot
  robot = 2,     //!< measured point within `padding` of the robot's collision geometry
  floor = 3,     //!< point less than floor.margin above the floor: ends the ray, no P/O, hides nothing as free
};

//! A sensor frame after the self filter. Invariant: range.value.size() == label.size().
//! range.value holds what the later stages use: the measurement, with a too-close return
//! (below range min) moved to range min (SPEC §3.1); NaN for rays labelled none.
struct LabelledRays {
  sensor::RangeImage range;
  std::vector<RayLabel> label;
};

}  // namespace closerange::filter
