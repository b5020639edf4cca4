#include <gtest/gtest.h>
#include <closerange/classify/projection.hpp>
#include <closerange/classify/ray_traversal.hpp>

#include "classify/scene.hpp"

namespace closerange::classify {
namespace {

using filter::RayLabel;
using sensor::InvalidPolicy;
using testing::Primitive;

const Lattice kLattice(0.1, Box{Vec3(-0.5, -1.5, -1.5), Vec3(4.5, 1.5, 1.5)});
const Vec3 kEye(0.05, 0.05, 0.05);  // a cell centre, so that no ray runs along cell faces

Primitive wall_at_x(double x, RayLabel label = RayLabel::obstacle) {
  return Primitive{Primitive::Shape::box, Box{Vec3(x, -50, -50), Vec3(x + 1.0, 50, 50)}, Vec3::Zero(), 0.0, label};
}

bool at(const VoxelMask& mask, int x, int y, int z) { return mask[kLattice.index(Vec3i(x, y, z))] != 0; }

std::vector<Method> both_methods() { return {Method::projection, Method::traversal}; }

TEST(SensorSets, WallBeforeCamera) {
  const auto camera = testing::make_camera(64, 48);
  const Isometry3 T = testing::camera_looking_along_x(kEye);
  const auto rays = testing::render(camera, T, {wall_at_x(2.95)});
  for (Method method : both_methods()) {
    SCOPED_TRACE(method == Method::projection ? "projection" : "traversal");
    const SensorSets s = compute_sensor_sets(kLattice, camera, T, rays, Config{FreeSpace::strict, method});
    EXPECT_TRUE(at(s.P, 29, 0, 0));
    EXPECT_TRUE(at(s.O, 29, 0, 0));
    EXPECT_TRUE(at(s.O, 35, 0, 0));  // behind the wall
    EXPECT_FALSE(at(s.F, 35, 0, 0));
    EXPECT_FALSE(at(s.O, 20, 0, 0));
    EXPECT_TRUE(at(s.F, 20, 0, 0));  // in front of it
    EXPECT_TRUE(at(s.F, 28, 0, 0));  // its far face 2.9 m < the wall's 2.95
    EXPECT_FALSE(at(s.F, 2, 0, 0));  // before range min
    EXPECT_TRUE(at(s.V, 20, 0, 0));
    EXPECT_EQ(closerange::count(s.R), 0u);
    EXPECT_EQ(closerange::count(s.U), 0u);
    for (std::size_t i = 0; i < kLattice.size(); ++i) {
      const Vec3i c = kLattice.cell(i);
      if (s.F[i]) {
        EXPECT_LE(c.x(), 28);
      }
      if (s.P[i]) {
        EXPECT_EQ(c.x(), 29);
      }
      if (s.O[i]) {
        EXPECT_GE(c.x(), 29);
      }
      EXPECT_FALSE(s.F[i] && (s.O[i] || s.R[i] || s.U[i]));
    }
  }
}

//! True when the segment from the eye to q passes through `box` before q (q in the box's shadow).
bool shadowed(const Box& box, const Vec3& q) {
  Primitive p{Primitive::Shape::box, box};
  return testing::hit(p, kEye, q - kEye) < 1.0;
}

TEST(SensorSets, BoxCastsWedge) {
  const auto camera = testing::make_camera(320, 240);
  const Isometry3 T = testing::camera_looking_along_x(kEye);
  const Box block{Vec3(1.5, -0.25, -0.25), Vec3(1.7, 0.35, 0.35)};
  for (RayLabel label : {RayLabel::obstacle, RayLabel::robot}) {
    const auto rays = testing::render(
        camera, T, {Primitive{Primitive::Shape::box, block, Vec3::Zero(), 0.0, label}, wall_at_x(3.95)});
    const SensorSets s = compute_sensor_sets(kLattice, camera, T, rays, Config{});
    const VoxelMask& hidden = label == RayLabel::obstacle ? s.O : s.R;
    int in_wedge = 0, clear = 0;
    for (int x = 15; x < 39; ++x)
      for (int y = -6; y <= 6; ++y)
        for (int z = -6; z <= 6; ++z) {
          const Box c = kLattice.cell_box(Vec3i(x, y, z));
          // Every corner in the shadow: the cell is hidden by the block.
          bool all = true, any = false;
          for (int k = 0; k < 8; ++k) {
            const Vec3 q(k & 1 ? c.max.x() : c.min.x(), k & 2 ? c.max.y() : c.min.y(), k & 4 ? c.max.z() : c.min.z());
            const bool sh = shadowed(block, q);
            all = all && sh, any = any || sh;
          }
          // Clear: the cell grown by a cell on each side is nowhere in the shadow (bracketing rays).
          bool near_shadow = false, in_view = c.min.x() >= 0.7;
          const auto& model = std::get<sensor::DepthCamera>(camera.model);
          for (double fx : {-0.1, 0.0, 0.1, 0.2})
            for (double fy : {-0.1, 0.0, 0.1, 0.2})
              for (double fz : {-0.1, 0.0, 0.1, 0.2}) {
                const Vec3 q = c.min + Vec3(fx, fy, fz);
                near_shadow = near_shadow || shadowed(block, q);
                const auto pr = model.project(T.inverse() * q);
                in_view =
                    in_view && pr && pr->u > 1 && pr->u < model.width - 2 && pr->v > 1 && pr->v < model.height - 2;
              }
          const int idx = static_cast<int>(kLattice.index(Vec3i(x, y, z)));
          if (all && x >= 17) {
            ++in_wedge;
            EXPECT_TRUE(hidden[idx]) << x << " " << y << " " << z;
            EXPECT_FALSE(s.F[idx]);
          }
          if (!any && !near_shadow && in_view && x < 39) {
            ++clear;
            EXPECT_TRUE(s.F[idx]) << x << " " << y << " " << z;
            EXPECT_FALSE(hidden[idx]);
          }
        }
    EXPECT_GT(in_wedge, 50);
    EXPECT_GT(clear, 100);
    if (label == RayLabel::robot) {  // robot-occluded, not obstacle-occluded, before the wall
      EXPECT_TRUE(s.R[kLattice.index(Vec3i(25, 0, 0))]);
      EXPECT_FALSE(s.O[kLattice.index(Vec3i(25, 0, 0))]);
      EXPECT_FALSE(s.P[kLattice.index(Vec3i(15, 0, 0))]);
      EXPECT_TRUE(s.O[kLattice.index(Vec3i(40, -10, 0))]);  // behind the wall, beside the shadow
      EXPECT_FALSE(s.O[kLattice.index(Vec3i(40, 0, 0))]);   // behind the wall, in the robot's shadow
    } else {
      EXPECT_TRUE(s.P[kLattice.index(Vec3i(15, 0, 0))]);
      EXPECT_EQ(closerange::count(s.R), 0u);
    }
  }
}

filter::LabelledRays all_nan(const sensor::Sensor& sensor) {
  return testing::render(sensor, Isometry3::Identity(), {});
}

TEST(SensorSets, InvalidPoliciesOnAllNanImage) {
  const Isometry3 T = testing::camera_looking_along_x(kEye);
  for (Method method : both_methods()) {
    for (InvalidPolicy policy : {InvalidPolicy::unknown, InvalidPolicy::free, InvalidPolicy::obstacle}) {
      auto camera = testing::make_camera(64, 48, policy);
      camera.noise = sensor::NoiseModel{0.01, 0.0, 0.0, 3.0};
      const SensorSets s = compute_sensor_sets(kLattice, camera, T, all_nan(camera), Config{FreeSpace::strict, method});
      const std::size_t idx = kLattice.index(Vec3i(20, 0, 0));
      EXPECT_EQ(closerange::count(s.P), 0u);
      EXPECT_GT(closerange::count(s.V), 100u);
      if (policy == InvalidPolicy::unknown) {
        EXPECT_TRUE(s.U[idx]);
        EXPECT_EQ(closerange::count(s.F), 0u);
        EXPECT_EQ(closerange::count(s.O), 0u);
      } else if (policy == InvalidPolicy::free) {
        EXPECT_TRUE(s.F[idx]);  // the box ends at 4.5 m < 7 m − margin: nothing hidden inside it
        EXPECT_EQ(closerange::count(s.O), 0u);
        EXPECT_EQ(closerange::count(s.U), 0u);
      } else {
        EXPECT_TRUE(s.O[idx]);
        EXPECT_EQ(closerange::count(s.F), 0u);
        EXPECT_EQ(testing::count_not_in(s.V, s.O), 0u);  // everything in view past range min is O
      }
    }
  }
}

TEST(SensorSets, PartlyInvalidImage) {
  const Isometry3 T = testing::camera_looking_along_x(kEye);
  // The wall covers the right half of the image only (optical x right = −y of B).
  const Primitive half_wall{Primitive::Shape::box, Box{Vec3(2.95, -50, -50), Vec3(3.95, 0.05, 50)}};
  for (Method method : both_methods()) {
    const auto camera = testing::make_camera(64, 48, InvalidPolicy::unknown);
    const SensorSets s = compute_sensor_sets(kLattice, camera, T, testing::render(camera, T, {half_wall}),
                                             Config{FreeSpace::strict, method});
    EXPECT_TRUE(s.U[kLattice.index(Vec3i(20, 4, 0))]);  // left: no return, unknown
    EXPECT_FALSE(s.F[kLattice.index(Vec3i(20, 4, 0))]);
    EXPECT_TRUE(s.F[kLattice.index(Vec3i(20, -4, 0))]);  // right: before the wall, free
    EXPECT_TRUE(s.O[kLattice.index(Vec3i(33, -4, 0))]);
    EXPECT_FALSE(s.U[kLattice.index(Vec3i(20, -4, 0))]);
  }
}

TEST(SensorSets, PlanarLaserStrictNeverFrees) {
  const auto laser = testing::make_laser(InvalidPolicy::free);
  Isometry3 T = Isometry3::Identity();
  T.translation() = Vec3(0.03, 0.04, 0.05);  // the scan plane z = 0.05 cuts the cells of z index 0
  const auto rays = testing::render(laser, T, {wall_at_x(2.95)});
  const SensorSets strict = classify_projection(kLattice, laser, T, rays, Config{FreeSpace::strict});
  const SensorSets paper = classify_projection(kLattice, laser, T, rays, Config{FreeSpace::paper});
  const SensorSets trav = classify_traversal(kLattice, laser, T, rays, Config{FreeSpace::paper});
  EXPECT_EQ(closerange::count(strict.F), 0u);
  EXPECT_TRUE(paper.F[kLattice.index(Vec3i(20, 0, 0))]);
  EXPECT_FALSE(paper.F[kLattice.index(Vec3i(20, 0, 1))]);  // off the plane
  EXPECT_TRUE(paper.O[kLattice.index(Vec3i(29, 0, 0))]);
  EXPECT_TRUE(paper.P[kLattice.index(Vec3i(29, 0, 0))]);
  EXPECT_EQ(testing::count_not_in(paper.F, trav.F), 0u);
  EXPECT_EQ(testing::count_not_in(trav.O, paper.O), 0u);
  EXPECT_GT(closerange::count(paper.F), 100u);
}

TEST(SensorSets, NoiseMarginMovesFreeBoundary) {
  const Isometry3 T = testing::camera_looking_along_x(kEye);
  auto camera = testing::make_camera(64, 48);
  camera.noise = sensor::NoiseModel{0.1, 0.0, 0.0, 3.0};  // free space ends 0.3 m before the wall, at 2.6 m
  for (Method method : both_methods()) {
    const SensorSets s = compute_sensor_sets(kLattice, camera, T, testing::render(camera, T, {wall_at_x(2.95)}),
                                             Config{FreeSpace::strict, method});
    EXPECT_TRUE(s.F[kLattice.index(Vec3i(24, 0, 0))]);
    EXPECT_FALSE(s.F[kLattice.index(Vec3i(27, 0, 0))]);
    EXPECT_TRUE(s.O[kLattice.index(Vec3i(27, 0, 0))]);  // the margin is counted hidden
    EXPECT_FALSE(s.P[kLattice.index(Vec3i(27, 0, 0))]);
  }
}

TEST(SensorSets, PointsBeyondTheBox) {
  const Isometry3 T = testing::camera_looking_along_x(kEye);
  const auto camera = testing::make_camera(64, 48);
  for (Method method : both_methods()) {
    const SensorSets s = compute_sensor_sets(kLattice, camera, T, testing::render(camera, T, {wall_at_x(6.5)}),
                                             Config{FreeSpace::strict, method});
    EXPECT_EQ(closerange::count(s.P), 0u);
    EXPECT_EQ(closerange::count(s.O), 0u);
    EXPECT_TRUE(s.F[kLattice.index(Vec3i(44, 0, 0))]);  // their rays still cross the box
  }
}

TEST(SensorSets, Degenerate) {
  const auto camera = testing::make_camera(64, 48);
  const auto laser = testing::make_laser();
  // Empty scan (no returns at all) with the laser's default `free`, and a ray along a cell edge.
  Isometry3 in_cells = Isometry3::Identity();
  in_cells.translation() = Vec3(0.0, 0.0, 0.05);
  const SensorSets empty = compute_sensor_sets(kLattice, laser, in_cells, all_nan(laser), Config{FreeSpace::paper});
  EXPECT_EQ(closerange::count(empty.O), 0u);
  EXPECT_GT(closerange::count(empty.F), 0u);
  // The scan plane on cell faces (z = 0): the projection certifies nothing there (no ray crosses a cell's
  // interior), the traversal calls cells free; containment holds.
  const SensorSets face_p =
      compute_sensor_sets(kLattice, laser, Isometry3::Identity(), all_nan(laser), Config{FreeSpace::paper});
  const SensorSets face_t =
      classify_traversal(kLattice, laser, Isometry3::Identity(), all_nan(laser), Config{FreeSpace::paper});
  EXPECT_EQ(testing::count_not_in(face_p.F, face_t.F), 0u);
  EXPECT_EQ(testing::count_not_in(face_t.U, face_p.U), 0u);
  const Isometry3 on_edge = testing::camera_looking_along_x(Vec3::Zero());
  const auto rays = testing::render(camera, on_edge, {wall_at_x(3.0)});
  const SensorSets proj = classify_projection(kLattice, camera, on_edge, rays);
  const SensorSets trav = classify_traversal(kLattice, camera, on_edge, rays);
  EXPECT_EQ(proj.P, trav.P);
  EXPECT_EQ(testing::count_not_in(trav.O, proj.O), 0u);
  EXPECT_EQ(testing::count_not_in(proj.F, trav.F), 0u);
  // Sensor outside the box, looking in.
  const Isometry3 outside = testing::camera_looking_along_x(Vec3(-3.0, 0.05, 0.05));
  const auto rays_out = testing::render(camera, outside, {wall_at_x(2.95)});
  const SensorSets po = classify_projection(kLattice, camera, outside, rays_out);
  const SensorSets to = classify_traversal(kLattice, camera, outside, rays_out);
  EXPECT_TRUE(po.F[kLattice.index(Vec3i(10, 0, 0))]);
  EXPECT_TRUE(po.O[kLattice.index(Vec3i(35, 0, 0))]);
  EXPECT_EQ(po.P, to.P);
  EXPECT_EQ(testing::count_not_in(to.O, po.O), 0u);
  EXPECT_EQ(testing::count_not_in(po.F, to.F), 0u);
  // Sensor facing away from the box: nothing.
  const Isometry3 away =
      testing::camera_looking_along_x(Vec3(-1.0, 0.05, 0.05)) * Isometry3(Eigen::AngleAxisd(M_PI, Vec3::UnitY()));
  const SensorSets none = classify_projection(kLattice, camera, away, testing::render(camera, away, {}));
  EXPECT_EQ(closerange::count(none.V), 0u);
  // Wrong sizes are errors naming the field.
  filter::LabelledRays bad = rays;
  bad.label.pop_back();
  EXPECT_THROW(classify_projection(kLattice, camera, on_edge, bad), std::invalid_argument);
  const VoxelMask small(3, 1);
  Config restricted;
  restricted.restrict_to = small;
  EXPECT_THROW(classify_projection(kLattice, camera, on_edge, rays, restricted), std::invalid_argument);
}

TEST(SensorSets, RestrictTo) {
  const Isometry3 T = testing::camera_looking_along_x(kEye);
  const auto camera = testing::make_camera(64, 48);
  const auto rays = testing::render(camera, T, {wall_at_x(2.95)});
  VoxelMask mask(kLattice.size(), 0);
  for (std::size_t i = 0; i < mask.size(); i += 3) mask[i] = 1;
  Config config;
  config.restrict_to = mask;
  const SensorSets full = classify_projection(kLattice, camera, T, rays);
  const SensorSets part = classify_projection(kLattice, camera, T, rays, config);
  for (std::size_t i = 0; i < mask.size(); ++i) {
    ASSERT_EQ(part.O[i], mask[i] ? full.O[i] : 0);
    ASSERT_EQ(part.F[i], mask[i] ? full.F[i] : 0);
    ASSERT_EQ(part.P[i], mask[i] ? full.P[i] : 0);
  }
}

}  // namespace
}  // namespace closerange::classify
