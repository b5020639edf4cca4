#include <gtest/gtest.h>
#include <closerange/map/obstacle_octree.hpp>

#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <tuple>
#include <vector>

namespace closerange::map {
namespace {

namespace fs = std::filesystem;

fs::path temp_dir(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() / ("closerange_map_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

// Random sets with solid clusters (so that pruning happens) and scattered cells.
struct RandomSets {
  VoxelMask occupied, free;
};
RandomSets random_sets(const Lattice& lattice, uint32_t seed) {
  std::mt19937 rng(seed);
  RandomSets s{VoxelMask(lattice.size(), 0), VoxelMask(lattice.size(), 0)};
  std::uniform_int_distribution<int> pick(0, static_cast<int>(lattice.size()) - 1);
  for (int k = 0; k < 60; ++k) s.occupied[pick(rng)] = 1;
  for (int k = 0; k < 200; ++k) s.free[pick(rng)] = 1;  // some overlap occupied: occupied wins
  const Vec3i d = lattice.dims();
  for (int z = 0; z < d.z(); ++z)
    for (int y = 0; y < d.y(); ++y)
      for (int x = 0; x < d.x(); ++x) {
        const std::size_t i = lattice.index(lattice.min_cell() + Vec3i(x, y, z));
        if (x >= 2 && x < 10 && y >= 3 && y < 11 && z < 8) s.free[i] = 1;                // a free slab
        if (x >= 12 && x < 16 && y >= 4 && y < 8 && z >= 2 && z < 6) s.occupied[i] = 1;  // a solid box
      }
  return s;
}

TEST(ObstacleOctree, BottomUpTreeIsBitIdenticalToOctomapInsertPrune) {
  // An unaligned box with negative cells, so that partial top-level nodes occur.
  const Lattice lattice(0.1, Box{Vec3(-0.73, -1.21, -0.05), Vec3(1.12, 0.64, 0.97)});
  for (uint32_t seed : {1u, 2u, 3u}) {
    const RandomSets s = random_sets(lattice, seed);
    const ObstacleOctree ours(lattice, {&s.occupied, &s.free});
    const auto reference = build_octree_reference(lattice, {&s.occupied, &s.free});
    std::ostringstream ref_bytes(std::ios::binary);
    ASSERT_TRUE(reference->writeBinaryConst(ref_bytes));
    EXPECT_EQ(ours.num_nodes(), reference->size());
    EXPECT_EQ(ours.num_leaf_nodes(), reference->getNumLeafNodes());
    EXPECT_EQ(ours.to_bt_bytes(), ref_bytes.str()) << "seed " << seed;
  }
}

// The pipeline's fast path: a window holding every member gives the same tree byte for byte.
TEST(ObstacleOctree, WindowOfTheMembersGivesTheSameTree) {
  const Lattice lattice(0.1, Box{Vec3(-0.73, -1.21, -0.05), Vec3(1.12, 0.64, 0.97)});
  for (uint32_t seed : {1u, 2u, 3u}) {
    const RandomSets s = random_sets(lattice, seed);
    VoxelMask either(lattice.size());
    for (std::size_t k = 0; k < either.size(); ++k) either[k] = s.occupied[k] | s.free[k];
    const fuse::CellWindow w = fuse::bounding_window(lattice, either);
    const ObstacleOctree whole(lattice, {&s.occupied, &s.free});
    const ObstacleOctree windowed(lattice, {&s.occupied, &s.free, &w});
    EXPECT_EQ(windowed.to_bt_bytes(), whole.to_bt_bytes()) << "seed " << seed;
    EXPECT_EQ(windowed.num_nodes(), whole.num_nodes());
  }
  // Only occupied cells in a small window, away from the lattice's faces.
  VoxelMask occupied(lattice.size(), 0);
  for (int x = 4; x < 9; ++x) occupied[lattice.index(lattice.min_cell() + Vec3i(x, 5, 3))] = 1;
  const fuse::CellWindow w = fuse::bounding_window(lattice, occupied);
  EXPECT_EQ(ObstacleOctree(lattice, {&occupied, nullptr, &w}).to_bt_bytes(),
            ObstacleOctree(lattice, {&occupied, nullptr}).to_bt_bytes());
  const fuse::CellWindow outside{Vec3i::Zero(), lattice.dims() + Vec3i::Ones()};
  EXPECT_THROW(ObstacleOctree(lattice, {&occupied, nullptr, &outside}), std::invalid_argument);
}

// The pipeline's path: the tree from bit sets, with and without the members' window, is the tree of the
// masks byte for byte (OctoMap's insert + prune, the test above).
TEST(ObstacleOctree, BitSetsGiveTheTreeOfTheMasks) {
  const Lattice lattice(0.1, Box{Vec3(-0.73, -1.21, -0.05), Vec3(1.12, 0.64, 0.97)});
  for (uint32_t seed : {1u, 2u, 3u, 4u}) {
    const RandomSets s = random_sets(lattice, seed);
    const fuse::CellBits occupied = fuse::pack(s.occupied), free = fuse::pack(s.free);
    VoxelMask either(lattice.size());
    for (std::size_t k = 0; k < either.size(); ++k) either[k] = s.occupied[k] | s.free[k];
    const fuse::CellWindow w = fuse::bounding_window(lattice, either);
    const ObstacleOctree masks(lattice, OctreeCells{&s.occupied, &s.free});
    for (const fuse::CellWindow* within : {static_cast<const fuse::CellWindow*>(nullptr), &w}) {
      const ObstacleOctree bits(lattice, OctreeBits{&occupied, &free, within});
      EXPECT_EQ(bits.to_bt_bytes(), masks.to_bt_bytes()) << "seed " << seed;
      EXPECT_EQ(bits.num_nodes(), masks.num_nodes());
      EXPECT_EQ(bits.num_leaf_nodes(), masks.num_leaf_nodes());
    }
    const ObstacleOctree occupied_only(lattice, OctreeBits{&occupied, nullptr});
    EXPECT_EQ(occupied_only.to_bt_bytes(), ObstacleOctree(lattice, OctreeCells{&s.occupied, nullptr}).to_bt_bytes());
  }
  // Sparse sets (the pyramid is built over their bounding box alone): one cell at each corner of the
  // lattice, a few cells in a corner, a loose window around them; against OctoMap's insert + prune.
  const Vec3i d = lattice.dims();
  std::vector<std::vector<Vec3i>> sparse;
  for (int c = 0; c < 8; ++c)
    sparse.push_back({Vec3i(c & 1 ? d.x() - 1 : 0, c & 2 ? d.y() - 1 : 0, c & 4 ? d.z() - 1 : 0)});
  sparse.push_back({Vec3i(1, 2, 3), Vec3i(2, 2, 3), Vec3i(3, 3, 4), Vec3i(0, 0, 0)});
  sparse.push_back({Vec3i(d.x() - 2, d.y() - 1, 2), Vec3i(d.x() - 1, d.y() - 3, 1), Vec3i(5, d.y() - 1, d.z() - 1)});
  for (std::size_t s_i = 0; s_i < sparse.size(); ++s_i) {
    VoxelMask occ(lattice.size(), 0), fr(lattice.size(), 0);
    for (std::size_t j = 0; j < sparse[s_i].size(); ++j)
      (j % 2 == 0 ? occ : fr)[lattice.index(lattice.min_cell() + sparse[s_i][j])] = 1;
    const auto reference = build_octree_reference(lattice, {&occ, &fr});
    std::ostringstream ref_bytes(std::ios::binary);
    ASSERT_TRUE(reference->writeBinaryConst(ref_bytes));
    const fuse::CellBits ob = fuse::pack(occ), fb = fuse::pack(fr);
    const fuse::CellWindow loose = fuse::CellWindow::all(lattice);
    for (const fuse::CellWindow* within : {static_cast<const fuse::CellWindow*>(nullptr), &loose}) {
      const ObstacleOctree bits(lattice, OctreeBits{&ob, &fb, within});
      EXPECT_EQ(bits.to_bt_bytes(), ref_bytes.str()) << "sparse " << s_i;
      EXPECT_EQ(bits.num_nodes(), reference->size());
      EXPECT_EQ(bits.num_leaf_nodes(), reference->getNumLeafNodes());
    }
  }
  const fuse::CellBits empty(lattice.size()), wrong(lattice.size() + 1);
  EXPECT_EQ(ObstacleOctree(lattice, OctreeBits{&empty, &empty}).num_nodes(), 0u);
  const VoxelMask no_cells(lattice.size(), 0);
  EXPECT_EQ(ObstacleOctree(lattice, OctreeBits{&empty, &empty}).to_bt_bytes(),
            ObstacleOctree(lattice, OctreeCells{&no_cells, nullptr}).to_bt_bytes());
  EXPECT_THROW(ObstacleOctree(lattice, OctreeBits{&wrong, nullptr}), std::invalid_argument);
  EXPECT_THROW(ObstacleOctree(lattice, OctreeBits{nullptr, &empty}), std::invalid_argument);
  const fuse::CellWindow outside{Vec3i::Zero(), lattice.dims() + Vec3i::Ones()};
  EXPECT_THROW(ObstacleOctree(lattice, OctreeBits{&empty, nullptr, &outside}), std::invalid_argument);
}

// The bit sets' level 1 is folded 32 parents at a time from the words: rows wider than 64 cells, odd and
// negative first keys, uniform 2³ blocks of each kind beside mixed ones, windows cutting through blocks;
// byte for byte the tree of the masks (whose level 1 is folded cell by cell).
TEST(ObstacleOctree, BitSetsLevelOneFoldMatchesTheMasksOnWideRandomSets) {
  std::mt19937 rng(7);
  for (const Box& box :
       {Box{Vec3(-1.63, -0.41, -0.25), Vec3(1.38, 0.52, 0.33)}, Box{Vec3(-0.05, -0.72, 0.0), Vec3(2.81, 0.2, 0.29)}}) {
    const Lattice lattice(0.02, box);
    const Vec3i d = lattice.dims();
    ASSERT_GT(d.x(), 130);
    for (int trial = 0; trial < 6; ++trial) {
      VoxelMask occupied(lattice.size(), 0), free(lattice.size(), 0);
      // Uniform 2×2×2 blocks (aligned to even keys, so some are whole children) and scattered cells.
      std::uniform_int_distribution<int> kind(0, 5);
      for (int z = 0; z < d.z(); z += 2)
        for (int y = 0; y < d.y(); y += 2)
          for (int x = 0; x < d.x(); x += 2) {
            const int k = kind(rng);
            if (k > 2) continue;
            for (int c = 0; c < 8; ++c) {
              const Vec3i cell(x + (c & 1), y + ((c >> 1) & 1), z + (c >> 2));
              if ((cell.array() >= d.array()).any()) continue;
              const std::size_t i = lattice.index(lattice.min_cell() + cell);
              if (k == 0) occupied[i] = 1;
              if (k == 1) free[i] = 1;
              if (k == 2 && rng() % 3 == 0) (rng() % 2 ? occupied : free)[i] = 1;
            }
          }
      for (int k = 0; k < 500; ++k) free[rng() % lattice.size()] = 1;  // some on occupied cells: occupied wins
      const fuse::CellBits ob = fuse::pack(occupied), fb = fuse::pack(free);
      // A window cutting through the sets (members outside it dropped from the masks, as the window says).
      std::uniform_int_distribution<int> cut(0, 9);
      const fuse::CellWindow w{Vec3i(cut(rng), cut(rng) % 3, cut(rng) % 3),
                               d - Vec3i(cut(rng), cut(rng) % 3, cut(rng) % 3)};
      VoxelMask occ_w(lattice.size(), 0), free_w(lattice.size(), 0);
      for (int z = w.lo.z(); z < w.hi.z(); ++z)
        for (int y = w.lo.y(); y < w.hi.y(); ++y)
          for (int x = w.lo.x(); x < w.hi.x(); ++x) {
            const std::size_t i = lattice.index(lattice.min_cell() + Vec3i(x, y, z));
            occ_w[i] = occupied[i];
            free_w[i] = free[i];
          }
      const fuse::CellBits ob_w = fuse::pack(occ_w), fb_w = fuse::pack(free_w);
      const ObstacleOctree masks(lattice, OctreeCells{&occupied, &free});
      const ObstacleOctree bits(lattice, OctreeBits{&ob, &fb});
      EXPECT_EQ(bits.to_bt_bytes(), masks.to_bt_bytes()) << "trial " << trial;
      EXPECT_EQ(bits.num_leaf_nodes(), masks.num_leaf_nodes());
      const ObstacleOctree masks_w(lattice, OctreeCells{&occ_w, &free_w});
      EXPECT_EQ(ObstacleOctree(lattice, OctreeBits{&ob_w, &fb_w, &w}).to_bt_bytes(), masks_w.to_bt_bytes());
      EXPECT_EQ(ObstacleOctree(lattice, OctreeBits{&ob, nullptr}).to_bt_bytes(),
                ObstacleOctree(lattice, OctreeCells{&occupied, nullptr}).to_bt_bytes());
      EXPECT_GT(masks.num_nodes(), 1000u);  // the sets are not trivial
    }
  }
}

TEST(ObstacleOctree, BtFileReadByOctomapHoldsTheSamePrunedSets) {
  const Lattice lattice(0.05, Box{Vec3(-0.4, -0.4, 0.0), Vec3(0.5, 0.3, 0.6)});
  const RandomSets s = random_sets(lattice, 11);
  const fs::path dir = temp_dir("read");
  const fs::path path = dir / "000000.bt";
  ObstacleOctree(lattice, {&s.occupied, &s.free}).write_bt(path);

  octomap::OcTree tree(path.string());  // OctoMap's own .bt reader
  ASSERT_GT(tree.size(), 0u);
  EXPECT_DOUBLE_EQ(tree.getResolution(), 0.05);
  std::size_t occupied_cells = 0, free_cells = 0;
  for (std::size_t k = 0; k < lattice.size(); ++k) {
    const auto key = lattice.octomap_key(lattice.cell(k));
    const octomap::OcTreeNode* node = tree.search(octomap::OcTreeKey(key.x(), key.y(), key.z()));
    if (s.occupied[k]) {
      ASSERT_NE(node, nullptr) << "cell " << k;
      EXPECT_TRUE(tree.isNodeOccupied(node));
      ++occupied_cells;
    } else if (s.free[k]) {
      ASSERT_NE(node, nullptr);
      EXPECT_FALSE(tree.isNodeOccupied(node));
      ++free_cells;
    } else {
      EXPECT_EQ(node, nullptr) << "unknown cell " << k << " stored";
    }
  }
  EXPECT_GT(occupied_cells, 0u);
  EXPECT_GT(free_cells, 0u);
  // Pruned: fewer leaves than member cells, and no prunable node left (OctoMap's prune is a no-op).
  EXPECT_LT(tree.getNumLeafNodes(), occupied_cells + free_cells);
  const std::size_t before = tree.size();
  tree.prune();
  EXPECT_EQ(tree.size(), before);

  // Our reader gives back the same sets.
  const OctreeMasks back = read_bt(path, lattice);
  for (std::size_t k = 0; k < lattice.size(); ++k) {
    ASSERT_EQ(back.occupied[k], s.occupied[k] ? 1 : 0) << k;
    ASSERT_EQ(back.free[k], (!s.occupied[k] && s.free[k]) ? 1 : 0) << k;
  }
  EXPECT_EQ(back.outside_cells, 0u);
  fs::remove_all(dir);
}

TEST(ObstacleOctree, EmptyAndFullSets) {
  const Lattice lattice(0.1, Box{Vec3(0, 0, 0), Vec3(0.8, 0.8, 0.8)});  // exactly one depth-13 node
  const VoxelMask none(lattice.size(), 0), all(lattice.size(), 1);
  const ObstacleOctree empty(lattice, {&none, &none});
  EXPECT_EQ(empty.num_nodes(), 0u);
  const fs::path dir = temp_dir("empty");
  empty.write_bt(dir / "e.bt");
  const OctreeMasks e = read_bt(dir / "e.bt", lattice);
  EXPECT_EQ(count(e.occupied) + count(e.free), 0u);
  const ObstacleOctree full(lattice, {&all, nullptr});
  EXPECT_EQ(full.num_leaf_nodes(), 1u);  // the 8×8×8 aligned block pruned to a single leaf
  EXPECT_EQ(full.num_nodes(), 14u);      // root .. depth 13
  full.write_bt(dir / "f.bt");
  EXPECT_EQ(count(read_bt(dir / "f.bt", lattice).occupied), lattice.size());
  fs::remove_all(dir);
}

TEST(ObstacleOctree, FrameFilesSeparateMeasuredFromOccluded) {
  const Lattice lattice(0.1, Box{Vec3(-0.5, -0.5, 0), Vec3(0.5, 0.5, 0.5)});
  const RandomSets s = random_sets(lattice, 5);
  VoxelMask measured(lattice.size(), 0), reach(lattice.size(), 1), free(lattice.size(), 0);
  for (std::size_t k = 0; k < lattice.size(); ++k) {
    measured[k] = s.occupied[k] && (k % 3 == 0);
    free[k] = s.free[k] && !s.occupied[k];
  }
  const fs::path dir = temp_dir("frame");
  const FrameOctreePaths paths = write_frame_octrees(dir, 42, lattice, {&s.occupied, &measured, &free, &reach});
  EXPECT_EQ(paths.obstacle.filename(), "000042.bt");
  EXPECT_EQ(paths.measured.filename(), "000042.measured.bt");
  EXPECT_EQ(paths.reach.filename(), "000042.reach.bt");
  const OctreeMasks o = read_bt(paths.obstacle, lattice), m = read_bt(paths.measured, lattice),
                    c = read_bt(paths.reach, lattice);
  EXPECT_EQ(o.occupied, s.occupied);
  EXPECT_EQ(o.free, free);
  EXPECT_EQ(m.occupied, measured);
  EXPECT_EQ(count(m.free), 0u);
  EXPECT_EQ(count(c.occupied), lattice.size());
  for (const fs::path& p : {paths.obstacle, paths.measured, paths.reach}) EXPECT_TRUE(fs::exists(p));
  EXPECT_FALSE(fs::exists(paths.obstacle.string() + ".part"));
  fs::remove_all(dir);
}

// Sets of a given density with aligned solid cubes of random size (so that every depth prunes).
RandomSets dense_random_sets(const Lattice& lattice, uint32_t seed, double p_occupied, double p_free) {
  std::mt19937 rng(seed);
  std::bernoulli_distribution occ(p_occupied), fr(p_free);
  RandomSets s{VoxelMask(lattice.size(), 0), VoxelMask(lattice.size(), 0)};
  for (std::size_t k = 0; k < lattice.size(); ++k) {
    s.occupied[k] = occ(rng);
    s.free[k] = fr(rng);
  }
  const Vec3i d = lattice.dims();
  std::uniform_int_distribution<int> side_log(0, 3), pick_x(0, d.x() - 1), pick_y(0, d.y() - 1), pick_z(0, d.z() - 1);
  for (int cube = 0; cube < 6; ++cube) {
    const int side = 1 << side_log(rng);
    const Vec3i corner(pick_x(rng) & ~(side - 1), pick_y(rng) & ~(side - 1), pick_z(rng) & ~(side - 1));
    VoxelMask& target = cube % 2 == 0 ? s.occupied : s.free;
    for (int z = corner.z(); z < std::min(corner.z() + side, d.z()); ++z)
      for (int y = corner.y(); y < std::min(corner.y() + side, d.y()); ++y)
        for (int x = corner.x(); x < std::min(corner.x() + side, d.x()); ++x) {
          const std::size_t i = lattice.index(lattice.min_cell() + Vec3i(x, y, z));
          target[i] = 1;
          if (cube % 2 == 1) s.occupied[i] = 0;  // a free cube stays free
        }
  }
  return s;
}

// Every leaf of a tree: (key, depth, occupied), in iteration order.
std::vector<std::tuple<unsigned, unsigned, unsigned, unsigned, bool>> leaves_of(const octomap::OcTree& tree) {
  std::vector<std::tuple<unsigned, unsigned, unsigned, unsigned, bool>> leaves;
  for (auto it = tree.begin_leafs(), end = tree.end_leafs(); it != end; ++it) {
    const octomap::OcTreeKey k = it.getKey();
    leaves.emplace_back(k[0], k[1], k[2], it.getDepth(), tree.isNodeOccupied(*it));
  }
  return leaves;
}

TEST(ObstacleOctree, OurBtBytesAreOctomapsWriteBinaryAndReadBackTheSameLeaves) {
  struct Case {
    double resolution;
    Box box;
    double p_occupied, p_free;
  };
  const Case cases[] = {
      {0.1, Box{Vec3(-0.73, -1.21, -0.05), Vec3(1.12, 0.64, 0.97)}, 0.02, 0.3},
      {0.05, Box{Vec3(-0.4, -0.4, 0.0), Vec3(0.5, 0.3, 0.6)}, 0.3, 0.3},
      {0.02, Box{Vec3(-0.31, 0.1, -0.2), Vec3(0.2, 0.45, 0.13)}, 0.001, 0.01},
      {0.07, Box{Vec3(-1.0, -1.0, -1.0), Vec3(0.4, 0.9, 0.3)}, 0.6, 0.6},
      {0.125, Box{Vec3(0, 0, 0), Vec3(1, 1, 1)}, 0.0, 0.0},  // cubes only
  };
  uint32_t seed = 100;
  for (const Case& c : cases) {
    const Lattice lattice(c.resolution, c.box);
    for (int rep = 0; rep < 2; ++rep, ++seed) {
      const RandomSets s = dense_random_sets(lattice, seed, c.p_occupied, c.p_free);
      for (const VoxelMask* free : {&s.free, static_cast<const VoxelMask*>(nullptr)}) {
        const ObstacleOctree ours(lattice, {&s.occupied, free});
        std::ostringstream octomap_bytes(std::ios::binary);
        ASSERT_TRUE(ours.tree().writeBinaryConst(octomap_bytes));
        const std::string bytes = ours.to_bt_bytes();
        ASSERT_EQ(bytes, octomap_bytes.str()) << "seed " << seed << " resolution " << c.resolution;

        octomap::OcTree back(0.5);  // readBinary takes the resolution from the file
        std::istringstream in(bytes, std::ios::binary);
        ASSERT_TRUE(back.readBinary(in)) << "seed " << seed;
        EXPECT_DOUBLE_EQ(back.getResolution(), c.resolution);
        EXPECT_EQ(back.size(), ours.num_nodes());
        EXPECT_EQ(leaves_of(back), leaves_of(ours.tree())) << "seed " << seed;
      }
    }
  }
  // The empty tree (no root: header only) and a tree with nodes.
  const Lattice lattice(0.1, Box{Vec3(0, 0, 0), Vec3(0.8, 0.8, 0.8)});
  const VoxelMask none(lattice.size(), 0);
  const ObstacleOctree empty(lattice, {&none, &none});
  std::ostringstream octomap_empty(std::ios::binary);
  ASSERT_TRUE(empty.tree().writeBinaryConst(octomap_empty));
  EXPECT_EQ(empty.to_bt_bytes(), octomap_empty.str());
  EXPECT_EQ(empty.to_bt_bytes().substr(0, 29), "# Octomap OcTree binary file\n");
}

TEST(ObstacleOctree, WritingBtFilesPrintsNothing) {
  const Lattice lattice(0.1, Box{Vec3(-0.5, -0.5, 0), Vec3(0.5, 0.5, 0.5)});
  const RandomSets s = random_sets(lattice, 8);
  const fs::path dir = temp_dir("quiet");
  testing::internal::CaptureStdout();
  testing::internal::CaptureStderr();
  ObstacleOctree(lattice, {&s.occupied, &s.free}).write_bt(dir / "a.bt");
  write_frame_octrees(dir, 1, lattice, {&s.occupied, &s.occupied, &s.free, &s.free});
  const std::string out = testing::internal::GetCapturedStdout();
  const std::string err = testing::internal::GetCapturedStderr();
  EXPECT_EQ(out, "");
  EXPECT_EQ(err, "");
  EXPECT_TRUE(fs::exists(dir / "000001.reach.bt"));
  fs::remove_all(dir);
}

TEST(ObstacleOctree, ReadErrorsNameTheFile) {
  const Lattice lattice(0.1, Box{Vec3(0, 0, 0), Vec3(1, 1, 1)});
  const fs::path dir = temp_dir("errors");
  auto expect_error = [&](const fs::path& path, const std::string& part) {
    try {
      read_bt(path, lattice);
      FAIL() << "no error for " << path;
    } catch (const std::runtime_error& e) {
      EXPECT_NE(std::string(e.what()).find(path.string()), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find(part), std::string::npos) << e.what();
    }
  };
  expect_error(dir / "missing.bt", "cannot open");
  std::ofstream(dir / "junk.bt") << "hello\n";
  expect_error(dir / "junk.bt", "not an OctoMap");
  const VoxelMask one(Lattice(0.2, Box{Vec3(0, 0, 0), Vec3(1, 1, 1)}).size(), 1);
  ObstacleOctree(Lattice(0.2, Box{Vec3(0, 0, 0), Vec3(1, 1, 1)}), {&one, nullptr}).write_bt(dir / "coarse.bt");
  expect_error(dir / "coarse.bt", "resolution");
  fs::remove_all(dir);
}

}  // namespace
}  // namespace closerange::map
