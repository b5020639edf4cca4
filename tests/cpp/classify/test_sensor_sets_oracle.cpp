//! The per-sensor sets against an exact per-ray oracle written here, on adversarial scenes: walls just behind cell
//! faces, thin plates, one missing pixel, depth discontinuities, rays along cell edges and through cell corners,
//! tilted sensors, coarse cameras whose rays miss whole voxels, the lidar and the laser, at 0.02–0.2 m.
//!
//! The oracle (SPEC §1.5, §4) knows only the rays: each ray's free end f (its measurement less the noise margin, or
//! what its `invalid` policy makes of a no return) and its hidden part [f, end) of one kind. For every ray and every
//! cell it crosses (exact slab clipping, candidates found by dense sampling along the ray), it records:
//! - a cell that some ray crosses with its free end before the cell's exit holds hidden space: never in F, and in
//!   O, R or U (the ray's kind) when the ray's hidden part lies in it;
//! - a cell in F needs a ray crossing it past range_min and free beyond it ("surely crossed");
//! - strict F needs rays all round the cell: a camera's cell projects inside the image and lies within
//!   [range_min, range_max]; every corner's four surrounding pixels pass beyond it; a planar laser frees nothing;
//! - P is exactly the cells of the obstacle points (points on a cell face aside).
//! Each check is independent of the classifier's footprints, tables and node hierarchy; the sets come from the fast
//! path and from the voxel-by-voxel reference. A crossing counts when it is longer than kLength (the classifier
//! demands a crossing of the cell shrunk by 1e-5 m, which is longer than that), so grazing rays never certify.
#include <gtest/gtest.h>
#include <closerange/classify/projection.hpp>

#include "classify/ray_span.hpp"
#include "classify/scene.hpp"

#include <cstdio>
#include <string>

namespace closerange::classify {
namespace {

using filter::RayLabel;
using sensor::InvalidPolicy;
using testing::Primitive;

constexpr double kLength = 5e-6;  //!< [ray parameter] a crossing shorter than this proves nothing (grazing)
constexpr double kInf = std::numeric_limits<double>::infinity();

//! A ray as SPEC §1.5 defines it from its measurement: free on [range_min, f), hidden of `kind` on [f, end).
struct OracleRay {
  Vec3 dir;  //!< in B, such that the point of value t is origin + t·dir
  double f = 0.0, end = kInf;
  int kind = 2;  //!< 0 obstacle (O), 1 robot (R), 2 unknown (U)
  bool point = false;
  double value = 0.0;  //!< the obstacle point's value, when `point`
};

OracleRay oracle_ray(const sensor::Sensor& s, const Isometry3& T, int u, int v, RayLabel label, float raw) {
  const double rmin = sensor::range_min(s.model), rmax = sensor::range_max(s.model);
  OracleRay ray;
  ray.dir = T.linear() * std::visit([&](const auto& m) { return m.ray(u, v); }, s.model);
  if (label != RayLabel::none && std::isfinite(raw) && raw <= rmax) {
    const double m = std::max<double>(raw, rmin);
    ray.f = m - s.noise.margin(m);
    ray.kind = label == RayLabel::obstacle ? 0 : label == RayLabel::robot ? 1 : 2;  // floor: hides, frees nothing
    ray.point = label == RayLabel::obstacle, ray.value = m;
    return ray;
  }
  switch (s.invalid) {
    case InvalidPolicy::unknown:  // proves nothing
      ray.f = rmin, ray.end = rmax, ray.kind = 2;
      break;
    case InvalidPolicy::free:  // nothing up to range max
      ray.f = rmax - s.noise.margin(rmax), ray.end = rmax, ray.kind = 2;
      break;
    case InvalidPolicy::obstacle:  // an obstacle at range min
      ray.f = rmin, ray.end = kInf, ray.kind = 0;
      break;
  }
  return ray;
}

//! [t0, t1], t0 ≥ 0, where origin + t·dir lies in the box; false when it misses (or runs in one of its faces).
bool clip(const Vec3& origin, const Vec3& dir, const Box& box, double& t0, double& t1) {
  t0 = 0.0, t1 = kInf;
  for (int a = 0; a < 3; ++a) {
    if (dir[a] == 0.0) {  // parallel to a face: inside only off the faces (a ray in a face crosses no cell)
      if (!(origin[a] > box.min[a] + kLength && origin[a] < box.max[a] - kLength)) return false;
      continue;
    }
    double ta = (box.min[a] - origin[a]) / dir[a], tb = (box.max[a] - origin[a]) / dir[a];
    if (ta > tb) std::swap(ta, tb);
    t0 = std::max(t0, ta), t1 = std::min(t1, tb);
  }
  return t1 >= t0;
}

//! Per cell what the rays prove.
struct Oracle {
  const Lattice& lattice;
  const sensor::Sensor& sensor;
  const Isometry3& T;
  std::vector<OracleRay> rays;
  std::vector<uint8_t> hides;                  //!< some ray crossing the cell has its free end before the cell's exit
  std::vector<uint8_t> certifies;              //!< some ray crosses the cell past range_min and is free beyond it
  std::array<std::vector<uint8_t>, 3> hidden;  //!< some ray of that kind has hidden part in the cell
  std::vector<uint8_t> point_cell;             //!< holds an obstacle point off every cell face
  std::vector<uint8_t> near_point;             //!< within 1e-9 m of an obstacle point

