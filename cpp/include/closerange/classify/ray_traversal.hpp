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

//! What OctoMap's own insertPointCloud made of one frame (the benchmark's baseline).
struct OctomapInsertion {
  std::size_t points = 0;           //!< points inserted (the frame's obstacle and floor points inside the box)
  std::size_t nodes = 0;            //!< nodes of the resulting tree
  std::size_t occupied_leaves = 0;  //!< leaves OctoMap calls occupied
};

//! What a user would run instead of this stage: a fresh octomap::OcTree at the lattice's resolution and
//! OcTree::insertPointCloud (per-ray traversal with log-odds updates, as MoveIt's occupancy monitor does) of
//! the self-filtered frame's measured points — obstacle and floor rays, robot rays dropped — in B, limited to
//! the box, from the sensor origin. No sets come out of it: it exists so that the benchmark can time OctoMap
//! on the same frames, side by side. Throws std::invalid_argument as compute_sensor_sets does.
OctomapInsertion octomap_insert_point_cloud(const Lattice& lattice, const sensor::Sensor& sensor,
                                            const Isometry3& T_base_sensor, const filter::LabelledRays& rays);

}  // namespace closerange::classify
