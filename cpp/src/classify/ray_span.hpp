#pragma once
#include <vector>
//! Private: the per-ray semantics both methods share (see closerange/classify/sensor_sets.hpp).
#include <closerange/classify/sensor_sets.hpp>

#include <cmath>
#include <limits>

//! Compiles a hot loop twice, for AVX2 and the baseline, chosen at load time (GCC on x86-64). AVX2 without FMA:
//! the same IEEE operations in the same order, so both clones give bit for bit the same results. No trapping
//! math lets floor and the double → int conversions vectorise; it changes no value (only which FP exception
//! flags may be raised, which nothing here reads).
#if defined(__GNUC__) && !defined(__clang__) && defined(__x86_64__) && !defined(__SANITIZE_ADDRESS__)
#define CLOSERANGE_SIMD_CLONES __attribute__((target_clones("avx2", "default"), optimize("no-trapping-math")))
#else
#define CLOSERANGE_SIMD_CLONES
#endif

namespace closerange::classify::detail {

enum class Hidden : uint8_t { obstacle = 0, robot = 1, unknown = 2 };

//! A ray's free extent [range_min, free_end) and hidden part [free_end, hidden_end] of kind `hidden`.
struct RaySpan {
  double free_end = 0.0;
  double hidden_end = std::numeric_limits<double>::infinity();
  Hidden hidden = Hidden::unknown;
  bool obstacle_point = false;  //!< the ray measured an obstacle point at `value` (goes into P)
  double value = 0.0;           //!< the measured value used (after clamping to range_min)
};

inline RaySpan ray_span(filter::RayLabel label, float raw, double range_min, double range_max,
                        sensor::InvalidPolicy policy, const sensor::NoiseModel& noise) {
  constexpr double kInf = std::numeric_limits<double>::infinity();
  RaySpan span;
  const bool measured = label != filter::RayLabel::none && std::isfinite(raw) && raw <= range_max;
  if (measured) {
    const double m = std::max<double>(raw, range_min);
    span.value = m;
    span.free_end = m - noise.margin(m);
    span.hidden_end = kInf;
    switch (label) {
      case filter::RayLabel::obstacle:
        span.hidden = Hidden::obstacle;
        span.obstacle_point = true;
        break;
      case filter::RayLabel::robot:
        span.hidden = Hidden::robot;
        break;
      default:
        span.hidden = Hidden::unknown;
        break;  // floor: hides, proves nothing free behind
    }
    return span;
  }
  switch (policy) {
    case sensor::InvalidPolicy::unknown:
      span.free_end = range_min, span.hidden = Hidden::unknown, span.hidden_end = range_max;
      break;
    case sensor::InvalidPolicy::free:
      span.free_end = range_max - noise.margin(range_max), span.hidden = Hidden::unknown, span.hidden_end = range_max;
      break;
    case sensor::InvalidPolicy::obstacle:
      span.free_end = range_min, span.hidden = Hidden::obstacle, span.hidden_end = kInf;
      break;
  }
  return span;
}

//! Ray of grid cell (u, v) in the sensor frame such that the point of value t is t · ray.
inline Vec3 ray_direction(const sensor::SensorModel& model, int u, int v) {
  return std::visit([&](const auto& m) { return m.ray(u, v); }, model);
}

//! Validates sizes; throws std::invalid_argument naming the field.
void validate(const Lattice& lattice, const sensor::Sensor& sensor, const Isometry3& T_base_sensor,
              const filter::LabelledRays& rays, const Config& config);

//! The parameter interval [t0, t1] where origin + t·dir lies inside `box`; false when it misses.
bool clip_to_box(const Vec3& origin, const Vec3& dir, const Box& box, double& t0, double& t1);

//! The largest distance from `p` to a corner of `box` (the early range cut of SPEC §1.5).
double max_corner_distance(const Vec3& p, const Box& box);

//! The obstacle points of a frame that may lie in the box, pose aside: finite returns within range_max.
struct ObstaclePoints {
  std::vector<uint32_t> ray;        //!< v·width + u, ascending
  std::vector<double> value;        //!< the value used, clamped to range_min
  std::vector<uint32_t> row_begin;  //!< the points of row v are [row_begin[v], row_begin[v + 1])
};

ObstaclePoints obstacle_points(const sensor::Sensor& sensor, const filter::LabelledRays& rays);

//! The Lattice::index of every point of rays `ray` (grid of `width` columns, rows by `row_begin`) with values
//! `value` inside the box, at the pose `T_base_sensor`; points beyond the box dropped by range first, then by cell.
std::vector<std::size_t> bin_points(const Lattice& lattice, const sensor::Sensor& sensor,
                                    const Isometry3& T_base_sensor, int width, std::span<const uint32_t> ray,
                                    std::span<const double> value, std::span<const uint32_t> row_begin);

//! The Lattice::index of every obstacle point of `rays` inside the box (exact; repeats allowed), dropping points
//! beyond the box by range first, then by cell.
std::vector<std::size_t> obstacle_cells(const Lattice& lattice, const sensor::Sensor& sensor,
                                        const Isometry3& T_base_sensor, const filter::LabelledRays& rays);

//! P: bins the obstacle points of `rays` (exact), dropping points beyond the box by range first, then by cell,
//! and cells outside `restrict_to` when it is not empty.
void bin_obstacle_points(const Lattice& lattice, const sensor::Sensor& sensor, const Isometry3& T_base_sensor,
                         const filter::LabelledRays& rays, std::span<const uint8_t> restrict_to, VoxelMask& P);

//! compute_sensor_sets(prepared, config) by the node hierarchy whatever the sensor (an upright lidar otherwise goes
//! column by column), every corner's azimuth computed (an upright scanner's otherwise shared along z): the reference
//! that the lidar's columns and the upright laser's shared azimuths are tested against.
SensorSets compute_sensor_sets_by_nodes(const PreparedRays& prepared, const Config& config);

//! compute_sensor_sets_by_nodes with no node settled whole: every voxel classified on its own footprint (the
//! reference that settle_node's whole-node verdicts, a camera's leaves tried whole among them, are tested against).
SensorSets compute_sensor_sets_by_voxels(const PreparedRays& prepared, const Config& config);

//! compute_sensor_sets(prepared, config) with no node or block settled whole and no voxel decided by its block's
//! lanes: a lidar in any pose but upright classifies every voxel on its own in classify_lidar_voxels (the reference
//! that the blocks' whole verdicts and bounds are tested against, bit for bit).
SensorSets compute_sensor_sets_unsettled(const PreparedRays& prepared, const Config& config);

//! Throws std::invalid_argument naming the field when config.restrict_to or config.restrict_bits has another size
//! than the lattice, or both are given.
void validate_restriction(const Lattice& lattice, const sensor::Sensor& sensor, const Config& config);

//! Intersects every set with config.restrict_to or config.restrict_bits when one is given.
void apply_restriction(const Config& config, SensorSets& sets);

}  // namespace closerange::classify::detail