  Oracle(const Lattice& l, const sensor::Sensor& s, const Isometry3& pose, const filter::LabelledRays& data)
      : lattice(l), sensor(s), T(pose) {
    const std::size_t n = lattice.size();
    hides.assign(n, 0), certifies.assign(n, 0), point_cell.assign(n, 0), near_point.assign(n, 0);
    for (auto& h : hidden) h.assign(n, 0);
    const int w = data.range.width, h = data.range.height;
    for (int v = 0; v < h; ++v)
      for (int u = 0; u < w; ++u) {
        const std::size_t k = std::size_t(v) * w + u;
        rays.push_back(oracle_ray(s, T, u, v, data.label[k], data.range.value[k]));
      }
    const double r = lattice.resolution(), rmin = sensor::range_min(s.model);
    const Vec3 o = T.translation();
    const Box region = lattice.bounds();
    std::vector<int> stamp(n, -1);
    for (std::size_t k = 0; k < rays.size(); ++k) {
      const OracleRay& ray = rays[k];
      double a = 0.0, b = 0.0;
      if (!clip(o, ray.dir, region, a, b)) continue;
      // Every cell the ray crosses holds a point of it within r/2 of a sample: the sample's cell or a neighbour.
      const double step = r / ray.dir.norm();
      for (double t = a; t <= b + step; t += step) {
        const Vec3i c0 = lattice.cell_of(o + std::min(t, b) * ray.dir);
        for (int dz = -1; dz <= 1; ++dz)
          for (int dy = -1; dy <= 1; ++dy)
            for (int dx = -1; dx <= 1; ++dx) {
              const Vec3i c = c0 + Vec3i(dx, dy, dz);
              if (!lattice.contains(c)) continue;
              const std::size_t i = lattice.index(c);
              if (stamp[i] == static_cast<int>(k)) continue;
              stamp[i] = static_cast<int>(k);
              double t0 = 0.0, t1 = 0.0;
              if (!clip(o, ray.dir, lattice.cell_box(c), t0, t1) || t1 - t0 <= kLength) continue;
              if (ray.f < t1 - kLength) hides[i] = 1;
              if (ray.f >= t1 && t1 - std::max(t0, rmin) > kLength) certifies[i] = 1;
              if (std::min(t1, ray.end) - std::max(t0, ray.f) > kLength)
                hidden[static_cast<std::size_t>(ray.kind)][i] = 1;
            }
      }
      if (ray.point) {
        const Vec3 p = o + ray.value * ray.dir;
        const Vec3 q = p / r;
        const Vec3i c((q.array().floor()).cast<int>());
        const bool on_face = ((q - c.cast<double>()).array() < 1e-9 / r).any() ||
                             ((c.cast<double>() + Vec3::Ones() - q).array() < 1e-9 / r).any();
        if (lattice.contains(c) && !on_face) point_cell[lattice.index(c)] = 1;
        for (int dz = -1; dz <= 1; ++dz)
          for (int dy = -1; dy <= 1; ++dy)
            for (int dx = -1; dx <= 1; ++dx) {
              const Vec3i e = c + Vec3i(dx, dy, dz);
              if (!lattice.contains(e)) continue;
              const Box box = lattice.cell_box(e);
              const Vec3 d = (p.cwiseMax(box.min).cwiseMin(box.max) - p);
              if (d.norm() <= 1e-9) near_point[lattice.index(e)] = 1;
            }
      }
    }
  }

