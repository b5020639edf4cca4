//! The projection's node hierarchy: nodes of cells [a, b] settled whole when their footprint decides every voxel
//! alike, split otherwise, down to leaves classified voxel by voxel sharing their vertices.
#include "projection_parts.hpp"

#include <algorithm>
#if defined(__SSE2__)
#include <emmintrin.h>
#endif
#include <array>
#include <bit>
#include <cmath>
#include <cstddef>
#include <cstring>
#include <limits>
#include <numbers>
#include <stdexcept>

namespace closerange::classify::projection_parts {

//! A camera's nodes of at most this many cells per axis are classified voxel by voxel (after the node's own try),
//! sharing their vertices: wider than a scanner's kLeafExtent, since a camera voxel's footprint is cheap and most
//! voxels of a leaf are decided by the leaf's lanes (classify_voxel's bound). Measured, callgrind of the bench's
//! camera frame (box and ball) at 0.10 / 0.05 / 0.02 m: 2 → 4 cells: 11.2 / 30.9 / 201.5 → 10.0 / 25.6 / 174.7 M
//! instructions (6 cells: 10.2 / 26.3 / 167.8, 8: 11.0 / 31.1 / 177.2), the same sets.
constexpr int kCameraLeafExtent = 4;

int leaf_extent(const Frame& frame) { return frame.camera != nullptr ? kCameraLeafExtent : kLeafExtent; }

//! The lattice vertices of a leaf in the sensor frame: at(i, j, k) is vertex a + (i, j, k).
struct LeafVertices {
  Vec3 start, sx, sy, sz;
  LeafVertices(const Frame& frame, const Vec3i& a) {
    const double res = frame.lattice.resolution();
    start = frame.T_sensor_base * (a.cast<double>() * res);
    sx = frame.T_sensor_base.linear().col(0) * res, sy = frame.T_sensor_base.linear().col(1) * res;
    sz = frame.T_sensor_base.linear().col(2) * res;
  }
  Vec3 at(int i, int j, int k) const { return start + i * sx + j * sy + k * sz; }
};

//! Classifies the cells [a, b] (at most kV − 1 per axis) one by one, sharing their corners. `bound`: the lanes of a
//! node holding them, or null (classify_voxel).
template <int kV>
void classify_cells(const Frame& frame, const Vec3i& a, const Vec3i& b, const Out& out, const Lanes* bound) {
  const Lattice& lattice = frame.lattice;
  const Vec3i e = b - a + Vec3i::Ones();
  std::array<Corner, kV * kV * kV> vertex;
  const LeafVertices vertices(frame, a);
  // Scanners: a vertex's azimuth (an atan2) only once a cell needs it; a planar scanner's cells off its plane, which
  // no ray meets (scanner_footprint's test on the corners' z), need none.
  const bool lazy = frame.camera == nullptr;
  std::array<bool, kV * kV * kV> ready{};
  for (int k = 0; k <= e.z(); ++k)
    for (int j = 0; j <= e.y(); ++j)
      for (int i = 0; i <= e.x(); ++i) {
        const Vec3 p = vertices.at(i, j, k);
        vertex[(k * kV + j) * kV + i] = lazy ? Corner{p} : make_corner(frame, p);
      }
  const Members& members = frame.restriction.members;
  std::array<Corner, 8> corners;
  for (int k = 0; k < e.z(); ++k)
    for (int j = 0; j < e.y(); ++j)
      for (int i = 0; i < e.x(); ++i) {
        const Vec3i cell = a + Vec3i(i, j, k);
        const std::size_t index = lattice.index(cell);
        if (!members(index)) continue;
        std::array<int, 8> at;
        for (int c = 0; c < 8; ++c) at[c] = ((k + (c >> 2)) * kV + j + ((c >> 1) & 1)) * kV + i + (c & 1);
        if (frame.camera) {  // the footprint from the shared vertices in place, without copying corners
          classify_voxel(frame, camera_footprint_at(frame, vertex.data(), at.data()), cell, index, out, bound);
          continue;
        }
        if (frame.planar) {
          double zmin = vertex[at[0]].p.z(), zmax = zmin;
          for (int c = 1; c < 8; ++c)
            zmin = std::min(zmin, vertex[at[c]].p.z()), zmax = std::max(zmax, vertex[at[c]].p.z());
          if (zmin > kPlanePad || zmax < -kPlanePad) continue;  // off the scan plane: no ray, no set
        }
        for (int c = 0; c < 8; ++c) {
          if (lazy && !ready[at[c]]) {
            // An upright scanner's vertex above or below one already made has its x, y bit for bit (the z step has
            // zero x and y), so its azimuth.
            const int other = at[c] + ((c >> 2) ? -kV * kV : kV * kV);
            if (frame.upright && ready[other]) {
              vertex[at[c]].u = vertex[other].u;
            } else {
              vertex[at[c]] = make_corner(frame, vertex[at[c]].p);
            }
            ready[at[c]] = true;
          }
          corners[c] = vertex[at[c]];
        }
        const Box cell_box = lattice.cell_box(cell);
        classify_voxel(frame, footprint(frame, corners, cell_box), cell, index, out);
      }
}

//! classify_cells for a camera: each cell's footprint from the min and max of its corners' u, v and z grouped by
//! rows, each vertex's four along a row of cells (its (j, k) square) taken once and two neighbours' combined per
//! cell, instead of eight corners per cell (min and max are exact: the same footprints). Frame::settle false (the
//! reference): camera_footprint_at of each cell's corners.
template <int kV>
void classify_camera_cells(const Frame& frame, const Vec3i& a, const Vec3i& b, const Out& out, const Lanes* bound) {
  if (!frame.settle) {
    classify_cells<kV>(frame, a, b, out, bound);
    return;
  }
  const Lattice& lattice = frame.lattice;
  const Vec3i e = b - a + Vec3i::Ones();
  std::array<Corner, kV * kV * kV> vertex;
  const LeafVertices vertices(frame, a);
  for (int k = 0; k <= e.z(); ++k)
    for (int j = 0; j <= e.y(); ++j)
      for (int i = 0; i <= e.x(); ++i) vertex[(k * kV + j) * kV + i] = make_corner(frame, vertices.at(i, j, k));
  const Members& members = frame.restriction.members;
  //! Per vertex i of a row: the min and max over its square's 4 vertices. (u, v NaN where z ≤ 1e-9: read only for
  //! cells whose corners all lie in front, whose squares hold no such vertex.)
  struct Square {
    double zlo, zhi, ulo, uhi, vlo, vhi;
  };
  std::array<Square, kV> square;
  for (int k = 0; k < e.z(); ++k)
    for (int j = 0; j < e.y(); ++j) {
      for (int i = 0; i <= e.x(); ++i) {
        const Corner& c0 = vertex[(k * kV + j) * kV + i];
        const Corner& c1 = vertex[(k * kV + j + 1) * kV + i];
        const Corner& c2 = vertex[((k + 1) * kV + j) * kV + i];
        const Corner& c3 = vertex[((k + 1) * kV + j + 1) * kV + i];
        Square& q = square[static_cast<std::size_t>(i)];
        q.zlo = std::min(std::min(c0.p.z(), c1.p.z()), std::min(c2.p.z(), c3.p.z()));
        q.zhi = std::max(std::max(c0.p.z(), c1.p.z()), std::max(c2.p.z(), c3.p.z()));
        q.ulo = std::min(std::min(c0.u, c1.u), std::min(c2.u, c3.u));
        q.uhi = std::max(std::max(c0.u, c1.u), std::max(c2.u, c3.u));
        q.vlo = std::min(std::min(c0.v, c1.v), std::min(c2.v, c3.v));
        q.vhi = std::max(std::max(c0.v, c1.v), std::max(c2.v, c3.v));
      }
      for (int i = 0; i < e.x(); ++i) {
        const Vec3i cell = a + Vec3i(i, j, k);
        const std::size_t index = lattice.index(cell);
        if (!members(index)) continue;
        const Square &l = square[static_cast<std::size_t>(i)], &r = square[static_cast<std::size_t>(i) + 1];
        const Footprint fp =
            camera_footprint_of(frame, std::min(l.zlo, r.zlo), std::max(l.zhi, r.zhi), std::min(l.ulo, r.ulo),
                                std::max(l.uhi, r.uhi), std::min(l.vlo, r.vlo), std::max(l.vhi, r.vhi));
        classify_voxel(frame, fp, cell, index, out, bound);
      }
    }
}

//! classify_cells of the cells [a, b], at most leaf_extent per axis (the vertex arrays sized to it).
void classify_leaf(const Frame& frame, const Vec3i& a, const Vec3i& b, const Out& out, const Lanes* bound = nullptr) {
  if (frame.camera != nullptr) {
    classify_camera_cells<kCameraLeafExtent + 1>(frame, a, b, out, bound);
  } else {
    classify_cells<kLeafExtent + 1>(frame, a, b, out, bound);
  }
}

//! How settle_all writes F.
enum class SettleFree { none, all, crossed };

//! Writes one verdict for every cell of [a, b] (members of restrict_to; for a planar scanner those its plane meets):
//! `hidden` (may be null), V when `in_view`, F per `free` (crossed: where Frame::crossed has the cell's bit).
void settle_all(const Frame& frame, const Vec3i& a, const Vec3i& b, uint64_t* hidden, bool in_view, SettleFree free,
                const Out& out) {
  const Lattice& lattice = frame.lattice;
  const Members& members = frame.restriction.members;
  const double res = lattice.resolution();
  uint64_t* V = in_view ? out.V : nullptr;
  uint64_t* F = free == SettleFree::all ? out.F : nullptr;
  const std::size_t len = static_cast<std::size_t>(b.x() - a.x() + 1);
  // Planar scanner: the cell of centre c meets the plane z = 0 (sensor frame) when |z(c)| ≤ (r/2)·|n|₁.
  const Vec3 n = frame.T_sensor_base.linear().row(2).transpose();
  const double reach = 0.5 * res * n.cwiseAbs().sum() + kPlanePad;
  const double z0 = frame.T_sensor_base.translation().z();
  for (int z = a.z(); z <= b.z(); ++z)
    for (int y = a.y(); y <= b.y(); ++y) {
      const std::size_t i0 = lattice.index(Vec3i(a.x(), y, z));
      // The row's cells [i0, i0 + len) a word at a time: the bits of its cells that get the verdict.
      for (std::size_t x = 0; x < len;) {
        const std::size_t i = i0 + x, w = i >> 6, off = i & 63, count = std::min<std::size_t>(64 - off, len - x);
        uint64_t bits = members.run(i, count);
        if (frame.planar) {
          uint64_t meets = 0;
          for (std::size_t k = 0; k < count; ++k) {
            const Vec3 c = Vec3(static_cast<double>(a.x() + static_cast<int>(x + k)) + 0.5, y + 0.5, z + 0.5) * res;
            meets |= static_cast<uint64_t>(std::abs(n.dot(c) + z0) <= reach) << k;
          }
          bits &= meets;
        }
        bits <<= off;
        if (hidden) hidden[w] |= bits;
        if (V) V[w] |= bits;
        if (F) F[w] |= bits;
        if (free == SettleFree::crossed) out.F[w] |= bits & frame.crossed[w];
        x += count;
      }
    }
}

//! Settles the node [a, b] whole when its footprint decides every one of its voxels as classify_voxel would
//! (up to that voxel's own, narrower footprint, which can only be more decided). Returns false otherwise.
bool settle_node(const Frame& frame, const Footprint& fp, const Lanes& q, const Vec3i& a, const Vec3i& b,
                 const Box& box, const Out& out) {
  if (!fp.unclamped) return false;  // some voxels may have no rays at all
  // V: alike when the node lies wholly inside or wholly outside [range_min, range_max].
  bool in_view;
  if (fp.near >= frame.range_min - kFarPad && fp.far <= frame.range_max + kFarPad) {
    in_view = true;
  } else if (fp.far < frame.range_min - kFarPad || fp.near > frame.range_max + kFarPad) {
    in_view = false;
  } else {
    return false;
  }
  // Hidden: every ray of the footprint is of one kind and ends its free part before the node's nearest point,
  // so that every voxel's rays (some, all of that kind) reach it.
  int kinds = 0, kind = 0;
  for (int h = 0; h < 3; ++h)
    if (q.v[h] != kNoRay) ++kinds, kind = h;
  if (kinds == 1 && q.max_all() <= fp.near * 1000.0) {
    uint64_t* hidden = kind == 0 ? out.O : kind == 1 ? out.R : out.U;
    settle_all(frame, a, b, hidden, in_view, SettleFree::none, out);
    return true;
  }
  // Free: every ray of the footprint passes beyond the node's farthest point.
  if (q.min_all() > (fp.far + kFarPad) * 1000.0) {
    SettleFree free = SettleFree::none;
    if (in_view) {
      const bool strict = frame.config.free_space == FreeSpace::strict;
      const bool may_free = !frame.planar || !strict;
      if (may_free) {
        // Every voxel is then free exactly when a ray crosses it: settle when that is sure for all, or (scanners)
        // known cell by cell. The node inside the grid and the range: so is each of its voxels.
        const bool ranged = !strict || (fp.near >= frame.range_min && fp.far <= frame.range_max);
        if (!ranged) return false;
        if (frame.crossed != nullptr) {
          if (strict && !fp.inside_grid) return false;
          free = SettleFree::crossed;
        } else {
          if (!surely_crossed(frame, fp, box)) return false;
          free = SettleFree::all;
        }
      }
    }
    settle_all(frame, a, b, nullptr, in_view, free, out);
    return true;
  }
  return false;
}

//! Classifies the cells [a, b]: settled whole when the node's lanes decide them alike, else split. `bound`: the lanes
//! of the enclosing node (cameras only; null: none), which may decide without the node's own query (bound_decides).
void classify_node(const Frame& frame, const Vec3i& a, const Vec3i& b, const Out& out, const Lanes* bound) {
  if (!has_member(frame, a, b)) return;
  const Vec3i e = b - a + Vec3i::Ones();
  if (e.prod() == 1 || (e.maxCoeff() <= leaf_extent(frame) && (frame.camera == nullptr || !frame.settle))) {
    classify_leaf(frame, a, b, out, bound);
    return;
  }
  const Box box = cells_box(frame.lattice, a, b);
  std::array<Vec3, 8> p_sensor;
  for (int c = 0; c < 8; ++c) {
    const Vec3 p((c & 1 ? box.max : box.min).x(), ((c >> 1) & 1 ? box.max : box.min).y(),
                 (c >> 2 ? box.max : box.min).z());
    p_sensor[c] = frame.T_sensor_base * p;
  }
  if (frame.planar) {  // off the scan plane (scanner_footprint's test): no ray meets the node, before any atan2
    double zmin = p_sensor[0].z(), zmax = zmin;
    for (const Vec3& p : p_sensor) zmin = std::min(zmin, p.z()), zmax = std::max(zmax, p.z());
    if (zmin > kPlanePad || zmax < -kPlanePad) return;
  }
  std::array<Corner, 8> corners;
  for (int c = 0; c < 8; ++c) {
    // An upright scanner's upper corners have the lower ones' x, y bit for bit (the box's corners differ in B's z
    // only, whose sensor frame image has zero x and y), so their azimuths.
    if (frame.upright && c >= 4) {
      corners[c] = Corner{p_sensor[c], corners[c - 4].u, corners[c - 4].v};
    } else {
      corners[c] = make_corner(frame, p_sensor[c]);
    }
  }
  const Footprint fp = footprint(frame, corners, box);
  // The enclosing node's lanes first (a camera's node with rays): when they settle the node, or put every ray
  // beyond it (then its own lanes would not settle it either, and they serve its cells as well), no query.
  Lanes q;
  bool bounded = false;
  if (bound != nullptr && !fp.rects[0].empty()) {
    if (fp.unclamped && settle_node(frame, fp, *bound, a, b, box, out)) return;
    bounded = bound->min_all() > (fp.far + kFarPad) * 1000.0;
    if (bounded) q = *bound;
  }
  if (!bounded) {
    q = query_footprint(frame, fp);
    if (!q.any_ray()) return;  // no ray meets the node (behind, outside the view, off the plane)
    // Only O to find: a node whose obstacle rays all end their free part beyond it holds none (each voxel's rays
    // are among the node's, its far value at most the node's; a millimetre spare for rounding).
    if (frame.only_obstacles && frame.settle && q.v[0] > (fp.far + kFarPad) * 1000.0 + 1.0) return;
    if (frame.settle && settle_node(frame, fp, q, a, b, box, out)) return;
  }
  const Lanes* inner = frame.camera != nullptr && frame.settle ? &q : nullptr;  // the bound of its cells
  // A camera's leaf, tried whole first: many settle, saving their voxels' queries.
  if (e.maxCoeff() <= leaf_extent(frame)) {
    classify_leaf(frame, a, b, out, inner);
    return;
  }
  // Split every axis longer than one cell in halves; a camera's only those longer than half the longest, so
  // that its nodes stay near cubes down to the leaves (a box 2.2 m high and 5 m wide split on every axis gave leaves
  // of 4 × 4 × 1–2 cells, 12.5 voxels on average at 0.02 m: more vertices and footprints per voxel). Measured,
  // callgrind of the bench's camera frame (box and ball): 41.59 / 56.14 / 205.32 → 41.75 / 56.49 / 191.58 M
  // instructions at 0.10 / 0.05 / 0.02 m, the same sets (the verdicts do not depend on the nodes' shape).
  const Vec3i half = (e.array() / 2).matrix();
  const int longest = e.maxCoeff();
  for (int c = 0; c < 8; ++c) {
    Vec3i lo = a, hi = b;
    bool skip = false;
    for (int axis = 0; axis < 3; ++axis) {
      const bool upper = (c >> axis) & 1;
      if (e[axis] == 1 || (frame.camera != nullptr && 2 * e[axis] <= longest)) {
        skip = skip || upper;
      } else if (upper) {
        lo[axis] = a[axis] + half[axis];
      } else {
        hi[axis] = a[axis] + half[axis] - 1;
      }
    }
    if (!skip) classify_node(frame, lo, hi, out, inner);
  }
}

}  // namespace closerange::classify::projection_parts
