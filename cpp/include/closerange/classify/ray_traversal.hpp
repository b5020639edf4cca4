#pragma once
//! Reference per-sensor sets: per-ray voxel traversal with octomap::OcTree::computeRayKeys, as in the paper.
//!
//! Each ray is clipped to the box; computeRayKeys gives the keys from its start (range_min) to its free end f
//! (free candidates, end excluded) and from f on to the end of its hidden part (box exit or range_max, end
//! included). O / R / U = union of the hidden keys of each kind; V = keys of [range_min, range_max];
//! F = free candidates \ (O ∪ R ∪ U), whatever `free_space` says.
//!
//! This is NOT conservative for free space: a voxel that one ray crosses and that an object between the rays
//! could occupy is still called free (ray aliasing, worse at long range), and a voxel no ray crosses is never
//! free. That is why its F is the superset that the projection's F must be contained in, while its O, R, U
//! must be contained in the projection's. Cost: rays × cells per ray. Thread safety: a pure function.
#include <closerange/classify/sensor_sets.hpp>

namespace closerange::classify {

SensorSets classify_traversal(const Lattice& lattice, const sensor::Sensor& sensor, const Isometry3& T_base_sensor,
                              const filter::LabelledRays& rays, const Config& config = {});

}  // namespace closerange::classify
