#include <closerange/core/lattice.hpp>

#include <gtest/gtest.h>
#include <octomap/OcTree.h>
#include <cmath>
#include <string>

namespace closerange {
namespace {

TEST(Lattice, WidensBoxOutwardToWholeCells) {
  const Lattice lattice(0.1, Box{Vec3(-2.55, -2.5, 0.0), Vec3(2.5, 2.51, 2.2)});
  EXPECT_EQ(lattice.min_cell(), Vec3i(-26, -25, 0));
  EXPECT_EQ(lattice.dims(), Vec3i(51, 51, 22));
  EXPECT_LE(lattice.bounds().min.x(), -2.55);
  EXPECT_GE(lattice.bounds().max.y(), 2.51);
}

TEST(Lattice, CellsMatchOctomapKeys) {
  const double r = 0.05;
  const Lattice lattice(r, Box{Vec3(-1, -1, -1), Vec3(1, 1, 1)});
  octomap::OcTree tree(r);
  for (const Vec3& p : {Vec3(0.0, 0.0, 0.0), Vec3(-0.05, 0.049999, 0.3), Vec3(-0.999, 0.731, -0.0001)}) {
    // OctoMap's double overload (its point3d is float, which moves points near a border).
    const auto ours = lattice.octomap_key(lattice.cell_of(p));
    for (int a = 0; a < 3; ++a) EXPECT_EQ(ours[a], tree.coordToKey(p[a])) << "axis " << a << " point " << p.transpose();
  }
}

TEST(Lattice, IndexRoundTrips) {
  const Lattice lattice(0.1, Box{Vec3(-0.5, -0.3, 0.0), Vec3(0.5, 0.3, 0.4)});
  for (std::size_t i = 0; i < lattice.size(); ++i) {
    ASSERT_TRUE(lattice.contains(lattice.cell(i)));
    ASSERT_EQ(lattice.index(lattice.cell(i)), i);
  }
}

TEST(Lattice, RejectsImpossibleBoxes) {
  EXPECT_THROW(Lattice(0.0, Box{Vec3::Zero(), Vec3::Ones()}), std::invalid_argument);
  EXPECT_THROW(Lattice(0.1, Box{Vec3::Ones(), Vec3::Zero()}), std::invalid_argument);
  EXPECT_THROW(Lattice(0.01, Box{Vec3(-400, 0, 0), Vec3(1, 1, 1)}), std::invalid_argument);
}

TEST(Lattice, RefusesMoreCellsThanItMayHave) {
  // 10^12 cells (10 000 per axis at 1 mm, inside the key range): refused before any set is allocated.
  try {
    Lattice(0.001, Box{Vec3(-5, -5, -5), Vec3(5, 5, 5)});
    FAIL() << "no error";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("1000000000000 cells"), std::string::npos) << e.what();
  }
  const double side = std::cbrt(static_cast<double>(Lattice::kMaxCells)) * 0.1 - 0.15;  // just below the limit
  EXPECT_LE(Lattice(0.1, Box{Vec3::Zero(), Vec3::Constant(side)}).size(), Lattice::kMaxCells);
}

}  // namespace
}  // namespace closerange
