#include <closerange/dist/min_distance.hpp>

#include "dist/geometry.hpp"

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstring>
#include <limits>
#include <stdexcept>

namespace closerange::dist {
namespace {

constexpr int kBlockShift = 3;  // blocks of 8³ cells
constexpr double kInf = std::numeric_limits<double>::infinity();
//! [m] taken off a lower bound before it may skip an exact triangle–box distance: far above the rounding
//! of either (about 1e-16 m at the box's size), far below any distance that matters.
constexpr double kSlack = 1e-9;

struct Nearest {
  double d2 = kInf;
  Vec3 robot_point = Vec3::Zero(), obstacle_point = Vec3::Zero();
};

}  // namespace

ObstacleIndex::ObstacleIndex(const Lattice& lattice, const VoxelMask& obstacle)
    : ObstacleIndex(lattice, obstacle, fuse::CellWindow::all(lattice)) {}

ObstacleIndex::ObstacleIndex(const Lattice& lattice, const VoxelMask& obstacle, const fuse::CellWindow& within)
    : lattice_(lattice) {
  if (obstacle.size() != lattice.size()) {
    throw std::invalid_argument("min_distance: obstacle set has " + std::to_string(obstacle.size()) +
                                " cells, the lattice " + std::to_string(lattice.size()));
  }
  check_window(lattice, within);
  const Vec3i d = lattice.dims();
  const std::size_t sy = static_cast<std::size_t>(d.x()), sz = sy * static_cast<std::size_t>(d.y());
  build(within, within.empty() ? nullptr : obstacle.data() + lattice.index(lattice.min_cell() + within.lo), sy, sz);
}

ObstacleIndex::ObstacleIndex(const Lattice& lattice, const fuse::CellWindow& window, const VoxelMask& local)
    : lattice_(lattice) {
  check_window(lattice, window);
  if (local.size() != window.size()) {
    throw std::invalid_argument("min_distance: the window's set has " + std::to_string(local.size()) +
                                " cells, the window " + std::to_string(window.size()));
  }
  const Vec3i wd = window.hi - window.lo;
  const std::size_t sy = window.empty() ? 0 : static_cast<std::size_t>(wd.x());
  build(window, local.data(), sy, sy * (window.empty() ? 0 : static_cast<std::size_t>(wd.y())));
}

void ObstacleIndex::check_window(const Lattice& lattice, const fuse::CellWindow& window) {
  if (window.empty()) return;
  const fuse::CellWindow clipped = window.intersect(fuse::CellWindow::all(lattice));
  if (clipped.lo != window.lo || clipped.hi != window.hi)
    throw std::invalid_argument("min_distance: the window is not inside the lattice");
}

void ObstacleIndex::build(const fuse::CellWindow& w, const uint8_t* first, std::size_t sy, std::size_t sz) {
  const Lattice& lattice = lattice_;
  obstacle_bits_.assign((lattice.size() + 63) / 64, 0);
  if (w.empty()) return;
  const Vec3i d = lattice.dims();
  const std::size_t nx = d.x(), ly = nx, lz = nx * static_cast<std::size_t>(d.y());
  const Vec3i bd((d.x() + 7) >> kBlockShift, (d.y() + 7) >> kBlockShift, (d.z() + 7) >> kBlockShift);
  std::vector<uint32_t> block_count(static_cast<std::size_t>(bd.prod()) + 1, 0);
  std::vector<std::pair<uint32_t, uint32_t>> boundary;  // (block, cell index)
  std::size_t members = 0;
  const int wx = w.hi.x() - w.lo.x();
  const auto dy = static_cast<std::ptrdiff_t>(sy), dz = static_cast<std::ptrdiff_t>(sz);
  for (int z = w.lo.z(); z < w.hi.z(); ++z) {
    for (int y = w.lo.y(); y < w.hi.y(); ++y) {
      // m[x] for x in [0, wx): the window's row (y, z); k: the lattice index of its first cell.
      const uint8_t* m =
          first + static_cast<std::size_t>(z - w.lo.z()) * sz + static_cast<std::size_t>(y - w.lo.y()) * sy;
      const std::size_t k0 = z * lz + y * ly + w.lo.x();
      for (int x = 0; x < wx; ++x) {
        if (x + 64 <= wx) {  // skip 64 empty cells at once (O(t) is a small part of the box)
          uint64_t words[8], any = 0;
          std::memcpy(words, m + x, 64);
          for (const uint64_t word : words) any |= word;
          if (any == 0) {
            x += 63;
            continue;
          }
        }
        if (x + 8 <= wx) {  // skip eight empty cells at once
          uint64_t word;
          std::memcpy(&word, m + x, 8);
          if (word == 0) {
            x += 7;
            continue;
          }
        }
        if (!m[x]) continue;
        ++members;
        const std::size_t k = k0 + x;
        obstacle_bits_[k >> 6] |= uint64_t{1} << (k & 63);
        // The window's faces count as the lattice's: outside them nothing is a member.
        const bool is_boundary = x == 0 || x == wx - 1 || y == w.lo.y() || y == w.hi.y() - 1 || z == w.lo.z() ||
                                 z == w.hi.z() - 1 || !m[x - 1] || !m[x + 1] || !m[x - dy] || !m[x + dy] ||
                                 !m[x - dz] || !m[x + dz];
        if (!is_boundary) continue;
        const int ax = w.lo.x() + x;
        const uint32_t b =
            static_cast<uint32_t>(((z >> kBlockShift) * bd.y() + (y >> kBlockShift)) * bd.x() + (ax >> kBlockShift));
        boundary.emplace_back(b, static_cast<uint32_t>(k));
        ++block_count[b + 1];
      }
    }
  }
  obstacle_voxels_ = members;
  finish(boundary, block_count);
}

void ObstacleIndex::finish(const std::vector<std::pair<uint32_t, uint32_t>>& boundary,
                           std::vector<uint32_t>& block_count) {
  const Lattice& lattice = lattice_;
  for (std::size_t b = 1; b < block_count.size(); ++b) block_count[b] += block_count[b - 1];
  centres_.resize(boundary.size());
  std::vector<uint32_t> fill(block_count.begin(), block_count.end() - 1);
  for (const auto& [b, k] : boundary) centres_[fill[b]++] = lattice.centre(lattice.cell(k));
  for (std::size_t b = 0; b + 1 < block_count.size(); ++b) {
    if (block_count[b] == block_count[b + 1]) continue;
    Block block;
    block.begin = block_count[b];
    block.end = block_count[b + 1];
    block.centre_lo = Vec3::Constant(kInf);
    block.centre_hi = Vec3::Constant(-kInf);
    for (std::size_t i = block.begin; i < block.end; ++i) {
      block.centre_lo = block.centre_lo.cwiseMin(centres_[i]);
      block.centre_hi = block.centre_hi.cwiseMax(centres_[i]);
    }
    blocks_.push_back(block);
  }
}

ObstacleIndex::ObstacleIndex(const Lattice& lattice, const fuse::CellBits& set, const fuse::CellWindow& within)
    : lattice_(lattice) {
  if (set.size() != lattice.size()) {
    throw std::invalid_argument("min_distance: obstacle set has " + std::to_string(set.size()) +
                                " cells, the lattice " + std::to_string(lattice.size()));
  }
  check_window(lattice, within);
  obstacle_bits_.assign((lattice.size() + 63) / 64, 0);
  if (within.empty()) return;
  const fuse::CellWindow& w = within;
  const Vec3i d = lattice.dims();
  const std::size_t ly = static_cast<std::size_t>(d.x()), lz = ly * static_cast<std::size_t>(d.y());
  const Vec3i bd((d.x() + 7) >> kBlockShift, (d.y() + 7) >> kBlockShift, (d.z() + 7) >> kBlockShift);
  std::vector<uint32_t> block_count(static_cast<std::size_t>(bd.prod()) + 1, 0);
  std::vector<std::pair<uint32_t, uint32_t>> boundary_cells;  // (block, cell index)
  std::size_t members = 0;
  const uint64_t* words = set.words();
  const auto word_count = static_cast<std::ptrdiff_t>(set.word_count());
  auto word = [&](std::ptrdiff_t wi) { return wi >= 0 && wi < word_count ? words[wi] : uint64_t{0}; };
  // Bit i: whether cell k + i is a member (cells outside the lattice are not).
  auto bits_from = [&](std::ptrdiff_t k) {
    const std::ptrdiff_t wi = k >> 6;  // floor, also for k < 0
    const unsigned shift = static_cast<unsigned>(k & 63);
    uint64_t out = word(wi) >> shift;
    if (shift != 0) out |= word(wi + 1) << (64 - shift);
    return out;
  };
  const auto sly = static_cast<std::ptrdiff_t>(ly), slz = static_cast<std::ptrdiff_t>(lz);
  for (int z = w.lo.z(); z < w.hi.z(); ++z) {
    for (int y = w.lo.y(); y < w.hi.y(); ++y) {
      const std::size_t row = z * lz + y * ly;
      const std::size_t begin = row + static_cast<std::size_t>(w.lo.x()),
                        end = row + static_cast<std::size_t>(w.hi.x());
      // The window's faces count as the lattice's: every member of a face row is a boundary cell.
      const bool face_row = y == w.lo.y() || y == w.hi.y() - 1 || z == w.lo.z() || z == w.hi.z() - 1;
      for (std::size_t wi = begin >> 6; (wi << 6) < end; ++wi) {
        uint64_t bits = words[wi];
        const std::size_t first = wi << 6;
        if (first < begin) bits &= ~uint64_t{0} << (begin - first);
        if (end - first < 64) bits &= (uint64_t{1} << (end - first)) - 1;
        if (bits == 0) continue;
        members += fuse::popcount(bits);
        obstacle_bits_[wi] |= bits;
        // 64 cells at once: a member is interior when its six face neighbours are members (read from the
        // set's words: off the window's faces every neighbour lies in the window), else a boundary cell.
        uint64_t boundary = bits;
        if (!face_row) {
          const auto k = static_cast<std::ptrdiff_t>(first);
          const uint64_t interior = bits_from(k - 1) & bits_from(k + 1) & bits_from(k - sly) & bits_from(k + sly) &
                                    bits_from(k - slz) & bits_from(k + slz);
          boundary = bits & ~interior;
          // The window's first and last column are boundary cells too.
          if (begin >= first) boundary |= bits & (uint64_t{1} << (begin - first));
          if (end - 1 - first < 64) boundary |= bits & (uint64_t{1} << (end - 1 - first));
        }
        for (; boundary != 0; boundary &= boundary - 1) {
          const std::size_t kc = first + static_cast<std::size_t>(std::countr_zero(boundary));
          const int x = static_cast<int>(kc - row);
          const uint32_t b =
              static_cast<uint32_t>(((z >> kBlockShift) * bd.y() + (y >> kBlockShift)) * bd.x() + (x >> kBlockShift));
          boundary_cells.emplace_back(b, static_cast<uint32_t>(kc));
          ++block_count[b + 1];
        }
      }
    }
  }
  obstacle_voxels_ = members;
  finish(boundary_cells, block_count);
}

bool ObstacleIndex::in_obstacle(const Vec3& p) const {
  const Vec3i cell = lattice_.cell_of(p);
  if (!lattice_.contains(cell)) return false;
  const std::size_t k = lattice_.index(cell);
  return (obstacle_bits_[k >> 6] >> (k & 63)) & 1;
}

namespace {

//! Nearest boundary centre (or box, when `half` > 0: boxes centre ± half) to p, improving `best`
//! only where nearer than best.d2. Blocks are visited nearest first; with `candidates`, only those
//! blocks (in increasing order: the caller's guarantee that no other block is nearer than best.d2).
// (not inlined, here and in search_mesh: each shows apart in a profile, for the cost of a call per point or link)
[[gnu::noinline]] void search_point(const ObstacleIndex& index, const Vec3& p, double half, Nearest& best,
                                    std::vector<std::pair<double, uint32_t>>& order,
                                    const std::vector<uint32_t>* candidates) {
  const auto& blocks = index.blocks();
  const auto& centres = index.centres();
  const Vec3 h = Vec3::Constant(half);
  order.clear();
  auto consider = [&](uint32_t b) {
    const double lb = geometry::squared_distance_point_box(p, blocks[b].centre_lo - h, blocks[b].centre_hi + h);
    if (lb < best.d2) order.emplace_back(lb, b);
  };
  if (candidates != nullptr) {
    for (const uint32_t b : *candidates) consider(b);
  } else {
    for (uint32_t b = 0; b < blocks.size(); ++b) consider(b);
  }
  std::sort(order.begin(), order.end());
  for (const auto& [lb, b] : order) {
    if (lb >= best.d2) break;
    for (std::size_t i = blocks[b].begin; i < blocks[b].end; ++i) {
      const Vec3& c = centres[i];
      const double d2 = half > 0.0 ? geometry::squared_distance_point_box(p, c - h, c + h) : (p - c).squaredNorm();
      if (d2 < best.d2) {
        best.d2 = d2;
        best.robot_point = p;
        best.obstacle_point = half > 0.0 ? geometry::closest_point_box(p, c - h, c + h) : c;
      }
    }
  }
}

void check_robot(const RobotGeometry& robot) {
  const auto n = static_cast<std::size_t>(robot.sample_points_base.rows());
  if (robot.link_of_point.size() != n) {
    throw std::invalid_argument("min_distance: link_of_point has " + std::to_string(robot.link_of_point.size()) +
                                " entries, sample_points_base " + std::to_string(n) + " rows");
  }
  for (std::size_t i = 0; i < n; ++i) {
    if (robot.link_of_point[i] < 0)
      throw std::invalid_argument("min_distance: link_of_point[" + std::to_string(i) + "] is negative");
    if (!robot.sample_points_base.row(static_cast<Eigen::Index>(i)).allFinite()) {
      throw std::invalid_argument("min_distance: sample_points_base row " + std::to_string(i) + " is not finite");
    }
  }
  for (std::size_t l = 0; l < robot.link_meshes_base.size(); ++l) {
    const TriangleMesh& mesh = robot.link_meshes_base[l];
    if (!mesh.vertices.allFinite())
      throw std::invalid_argument("min_distance: link_meshes_base[" + std::to_string(l) + "] has a non-finite vertex");
    if (mesh.faces.size() > 0 && (mesh.faces.minCoeff() < 0 || mesh.faces.maxCoeff() >= mesh.vertices.rows())) {
      throw std::invalid_argument("min_distance: link_meshes_base[" + std::to_string(l) +
                                  "] has a face index out of range");
    }
  }
}

std::size_t link_count(const RobotGeometry& robot) {
  std::size_t links = std::max(robot.link_meshes_base.size(), robot.link_names.size());
  for (int l : robot.link_of_point) links = std::max(links, static_cast<std::size_t>(l) + 1);
  return links;
}

//! Exact mesh-to-boxes distance of one link, improving `best` (initialised by the caller).
[[gnu::noinline]] void search_mesh(const ObstacleIndex& index, const TriangleMesh& mesh, Nearest& best) {
  if (mesh.faces.rows() == 0) return;
  const double half = 0.5 * index.lattice().resolution();
  const Vec3 h = Vec3::Constant(half);
  for (Eigen::Index v = 0; v < mesh.vertices.rows(); ++v) {
    const Vec3 p = mesh.vertices.row(v).transpose();
    if (index.in_obstacle(p)) {
      best.d2 = 0.0;
      best.robot_point = best.obstacle_point = p;
      return;
    }
  }
  const Vec3 mesh_lo = mesh.vertices.colwise().minCoeff().transpose();
  const Vec3 mesh_hi = mesh.vertices.colwise().maxCoeff().transpose();
  std::vector<uint32_t> candidates;
  const auto& blocks = index.blocks();
  const auto& centres = index.centres();
  for (uint32_t b = 0; b < blocks.size(); ++b) {
    if (geometry::squared_distance_box_box(mesh_lo, mesh_hi, blocks[b].centre_lo - h, blocks[b].centre_hi + h) <
        best.d2) {
      candidates.push_back(b);
    }
  }
  const auto vertex = [&](Eigen::Index f, int k) -> Vec3 { return mesh.vertices.row(mesh.faces(f, k)).transpose(); };
  // Every skip below is one the cell-by-cell tests would make too (a box holding the cell's box is no nearer to
  // the face, and the slab's kSlack covers the rounding), so the same pairs reach the exact test in the same
  // order as when every cell of every candidate block is tested: the same distance and points, bit for bit.
  std::vector<uint32_t> group_candidates;  // the candidate blocks near a group of kFaceGroup faces
  constexpr Eigen::Index kFaceGroup = 8;
  for (Eigen::Index f = 0; f < mesh.faces.rows() && best.d2 > 0.0; ++f) {
    if (f % kFaceGroup == 0) {
      Vec3 group_lo = Vec3::Constant(kInf), group_hi = Vec3::Constant(-kInf);
      for (Eigen::Index g = f; g < std::min(f + kFaceGroup, mesh.faces.rows()); ++g) {
        for (int k = 0; k < 3; ++k) {
          group_lo = group_lo.cwiseMin(vertex(g, k));
          group_hi = group_hi.cwiseMax(vertex(g, k));
        }
      }
      group_candidates.clear();
      for (const uint32_t bi : candidates) {
        if (geometry::squared_distance_box_box(group_lo, group_hi, blocks[bi].centre_lo - h, blocks[bi].centre_hi + h) <
            best.d2)
          group_candidates.push_back(bi);
      }
    }
    const Vec3 a = vertex(f, 0), b = vertex(f, 1), c = vertex(f, 2);
    const Vec3 lo = a.cwiseMin(b).cwiseMin(c), hi = a.cwiseMax(b).cwiseMax(c);
    // A second lower bound beside the bounding boxes': the gap between a box and the slab of the triangle's
    // extent along its (unit) normal u. It holds for any direction u; kSlack [m] covers the rounding of both
    // it and the exact distance, so a pair it skips is one the exact test would not take either.
    Vec3 u = (b - a).cross(c - a);
    const double u_norm = u.norm();
    const bool slab = u_norm > 0.0 && std::isfinite(u_norm);
    double t_lo = 0.0, t_hi = 0.0;
    if (slab) {
      u /= u_norm;
      t_lo = std::min({u.dot(a), u.dot(b), u.dot(c)});
      t_hi = std::max({u.dot(a), u.dot(b), u.dot(c)});
    }
    const Vec3 u_abs = u.cwiseAbs();
    // Whether the box centre ± extent lies at least sqrt(best.d2) from the slab.
    auto slab_far = [&](const Vec3& centre, const Vec3& extent) {
      if (!slab) return false;
      const double t = u.dot(centre), r = u_abs.dot(extent);
      const double gap = std::max(t_lo - (t + r), (t - r) - t_hi) - kSlack;
      return gap > 0.0 && gap * gap >= best.d2;
    };
    // Whether the box of centres [centre_lo, centre_hi] grown by half a cell is no nearer than best.d2.
    auto far = [&](const Vec3& centre_lo, const Vec3& centre_hi) {
      return geometry::squared_distance_box_box(lo, hi, centre_lo - h, centre_hi + h) >= best.d2 ||
             slab_far(0.5 * (centre_lo + centre_hi), 0.5 * (centre_hi - centre_lo) + h);
    };
    for (const uint32_t bi : group_candidates) {
      const ObstacleIndex::Block& block = blocks[bi];
      if (far(block.centre_lo, block.centre_hi)) continue;
      for (std::size_t i = block.begin; i < block.end; ++i) {
        const Vec3 box_lo = centres[i] - h, box_hi = centres[i] + h;
        if (geometry::squared_distance_box_box(lo, hi, box_lo, box_hi) >= best.d2) continue;
        if (slab_far(centres[i], h)) continue;
        // A third bound before the exact test, from the triangle's closest point q to the box centre: the
        // triangle lies behind the plane through q normal to n = centre − q (q is a convex set's nearest
        // point), the box in front of centre − r·n, r = h·|n|₁ its extent along n; so the pair is at least
        // |centre − q| − r apart.
        const Vec3 n = centres[i] - geometry::closest_point_triangle(centres[i], a, b, c);
        const double dn = n.norm();
        const double gap = dn - half * n.cwiseAbs().sum() / dn - kSlack;
        if (gap > 0.0 && gap * gap >= best.d2) continue;
        Vec3 on_tri, on_box;
        const double d = geometry::distance_triangle_box(a, b, c, box_lo, box_hi, on_tri, on_box, best.d2);
        if (d * d < best.d2) {
          best.d2 = d * d;
          best.robot_point = on_tri;
          best.obstacle_point = on_box;
        }
      }
    }
  }
}

}  // namespace

DistanceResult min_distance(const RobotGeometry& robot, const ObstacleIndex& obstacles,
                            const DistanceRequest& request) {
  check_robot(robot);
  DistanceResult result;
  const std::size_t links = link_count(robot);
  result.links.resize(links);
  result.obstacle_voxels = obstacles.obstacle_voxels();
  result.boundary_voxels = obstacles.boundary_voxels();
  if (obstacles.empty()) return result;

  const Lattice& lattice = obstacles.lattice();
  const double half = 0.5 * lattice.resolution();
  std::vector<Nearest> centre(links), bound(links);
  std::vector<bool> has_samples(links, false);
  std::vector<std::pair<double, uint32_t>> order;
  // Per link, once its first point outside O(t) was searched over every block: the blocks nearer to the
  // bounding box of the link's points than that point's distances (centre and box). No other block can
  // improve any of its points (each is at least as far from it as from the box), so the later points
  // visit only these, in the same order: the same result.
  std::vector<Vec3> link_lo(links, Vec3::Constant(kInf)), link_hi(links, Vec3::Constant(-kInf));
  for (Eigen::Index i = 0; i < robot.sample_points_base.rows(); ++i) {
    const auto l = static_cast<std::size_t>(robot.link_of_point[static_cast<std::size_t>(i)]);
    link_lo[l] = link_lo[l].cwiseMin(robot.sample_points_base.row(i).transpose());
    link_hi[l] = link_hi[l].cwiseMax(robot.sample_points_base.row(i).transpose());
  }
  std::vector<std::vector<uint32_t>> candidates(links);
  std::vector<bool> filtered(links, false);
  const Vec3 hv = Vec3::Constant(half);
  // The candidate blocks near the current group of the link's points: for the centres, for the boxes.
  constexpr Eigen::Index kPointGroup = 8;
  std::vector<uint32_t> near_centres, near_boxes;
  const Eigen::Index points = robot.sample_points_base.rows();
  Eigen::Index group_end = 0;
  for (Eigen::Index i = 0; i < points; ++i) {
    const int l = robot.link_of_point[static_cast<std::size_t>(i)];
    has_samples[l] = true;
    const Vec3 p = robot.sample_points_base.row(i).transpose();
    if (obstacles.in_obstacle(p)) {
      // Its own cell holds the nearest centre of the whole lattice; its box distance is 0.
      const Vec3 c = lattice.centre(lattice.cell_of(p));
      if ((p - c).squaredNorm() < centre[l].d2) centre[l] = {(p - c).squaredNorm(), p, c};
      bound[l] = {0.0, p, p};
      continue;
    }
    if (filtered[l]) {
      if (i >= group_end) {
        // A new group: this point and the link's next ones, up to kPointGroup. A block whose box lies no nearer
        // to the group's box than a best distance lies no nearer to any of its points: search_point would not
        // consider it for them either, so the group's lists give the same blocks in the same order.
        Vec3 group_lo = p, group_hi = p;
        for (group_end = i + 1; group_end < points && group_end < i + kPointGroup &&
                                robot.link_of_point[static_cast<std::size_t>(group_end)] == l;
             ++group_end) {
          group_lo = group_lo.cwiseMin(robot.sample_points_base.row(group_end).transpose());
          group_hi = group_hi.cwiseMax(robot.sample_points_base.row(group_end).transpose());
        }
        near_centres.clear();
        near_boxes.clear();
        for (const uint32_t b : candidates[l]) {
          const ObstacleIndex::Block& block = obstacles.blocks()[b];
          if (geometry::squared_distance_box_box(group_lo, group_hi, block.centre_lo, block.centre_hi) < centre[l].d2)
            near_centres.push_back(b);
          if (geometry::squared_distance_box_box(group_lo, group_hi, block.centre_lo - hv, block.centre_hi + hv) <
              bound[l].d2)
            near_boxes.push_back(b);
        }
      }
      search_point(obstacles, p, 0.0, centre[l], order, &near_centres);
      search_point(obstacles, p, half, bound[l], order, &near_boxes);
      continue;
    }
    search_point(obstacles, p, 0.0, centre[l], order, nullptr);
    search_point(obstacles, p, half, bound[l], order, nullptr);
    {
      const double upper = std::max(centre[l].d2, bound[l].d2);
      const auto& blocks = obstacles.blocks();
      for (uint32_t b = 0; b < blocks.size(); ++b) {
        // The box of the centres grown by half a cell holds every box and centre of the block.
        if (geometry::squared_distance_box_box(link_lo[l], link_hi[l], blocks[b].centre_lo - hv,
                                               blocks[b].centre_hi + hv) < upper)
          candidates[l].push_back(b);
      }
      filtered[l] = true;
    }
  }
  if (request.compute_bound) {
    for (std::size_t l = 0; l < robot.link_meshes_base.size(); ++l)
      search_mesh(obstacles, robot.link_meshes_base[l], bound[l]);
  }

  Nearest best_centre, best_bound;
  for (std::size_t l = 0; l < links; ++l) {
    if (centre[l].d2 < kInf) {
      result.links[l].min_distance = std::sqrt(centre[l].d2);
      if (centre[l].d2 < best_centre.d2) {
        best_centre = centre[l];
        result.link = static_cast<int>(l);
      }
    }
    if (bound[l].d2 < kInf) {
      result.links[l].min_distance_bound = std::sqrt(bound[l].d2);
      if (bound[l].d2 < best_bound.d2) {
        best_bound = bound[l];
        result.bound_link = static_cast<int>(l);
      }
    }
  }
  if (result.link) {
    result.min_distance = std::sqrt(best_centre.d2);
    result.robot_point = best_centre.robot_point;
    result.obstacle_point = best_centre.obstacle_point;
    if (static_cast<std::size_t>(*result.link) < robot.link_names.size())
      result.link_name = robot.link_names[*result.link];
  }
  if (result.bound_link) {
    result.min_distance_bound = std::sqrt(best_bound.d2);
    result.bound_robot_point = best_bound.robot_point;
    result.bound_obstacle_point = best_bound.obstacle_point;
  }
  return result;
}

DistanceResult min_distance_brute_force(const RobotGeometry& robot, const Lattice& lattice, const VoxelMask& obstacle) {
  check_robot(robot);
  DistanceResult result;
  const std::size_t links = link_count(robot);
  result.links.resize(links);
  std::vector<Vec3> centres;
  for (std::size_t k = 0; k < obstacle.size(); ++k)
    if (obstacle[k]) centres.push_back(lattice.centre(lattice.cell(k)));
  result.obstacle_voxels = centres.size();
  if (centres.empty()) return result;
  std::vector<Nearest> best(links);
  for (Eigen::Index i = 0; i < robot.sample_points_base.rows(); ++i) {
    const int l = robot.link_of_point[static_cast<std::size_t>(i)];
    const Vec3 p = robot.sample_points_base.row(i).transpose();
    for (const Vec3& c : centres) {
      const double d2 = (p - c).squaredNorm();
      if (d2 < best[l].d2) best[l] = {d2, p, c};
    }
  }
  double global = kInf;
  for (std::size_t l = 0; l < links; ++l) {
    if (best[l].d2 == kInf) continue;
    result.links[l].min_distance = std::sqrt(best[l].d2);
    if (best[l].d2 < global) {
      global = best[l].d2;
      result.link = static_cast<int>(l);
      result.min_distance = std::sqrt(best[l].d2);
      result.robot_point = best[l].robot_point;
      result.obstacle_point = best[l].obstacle_point;
    }
  }
  return result;
}

}  // namespace closerange::dist
