#include <closerange/classify/projection.hpp>
#include <closerange/classify/ray_traversal.hpp>
#include <gtest/gtest.h>

#include "classify/scene.hpp"

namespace closerange::classify {
namespace {

using testing::Primitive;
using filter::RayLabel;
using sensor::InvalidPolicy;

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
    const SensorSets s = classify(kLattice, camera, T, rays, Config{FreeSpace::strict, method});
    EXPECT_TRUE(at(s.P, 29, 0, 0));
    EXPECT_TRUE(at(s.O, 29, 0, 0));
    EXPECT_TRUE(at(s.O, 35, 0, 0));   // behind the wall
    EXPECT_FALSE(at(s.F, 35, 0, 0));
    EXPECT_FALSE(at(s.O, 20, 0, 0));
    EXPECT_TRUE(at(s.F, 20, 0, 0));   // in front of it
    EXPECT_TRUE(at(s.F, 28, 0, 0));   // its far face 2.9 m < the wall's 2.95
    EXPECT_FALSE(at(s.F, 2, 0, 0));   // before range min
    EXPECT_TRUE(at(s.V, 20, 0, 0));
    EXPECT_EQ(closerange::count(s.R), 0u);
    EXPECT_EQ(closerange::count(s.U), 0u);
    for (std::size_t i = 0; i < kLattice.size(); ++i) {
      const Vec3i c = kLattice.cell(i);
      if (s.F[i]) EXPECT_LE(c.x(), 28);
      if (s.P[i]) EXPECT_EQ(c.x(), 29);
      if (s.O[i]) EXPECT_GE(c.x(), 29);
      EXPECT_FALSE(s.F[i] && (s.O[i] || s.R[i] || s.U[i]));
    }
  }
}

}  // namespace
}  // namespace closerange::classify