  //! Strict: rays all round the cell (see the file comment). Cameras exactly (a box's image is the hull of its
  //! corners'); lidars on corners and face samples; a planar laser never.
  bool covered(std::size_t i, const filter::LabelledRays& data) const {
    if (covered_memo.empty()) covered_memo.assign(lattice.size(), -1);
    if (covered_memo[i] < 0) covered_memo[i] = covered_box(lattice.cell_box(lattice.cell(i)), data);
    return covered_memo[i] != 0;
  }
  mutable std::vector<int8_t> covered_memo;

  bool covered_box(const Box& box, const filter::LabelledRays& data) const {
    const double rmin = sensor::range_min(sensor.model), rmax = sensor::range_max(sensor.model);
    const Isometry3 Ts = T.inverse();
    if (const auto* camera = std::get_if<sensor::DepthCamera>(&sensor.model)) {
      for (int c = 0; c < 8; ++c) {
        const Vec3 q = Ts * Vec3(c & 1 ? box.max.x() : box.min.x(), c & 2 ? box.max.y() : box.min.y(),
                                 c & 4 ? box.max.z() : box.min.z());
        const auto p = camera->project(q);
        if (!p || p->value < rmin || p->value > rmax) return false;
        if (p->u < 0.0 || p->u > camera->width - 1 || p->v < 0.0 || p->v > camera->height - 1) return false;
        // The four pixels around the corner pass beyond it.
        const int u0 = static_cast<int>(std::floor(p->u)), v0 = static_cast<int>(std::floor(p->v));
        for (int du = 0; du <= 1; ++du)
          for (int dv = 0; dv <= 1; ++dv) {
            const int u = std::min(u0 + du, camera->width - 1), v = std::min(v0 + dv, camera->height - 1);
            if (rays[std::size_t(v) * data.range.width + u].f < p->value) return false;
          }
      }
      return true;
    }
    const auto* lidar = std::get_if<sensor::Lidar>(&sensor.model);
    if (lidar == nullptr) return false;
    const double e_lo = lidar->elevation_min, e_hi = e_lo + (lidar->elevation_count - 1) * lidar->elevation_increment;
    const bool full_turn = lidar->azimuth_count * lidar->azimuth_increment >= 2.0 * M_PI - 1e-9;
    const double a_lo = lidar->azimuth_min, a_hi = a_lo + (lidar->azimuth_count - 1) * lidar->azimuth_increment;
    // Corners, edge midpoints and face centres (a sample outside the rows proves a gap; inside proves nothing more).
    if ((T.translation().cwiseMax(box.min).cwiseMin(box.max) - T.translation()).norm() < rmin) return false;
    for (int i = 0; i < 27; ++i) {
      const Vec3 f(0.5 * (i % 3), 0.5 * (i / 3 % 3), 0.5 * (i / 9));
      const Vec3 q = Ts * (box.min + (box.max - box.min).cwiseProduct(f));
      const double d = q.norm(), e = std::atan2(q.z(), std::hypot(q.x(), q.y())), az = std::atan2(q.y(), q.x());
      if (d < rmin || d > rmax || e < e_lo || e > e_hi) return false;
      if (!full_turn) {
        double rel = std::fmod(az - a_lo, 2.0 * M_PI);
        if (rel < 0) rel += 2.0 * M_PI;
        if (rel > a_hi - a_lo) return false;
      }
    }
    return true;
  }
};

//! Checks the sets against the oracle; returns the number of cells they got wrong (printing the first few).
std::size_t violations(const Oracle& oracle, const filter::LabelledRays& data, const SensorSets& s, FreeSpace mode,
                       const std::string& what) {
  const Lattice& lattice = oracle.lattice;
  std::size_t bad = 0;
  auto report = [&](std::size_t i, const char* why) {
    if (++bad <= 5) {
      const Vec3i c = lattice.cell(i);
      ADD_FAILURE() << what << ": cell (" << c.x() << ", " << c.y() << ", " << c.z() << ") " << why;
    }
  };
  const std::array<const VoxelMask*, 3> hidden_sets{&s.O, &s.R, &s.U};
  for (std::size_t i = 0; i < lattice.size(); ++i) {
    for (std::size_t kind = 0; kind < 3; ++kind) {
      if (oracle.hidden[kind][i] && !(*hidden_sets[kind])[i])
        report(i, kind == 0   ? "hidden by an obstacle ray, not in O"
                  : kind == 1 ? "hidden by a robot ray, not in R"
                              : "unknown to a ray, not in U");
    }
    if (oracle.point_cell[i] && !s.P[i]) report(i, "holds an obstacle point, not in P");
    if (s.P[i] && !oracle.near_point[i]) report(i, "in P without an obstacle point");
    if (!s.F[i]) continue;
    if (oracle.hides[i]) report(i, "in F, but a ray crossing it ends its free part inside it");
    if (!oracle.certifies[i]) report(i, "in F, but no ray crosses it past range min free beyond it");
    if (s.O[i] || s.R[i] || s.U[i] || !s.V[i]) report(i, "in F and in O, R or U, or out of V");
    if (mode == FreeSpace::strict && !oracle.covered(i, data)) {
      report(i, "in strict F, but rays do not cover it");
    }
  }
  return bad;
}

//! The fast path's sets and the voxel-by-voxel reference's, both checked; returns the fast path's F count.
std::size_t check(const Lattice& lattice, const sensor::Sensor& s, const Isometry3& T, const filter::LabelledRays& rays,
                  const std::string& what) {
  const Oracle oracle(lattice, s, T, rays);
  std::size_t free = 0;
  for (FreeSpace mode : {FreeSpace::strict, FreeSpace::paper}) {
    const PreparedRays prepared = prepare_rays(lattice, s, T, rays, Config{mode});
    const SensorSets fast = compute_sensor_sets(prepared, Config{mode});
    const std::string m = what + (mode == FreeSpace::strict ? " strict" : " paper");
    EXPECT_EQ(violations(oracle, rays, fast, mode, m + " fast"), 0u);
    EXPECT_EQ(
        violations(oracle, rays, detail::compute_sensor_sets_by_voxels(prepared, Config{mode}), mode, m + " by voxels"),
        0u);
    if (mode == FreeSpace::strict) free = closerange::count(fast.F);
  }
  return free;
}

Primitive box_primitive(const Vec3& lo, const Vec3& hi, RayLabel label = RayLabel::obstacle) {
  return Primitive{Primitive::Shape::box, Box{lo, hi}, Vec3::Zero(), 0.0, label};
}

Isometry3 tilted(const Isometry3& T, double yaw, double pitch, double roll) {
  Isometry3 R = Isometry3::Identity();
  R.linear() = (Eigen::AngleAxisd(yaw, Vec3::UnitZ()) * Eigen::AngleAxisd(pitch, Vec3::UnitY()) *
                Eigen::AngleAxisd(roll, Vec3::UnitX()))
                   .toRotationMatrix();
  Isometry3 out = R * T;
  out.translation() = T.translation();
  return out;
}

//! Walls facing the camera just behind a cell face (0.1 mm to 9.9 cm), at four resolutions, the camera straight and
//! tilted: the cell holding the wall and those behind it are never free, those in front are (straight camera).
TEST(SensorSetsOracle, WallsJustBehindCellFaces) {
  std::size_t free = 0;
  for (double r : {0.2, 0.1, 0.05}) {
    const Lattice lattice(r, Box{Vec3(-0.4, -1.2, -0.8), Vec3(3.6, 1.2, 0.8)});
    for (double delta : {0.0001, 0.01, 0.03, 0.049, 0.051, 0.07, 0.0999}) {
      if (delta >= r) continue;
      for (int pose = 0; pose < 2; ++pose) {
        const auto camera = testing::make_camera(64, 48);
        Isometry3 T = testing::camera_looking_along_x(Vec3(0.5 * r, 0.5 * r, 0.5 * r));
        if (pose == 1) T = tilted(T, 0.13, -0.07, 0.05);
        const double x = 14 * 0.2 + delta;  // 2.8 m, a face at every resolution, plus delta
        const auto rays = testing::render(camera, T, {box_primitive(Vec3(x, -50, -50), Vec3(x + 0.002, 50, 50))});
        const std::string what =
            "r " + std::to_string(r) + " wall at " + std::to_string(x) + " pose " + std::to_string(pose);
        free += check(lattice, camera, T, rays, what);
        if (pose == 0) {  // the cell on the axis holding the wall: hidden; the one before it free (f floored to mm)
          const SensorSets s = compute_sensor_sets(lattice, camera, T, rays, Config{});
          const int k = static_cast<int>(std::floor(x / r + 1e-9));
          EXPECT_TRUE(s.O[lattice.index(Vec3i(k, 0, 0))]) << what;
          EXPECT_FALSE(s.F[lattice.index(Vec3i(k, 0, 0))]) << what;
          if (delta > 0.002) {
            EXPECT_TRUE(s.F[lattice.index(Vec3i(k - 1, 0, 0))]) << what;
          }
        }
      }
    }
  }
  EXPECT_GT(free, 10000u);
}

//! A coarse camera (16 × 12 pixels; 24 × 18 at 0.2 m): beyond a few decimetres its rays are farther apart than a fine
//! voxel, so many voxels lie between rays, every bracketing ray passing beyond them. Such a voxel is crossed by no ray:
//! never free. Thin plates (2 mm), a pole and a sphere; straight and tilted; 0.02 m to 0.2 m.
TEST(SensorSetsOracle, CoarseCameraVoxelsBetweenRays) {
  std::size_t free = 0;
  for (double r : {0.2, 0.1, 0.05, 0.02}) {
    const Lattice lattice(r, r < 0.03 ? Box{Vec3(0.4, -0.7, -0.5), Vec3(2.0, 0.7, 0.5)}
                                      : Box{Vec3(-0.4, -1.6, -1.2), Vec3(3.6, 1.6, 1.2)});
    for (int pose = 0; pose < 3; ++pose) {
      // At 0.2 m 24 × 18 pixels and a range min of 5 cm: cells beside the camera that straddle its image plane are in
      // range, and no ray reaches them (their footprint is the whole image, more rays than a search tries).
      auto camera = r > 0.15 ? testing::make_camera(24, 18) : testing::make_camera(16, 12);
      auto& model = std::get<sensor::DepthCamera>(camera.model);
      model.range_min = r > 0.15 ? 0.05 : 0.3;
      if (pose == 2) camera.noise = sensor::NoiseModel{0.004, 0.0, 0.0, 3.0};
      Isometry3 T = testing::camera_looking_along_x(Vec3(0.013, 0.021, 0.017));
      if (pose >= 1) T = tilted(T, 0.21, 0.11, -0.3);
      const std::vector<Primitive> scene{
          box_primitive(Vec3(1.7, -0.3, -0.3), Vec3(1.702, 0.2, 0.25)),                // a thin plate
          box_primitive(Vec3(1.0, 0.25, -2.0), Vec3(1.03, 0.28, 2.0)),                 // a pole
          Primitive{Primitive::Shape::sphere, Box{}, Vec3(1.3, -0.35, 0.1), 0.12},     // a ball
          box_primitive(Vec3(1.95, -50, -50), Vec3(1.952, 50, 50), RayLabel::robot)};  // a far wall (robot)
      const auto rays = testing::render(camera, T, scene);
      free += check(lattice, camera, T, rays, "coarse camera r " + std::to_string(r) + " pose " + std::to_string(pose));
    }
  }
  EXPECT_GT(free, 1000u);
}

//! One missing pixel in a wall, under each invalid policy, for a fine and a coarse camera: its ray proves nothing
//! (unknown), frees to range max (free) or is an obstacle at range min (obstacle) — and nothing else changes.
TEST(SensorSetsOracle, SingleInvalidPixel) {
  const Lattice lattice(0.05, Box{Vec3(0.0, -0.8, -0.6), Vec3(3.2, 0.8, 0.6)});
  std::size_t free = 0;
  for (int width : {64, 20})
    for (InvalidPolicy policy : {InvalidPolicy::unknown, InvalidPolicy::free, InvalidPolicy::obstacle}) {
      const auto camera = testing::make_camera(width, width * 3 / 4, policy);
      const Isometry3 T = tilted(testing::camera_looking_along_x(Vec3(0.02, 0.03, 0.01)), 0.05, 0.04, 0.0);
      auto rays = testing::render(camera, T, {box_primitive(Vec3(2.43, -50, -50), Vec3(2.5, 50, 50))});
      for (int pick = 0; pick < 3; ++pick) {  // the centre, off centre, at the image's edge
        const int u = pick == 0 ? width / 2 : pick == 1 ? width / 3 : 0, v = pick == 2 ? 5 : width * 3 / 8;
        const std::size_t k = std::size_t(v) * width + u;
        rays.range.value[k] = std::numeric_limits<float>::quiet_NaN(), rays.label[k] = RayLabel::none;
      }
      free += check(lattice, camera, T, rays, "invalid pixels width " + std::to_string(width));
    }
  EXPECT_GT(free, 1000u);
}

//! Depth discontinuities: a near box's silhouette before a far wall, a floor label, a too-close return, at a tilt.
TEST(SensorSetsOracle, DepthDiscontinuities) {
  std::size_t free = 0;
  for (double r : {0.1, 0.05}) {
    const Lattice lattice(r, Box{Vec3(-0.2, -1.2, -1.0), Vec3(3.4, 1.2, 1.0)});
    for (int width : {80, 24}) {
      auto camera = testing::make_camera(width, width * 3 / 4);
      camera.noise = sensor::NoiseModel{0.0, 0.0, 0.003, 3.0};
      const Isometry3 T = tilted(testing::camera_looking_along_x(Vec3(0.0, 0.0, 0.2)), -0.1, 0.2, 0.1);
      auto rays = testing::render(camera, T,
                                  {box_primitive(Vec3(1.02, -0.31, -0.19), Vec3(1.26, 0.07, 0.33)),
                                   box_primitive(Vec3(1.6, 0.3, -0.5), Vec3(2.0, 0.6, 0.0), RayLabel::robot),
                                   box_primitive(Vec3(-5, -5, -5), Vec3(5, 5, -0.6), RayLabel::floor),
                                   box_primitive(Vec3(3.01, -50, -50), Vec3(3.1, 50, 50))});
      rays.range.value[3] = 0.2f, rays.label[3] = RayLabel::obstacle;  // closer than range min: an obstacle there
      free +=
          check(lattice, camera, T, rays, "discontinuities r " + std::to_string(r) + " width " + std::to_string(width));
    }
  }
  EXPECT_GT(free, 1000u);
}

//! A camera at a lattice vertex whose rays have slopes of whole tenths: they run along cell edges and through cell
//! corners, touching cells they do not cross. Such a touch certifies nothing.
TEST(SensorSetsOracle, RaysAlongCellEdgesAndThroughCorners) {
  std::size_t free = 0;
  for (double r : {0.1, 0.05, 0.2}) {
    const Lattice lattice(r, Box{Vec3(-0.4, -1.6, -1.6), Vec3(3.6, 1.6, 1.6)});
    sensor::Sensor camera = testing::make_camera(11, 9);
    auto& model = std::get<sensor::DepthCamera>(camera.model);
    model.fx = model.fy = 10.0, model.cx = 5.0, model.cy = 4.0, model.range_min = 0.3;
    for (double wall : {3.0, 2.55}) {
      const Isometry3 T = testing::camera_looking_along_x(Vec3::Zero());
      const auto rays = testing::render(camera, T, {box_primitive(Vec3(wall, -50, -50), Vec3(wall + 0.5, 50, 50))});
      free += check(lattice, camera, T, rays, "edges r " + std::to_string(r) + " wall " + std::to_string(wall));
    }
  }
  EXPECT_GT(free, 50u);
}

//! The lidar, tilted (node hierarchy, its rays walked cell by cell) and upright (column by column; once with a
//! horizontal row in a lattice plane), with thin obstacles and missing beams, 4° and 1° azimuth steps, at 0.2, 0.1
//! and 0.05 m.
TEST(SensorSetsOracle, Lidar) {
  std::size_t free = 0;
  int trial = 0;
  for (double r : {0.2, 0.1, 0.05})
    for (int pose = 0; pose < 3; ++pose) {
      ++trial;
      const Lattice lattice(r, r < 0.07 ? Box{Vec3(-1.2, -1.2, -0.4), Vec3(1.2, 1.2, 0.6)}
                                        : Box{Vec3(-3.0, -3.0, -0.6), Vec3(3.0, 3.0, 1.0)});
      sensor::Sensor s = testing::make_lidar(trial % 2 ? InvalidPolicy::free : InvalidPolicy::unknown);
      auto& lidar = std::get<sensor::Lidar>(s.model);
      if (trial % 3 == 0) {
        lidar.azimuth_increment = M_PI / 180.0, lidar.azimuth_count = 360;
      } else {
        lidar.azimuth_increment = 4.0 * M_PI / 180.0, lidar.azimuth_count = 90;
      }
      Isometry3 T = Isometry3::Identity();
      T.translation() = Vec3(0.03, -0.02, 0.21);
      if (pose == 1) T.linear() = tilted(T, 0.3, 0.12, -0.08).linear();
      if (pose == 2) {  // a horizontal row of rays in a lattice plane: they run in cell faces, crossing no cell
        lidar.elevation_min = -16.0 * M_PI / 180.0;
        T.translation().z() = 0.2;
      }
      auto rays = testing::render(
          s, T,
          {box_primitive(Vec3(1.0, -0.4, -1.0), Vec3(1.003, 0.3, 1.0)),   // a thin plate
           box_primitive(Vec3(-0.7, 0.5, -1.0), Vec3(-0.66, 0.54, 1.0)),  // a pole
           Primitive{Primitive::Shape::sphere, Box{}, Vec3(0.2, -0.9, 0.3), 0.15, RayLabel::robot},
           box_primitive(Vec3(-1.9, -1.0, -0.36), Vec3(-0.9, 1.0, -0.35)),  // a table top, seen by steep rows
           box_primitive(Vec3(2.43, -50, -50), Vec3(2.5, 50, 50))});
      for (std::size_t k = 0; k < rays.label.size(); k += 37) {
        rays.range.value[k] = std::numeric_limits<float>::quiet_NaN(), rays.label[k] = RayLabel::none;
      }
      free += check(lattice, s, T, rays, "lidar r " + std::to_string(r) + " pose " + std::to_string(pose));
    }
  EXPECT_GT(free, 1000u);
}

//! The planar laser: strict frees nothing; paper frees cells its rays cross — with the plane through cell
//! interiors, on a lattice plane, and tilted — before a wall and a thin pole, with missing beams under each policy.
TEST(SensorSetsOracle, Laser) {
  std::size_t free = 0;
  for (double r : {0.1, 0.05})
    for (int pose = 0; pose < 3; ++pose) {
      const Lattice lattice(r, Box{Vec3(-2.0, -2.0, -0.5), Vec3(3.2, 2.0, 0.5)});
      sensor::Sensor s = testing::make_laser(pose == 0   ? InvalidPolicy::free
                                             : pose == 1 ? InvalidPolicy::unknown
                                                         : InvalidPolicy::obstacle);
      Isometry3 T = Isometry3::Identity();
      T.translation() = Vec3(0.01, 0.02, pose == 1 ? 0.0 : 0.5 * r);
      if (pose == 2) T.linear() = tilted(T, 0.4, 0.02, 0.03).linear();
      auto rays = testing::render(s, T,
                                  {box_primitive(Vec3(2.41, -50, -1), Vec3(2.5, 50, 1)),
                                   box_primitive(Vec3(1.0, 0.3, -1), Vec3(1.01, 0.31, 1))});
      for (std::size_t k = 0; k < rays.label.size(); k += 29) {
        rays.range.value[k] = std::numeric_limits<float>::quiet_NaN(), rays.label[k] = RayLabel::none;
      }
      const Oracle oracle(lattice, s, T, rays);
      for (FreeSpace mode : {FreeSpace::strict, FreeSpace::paper}) {
        const std::string what = "laser r " + std::to_string(r) + " pose " + std::to_string(pose);
        const PreparedRays prepared = prepare_rays(lattice, s, T, rays, Config{mode});
        const SensorSets fast = compute_sensor_sets(prepared, Config{mode});
        EXPECT_EQ(violations(oracle, rays, fast, mode, what), 0u);
        EXPECT_EQ(violations(oracle, rays, detail::compute_sensor_sets_by_voxels(prepared, Config{mode}), mode,
                             what + " by voxels"),
                  0u);
        if (mode == FreeSpace::paper) free += closerange::count(fast.F);
      }
    }
  EXPECT_GT(free, 1000u);
}

}  // namespace
}  // namespace closerange::classify
