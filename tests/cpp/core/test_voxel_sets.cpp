#include <gtest/gtest.h>
#include <closerange/core/voxel_sets.hpp>

#include <stdexcept>

namespace closerange {
namespace {

TEST(VoxelSets, CentresAreTheMembersCellCentresInIndexOrder) {
  const Lattice lattice(0.5, Box{Vec3(-1.0, 0.0, 0.0), Vec3(1.0, 1.0, 0.5)});  // 4 x 2 x 1 cells
  VoxelMask mask(lattice.size(), 0);
  mask[lattice.index(Vec3i(-2, 0, 0))] = 1;
  mask[lattice.index(Vec3i(1, 1, 0))] = 7;  // any nonzero byte is a member
  const Points3 c = centres(lattice, mask);
  ASSERT_EQ(c.rows(), 2);
  EXPECT_TRUE(c.row(0).isApprox(Eigen::RowVector3d(-0.75, 0.25, 0.25)));
  EXPECT_TRUE(c.row(1).isApprox(Eigen::RowVector3d(0.75, 0.75, 0.25)));
  EXPECT_EQ(centres(lattice, VoxelMask(lattice.size(), 0)).rows(), 0);
  EXPECT_THROW(centres(lattice, VoxelMask(3, 1)), std::invalid_argument);
}

TEST(VoxelSets, DifferenceKeepsWhatTheSecondLacks) {
  const VoxelMask a{1, 1, 0, 0, 5}, b{0, 1, 1, 0, 0};
  EXPECT_EQ(difference(a, b), (VoxelMask{1, 0, 0, 0, 1}));
  EXPECT_EQ(difference(a, a), VoxelMask(5, 0));
  EXPECT_THROW(difference(a, VoxelMask(4, 0)), std::invalid_argument);
}

}  // namespace
}  // namespace closerange
