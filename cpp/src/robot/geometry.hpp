#pragma once
//! Robot-stage internals: primitive tessellation, mesh files, surface sampling.
#include <closerange/core/types.hpp>

#include <cstdint>
#include <filesystem>

namespace closerange::robot {

//! Box of size (sx, sy, sz) centred at the origin: 8 vertices, 12 triangles (exact).
TriangleMesh box_mesh(const Vec3& size);

//! Cylinder of radius r and length l along z centred at the origin, `segments` around.
//! Conservative: the vertices sit at r / cos(π / segments), so the prism contains the cylinder
//! (its side faces touch it) and no vertex is more than r·(1 / cos(π / segments) − 1) outside.
TriangleMesh cylinder_mesh(double radius, double length, int segments = 32);

//! Sphere of radius r at the origin as an icosphere (`subdivisions` = 2: 162 vertices, 320 faces).
//! Conservative: scaled so that every face plane is at least r from the centre, hence the
//! convex polyhedron contains the sphere; its vertices are at most ~1.6 % of r outside (2 subdivisions).
TriangleMesh sphere_mesh(double radius, int subdivisions = 2);

//! Triangles of a mesh file (STL, DAE, OBJ, anything assimp reads), node transforms applied,
//! a DAE up_axis ignored, vertices at identical positions merged, each vertex scaled by `scale`.
//! Throws std::runtime_error naming the file when it is missing or unreadable.
TriangleMesh load_mesh_file(const std::filesystem::path& file, const Vec3& scale);

//! Hard limits of a collision mesh file, checked before any of it is read into memory: 512 MB
//! of file, 10 M triangles (a collision mesh has thousands; millions are unprocessed CAD).
inline constexpr std::uintmax_t kMaxMeshBytes = std::uintmax_t{512} << 20;
inline constexpr std::size_t kMaxMeshFaces = 10'000'000;

//! Throws std::runtime_error naming `file` when its size or what it claims to hold exceeds the
//! limits above or the bytes it has: a binary STL's triangle count (50 bytes each), a COLLADA
//! file's count="N" attributes (its readers reserve N values up front).
void check_mesh_claims(const std::filesystem::path& file);

//! Surface sample points about `spacing` apart: dense area-weighted low-discrepancy candidates
//! (the mesh's vertices first), thinned greedily so that no two kept points are closer than
//! `spacing`. Every candidate lies within `spacing` of a kept point. Deterministic.
Points3 sample_surface(const TriangleMesh& mesh, double spacing);

}  // namespace closerange::robot
