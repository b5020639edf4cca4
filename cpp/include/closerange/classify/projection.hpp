#pragma once
//! Fast path of the per-sensor sets: projection into depth space (SPEC §1.5).
//!
//! Every voxel of the field of view's bounding cells is projected (its 8 corners, shared between neighbours)
//! onto the ray grid; the bracketing rectangle of rays [floor(u_min), ceil(u_max)] × [floor(v_min), ceil(v_max)]
//! holds every ray that crosses the voxel. Per-pixel free ends f (see sensor_sets.hpp), floored to whole
//! millimetres, are kept per hidden kind in square min sparse tables, so a rectangle query costs a few lookups.
//!   O (R, U): the min f of obstacle (robot, unknown) rays over the rectangle is ≤ the voxel's far value
//!             (z_far for cameras, the farthest corner's distance for scanners) — a superset.
//!   F strict: the rectangle lies inside the grid, the voxel inside [range_min, range_max], the min f of all
//!             rays of the rectangle exceeds the far value, and the ray nearest the voxel's projected centre
//!             crosses it (so that no voxel between rays is certified). Planar lasers: never.
//!   F paper:  not O, R, U, and one ray of the rectangle crosses the voxel inside the range.
//! A camera voxel with a corner at z ≤ 0 crosses the camera plane: its rectangle is the whole image and it is
//! never free. A scanner voxel close to the z axis (within its half diagonal) spans all azimuths.
//! An upright lidar (its z axis B's z axis exactly, as on a mast and under odometry) goes column by column instead:
//! a voxel's azimuths depend on its (x, y) column only, its elevation rows on that column's distances from the axis
//! and its z (found against tan thresholds, no atan2 per voxel); its sets contain the hierarchy's O, R, U, V and
//! its F lies in the hierarchy's F (in the benchmark's scene they are equal).
//! Cost: proportional to the voxels of the field of view's bounding box, plus O(W·H·log) for the tables.
//! Thread safety: a pure function.
#include <closerange/classify/sensor_sets.hpp>

namespace closerange::classify {

SensorSets classify_projection(const Lattice& lattice, const sensor::Sensor& sensor, const Isometry3& T_base_sensor,
                               const filter::LabelledRays& rays, const Config& config = {});

}  // namespace closerange::classify
