#include <gtest/gtest.h>
#include <closerange/fuse/fusion.hpp>

#include <algorithm>
#include <bit>
#include <random>
#include <string>

namespace closerange::fuse {
namespace {

// A row of cells along x: masks written as strings, one character per cell ('1' = member).
VoxelMask row(const std::string& s) {
  VoxelMask m(s.size());
  for (std::size_t k = 0; k < s.size(); ++k) m[k] = s[k] == '1';
  return m;
}
std::string str(const VoxelMask& m) {
  std::string s;
  for (uint8_t v : m) s += v ? '1' : '0';
  return s;
}

Lattice row_lattice(int n) { return Lattice(0.1, Box{Vec3(0, 0, 0), Vec3(0.1 * n, 0.1, 0.1)}); }

// Paper Fig. 5: sensor 1 at the left looks right, sensor 2 at the right looks left.
// Cells 0..9. Obstacle at cell 3, robot at cell 6.
// Sensor 1: free 0-2, obstacle at 3 (P), occluded 3..9 by the obstacle (O), its rays never reach the robot.
// Sensor 2: free 9-7, robot at 6: R 6..0 — the obstacle lies in its robot shadow.
TEST(Fusion, PaperFig5RobotShadowIsNotObstacleButObstacleShadowIs) {
  const Lattice lattice = row_lattice(10);
  const VoxelMask C = row("1111111111");
  const VoxelMask P1 = row("0001000000"), O1 = row("0001111111"), F1 = row("1110000000");
  const VoxelMask P2 = row("0000000000"), O2 = row("0000000000"), F2 = row("0000000111");
  const FusionResult r = fuse(lattice, C, {{"s1", &P1, &O1, &F1, false}, {"s2", &P2, &O2, &F2, false}});
  // Õ_1 = O_1 \ F_2 = 3..6; the robot shadow of sensor 2 (0..6) alone is never obstacle.
  EXPECT_EQ(str(r.obstacle), "0001111000");
  EXPECT_EQ(str(r.measured), "0001000000");
  EXPECT_EQ(str(r.free), "1110000111");
  EXPECT_EQ(r.obstacle_voxels, 4u);
  EXPECT_EQ(r.measured_voxels, 1u);
  EXPECT_EQ(r.occluded_voxels, 3u);
  EXPECT_EQ(r.free_voxels, 6u);
  EXPECT_EQ(r.unknown_voxels, 0u);
  EXPECT_EQ(r.reachable_voxels, 10u);
}

// Paper Fig. 6: cells 5..6 are occluded for sensor 1 by an obstacle (cell 2) and lie in the robot's
// shadow for sensor 2 (robot at cell 7): no sensor sees them free, so they are obstacle. Cells 8-9 lie
// behind the robot for sensor 1 too but sensor 2 sees them free.
TEST(Fusion, PaperFig6OccludedByRobotAndObstacleIsObstacle) {
  const Lattice lattice = row_lattice(10);
  const VoxelMask C = row("0111111111");  // cell 0 not reachable
  const VoxelMask P1 = row("0010000000"), O1 = row("0011111111"), F1 = row("1100000000");
  const VoxelMask P2 = row("0000000000"), O2 = row("0000000000"), F2 = row("0000000011");
  const FusionResult r = fuse(lattice, C, {{"s1", &P1, &O1, &F1, false}, {"s2", &P2, &O2, &F2, false}});
  EXPECT_EQ(str(r.obstacle), "0011111100");
  EXPECT_EQ(str(r.free), "0100000011");  // cell 0 is free for s1 but not reachable
  EXPECT_EQ(r.unknown_voxels, 0u);
}

TEST(Fusion, MeasuredCellStaysObstacleEvenWhereAnotherSensorSeesFree) {
  const Lattice lattice = row_lattice(3);
  const VoxelMask C = row("111");
  const VoxelMask P1 = row("010"), O1 = row("011"), F1 = row("100");
  const VoxelMask F2 = row("111");
  const FusionResult r = fuse(lattice, C, {{"s1", &P1, &O1, &F1, false}, {"s2", nullptr, nullptr, &F2, false}});
  EXPECT_EQ(str(r.obstacle), "010");
  EXPECT_EQ(str(r.free), "101");
}

TEST(Fusion, StaleSensorContributesNoFreeSpaceAndIsReported) {
  const Lattice lattice = row_lattice(10);
  const VoxelMask C = row("1111111111");
  const VoxelMask P1 = row("0001000000"), O1 = row("0001111111"), F1 = row("1110000000");
  const VoxelMask F2 = row("0000000111");
  {
    // s2 stale: its free space no longer removes s1's shadow.
    const FusionResult r = fuse(lattice, C, {{"s1", &P1, &O1, &F1, false}, {"s2", nullptr, nullptr, &F2, true}});
    EXPECT_EQ(str(r.obstacle), "0001111111");
    EXPECT_EQ(str(r.free), "1110000000");
    ASSERT_EQ(r.stale_sensors.size(), 1u);
    EXPECT_EQ(r.stale_sensors[0], "s2");
  }
  {
    // s1 stale under the default policy: its space becomes unknown — no P, O or F from it.
    const FusionResult r = fuse(lattice, C, {{"s1", &P1, &O1, &F1, true}, {"s2", nullptr, nullptr, &F2, false}});
    EXPECT_EQ(str(r.obstacle), "0000000000");
    EXPECT_EQ(str(r.free), "0000000111");
    EXPECT_EQ(r.unknown_voxels, 7u);
  }
  {
    const FusionResult r = fuse(lattice, C, {{"s1", &P1, &O1, &F1, true}, {"s2", nullptr, nullptr, &F2, false}},
                                FusionConfig{StalePolicy::keep_obstacles});
    EXPECT_EQ(str(r.obstacle), "0001111000");
    EXPECT_EQ(str(r.measured), "0001000000");
  }
}

TEST(Fusion, WrongMaskSizeNamesSensorAndSet) {
  const Lattice lattice = row_lattice(4);
  const VoxelMask C = row("1111"), bad = row("11");
  try {
    fuse(lattice, C, {{"kinect_left", nullptr, &bad, nullptr, false}});
    FAIL() << "no exception";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("kinect_left"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find(" O "), std::string::npos) << e.what();
  }
  EXPECT_THROW(fuse(lattice, bad, {}), std::invalid_argument);
}

TEST(Fusion, MatchesCellByCellOracleOnRandomMasks) {
  // Several block sizes' worth of cells, sparse reachability so that skipped blocks occur.
  const Lattice lattice(0.1, Box{Vec3(-1.5, -1.5, 0), Vec3(1.5, 1.5, 1.2)});
  std::mt19937 rng(7);
  for (int trial = 0; trial < 4; ++trial) {
    const std::size_t n = lattice.size();
    auto random_mask = [&](double p) {
      std::bernoulli_distribution d(p);
      VoxelMask m(n);
      for (auto& v : m) v = d(rng) ? static_cast<uint8_t>(1 + rng() % 200) : 0;  // any nonzero is a member
      return m;
    };
    VoxelMask C = random_mask(0.6);
    for (std::size_t k = 0; k < n; ++k)
      if ((k / 4096) % 2 == 1) C[k] = 0;
    const int sensors = 1 + trial;
    std::vector<VoxelMask> P, O, F;
    for (int i = 0; i < sensors; ++i) {
      P.push_back(random_mask(0.05));
      O.push_back(random_mask(0.3));
      F.push_back(random_mask(0.4));
    }
    std::vector<SensorSetsView> views;
    for (int i = 0; i < sensors; ++i) views.push_back({"s" + std::to_string(i), &P[i], &O[i], &F[i], i == 2});
    for (StalePolicy policy : {StalePolicy::unknown, StalePolicy::keep_obstacles}) {
      const FusionResult fast = fuse(lattice, C, views, {policy});
      const FusionResult slow = fuse_reference(lattice, C, views, {policy});
      EXPECT_EQ(fast.obstacle, slow.obstacle);
      EXPECT_EQ(fast.measured, slow.measured);
      EXPECT_EQ(fast.free, slow.free);
      EXPECT_EQ(fast.obstacle_voxels, slow.obstacle_voxels);
      EXPECT_EQ(fast.free_voxels, slow.free_voxels);
      EXPECT_EQ(fast.unknown_voxels, slow.unknown_voxels);
      EXPECT_EQ(fast.stale_sensors, slow.stale_sensors);
      EXPECT_EQ(fast.obstacle_voxels, count(fast.obstacle));
    }
  }
}

TEST(Fusion, RestrictedToASubsetEqualsFusingWithTheSubset) {
  const Lattice lattice(0.1, Box{Vec3(-1.5, -1.5, 0), Vec3(1.5, 1.5, 1.2)});
  std::mt19937 rng(12);
  const std::size_t n = lattice.size();
  std::bernoulli_distribution d(0.5);
  std::vector<VoxelMask> P(3, VoxelMask(n)), O(3, VoxelMask(n)), F(3, VoxelMask(n));
  VoxelMask wide_C(n), C(n);
  for (std::size_t k = 0; k < n; ++k) {
    wide_C[k] = d(rng) || d(rng);
    C[k] = wide_C[k] && d(rng);  // C ⊆ wide_C
    for (int i = 0; i < 3; ++i) {
      O[i][k] = d(rng);
      P[i][k] = O[i][k] && d(rng);
      F[i][k] = !O[i][k] && d(rng);
    }
  }
  std::vector<SensorSetsView> views;
  for (int i = 0; i < 3; ++i) views.push_back({"s" + std::to_string(i), &P[i], &O[i], &F[i], i == 1});
  const FusionResult wide = fuse(lattice, wide_C, views);
  const FusionResult direct = fuse(lattice, C, views);
  const FusionResult narrowed = restricted(wide, C);
  EXPECT_EQ(narrowed.obstacle, direct.obstacle);
  EXPECT_EQ(narrowed.measured, direct.measured);
  EXPECT_EQ(narrowed.free, direct.free);
  EXPECT_GT(direct.free_voxels, 0u);
  EXPECT_LT(direct.obstacle_voxels, wide.obstacle_voxels);
  for (auto count_of : {&FusionResult::reachable_voxels, &FusionResult::obstacle_voxels, &FusionResult::measured_voxels,
                        &FusionResult::occluded_voxels, &FusionResult::free_voxels, &FusionResult::unknown_voxels}) {
    EXPECT_EQ(narrowed.*count_of, direct.*count_of);
  }
  EXPECT_EQ(narrowed.stale_sensors, direct.stale_sensors);
  EXPECT_THROW(restricted(wide, VoxelMask(n - 1)), std::invalid_argument);
}

// The windowed restricted() (what the pipeline runs per frame) against the whole-box one, with a
// swept set in a ball: equal masks and counts, and the obstacle's members listed in order.
TEST(Fusion, WindowedRestrictedEqualsRestrictedAndListsTheObstacle) {
  const Lattice lattice(0.05, Box{Vec3(-1.5, -1.5, 0), Vec3(1.5, 1.5, 1.2)});
  std::mt19937 rng(21);
  const std::size_t n = lattice.size();
  std::bernoulli_distribution d(0.5);
  std::vector<VoxelMask> P(2, VoxelMask(n)), O(2, VoxelMask(n)), F(2, VoxelMask(n));
  VoxelMask sweep(n), C(n);
  for (std::size_t k = 0; k < n; ++k) {
    const Vec3 c = lattice.centre(lattice.cell(k));
    sweep[k] = (c - Vec3(0.3, -0.2, 0.5)).norm() < 0.6;
    C[k] = sweep[k] && (c - Vec3(0.3, -0.2, 0.5)).norm() < 0.45 + 0.1 * d(rng);
    for (int i = 0; i < 2; ++i) {
      O[i][k] = d(rng) && d(rng);
      P[i][k] = O[i][k] && d(rng);
      F[i][k] = !O[i][k] && d(rng);
    }
  }
  std::vector<SensorSetsView> views;
  for (int i = 0; i < 2; ++i) views.push_back({"s" + std::to_string(i), &P[i], &O[i], &F[i], i == 1});
  const FusionResult wide = fuse(lattice, sweep, views);
  const CellWindow window = bounding_window(lattice, sweep);
  EXPECT_LT(window.size(), n / 4);
  for (std::size_t k = 0; k < n; ++k) {
    if (sweep[k]) {
      ASSERT_TRUE(window.contains(lattice.cell(k) - lattice.min_cell()));
    }
  }
  const PackedFusion packed = fuse_packed(lattice, sweep, views);
  // Into a kept buffer that held another fusion (another C, a stale sensor): the same codes.
  PackedFusion kept = fuse_packed(lattice, VoxelMask(n, 1), {{"s0", &P[0], &O[0], &F[0], true}});
  fuse_packed_into(lattice, sweep, views, {}, kept);
  EXPECT_EQ(kept.code, packed.code);
  EXPECT_EQ(kept.stale_sensors, packed.stale_sensors);
  for (std::size_t k = 0; k < n; ++k) {
    ASSERT_EQ(packed.code[k], wide.obstacle[k] | wide.measured[k] << 1 | wide.free[k] << 2) << k;
  }
  const FusionResult whole = restricted(wide, C);
  const FusionResult windowed = restricted(lattice, packed, C, window);
  EXPECT_EQ(windowed.obstacle, whole.obstacle);
  EXPECT_EQ(windowed.measured, whole.measured);
  EXPECT_EQ(windowed.free, whole.free);
  for (auto count_of : {&FusionResult::reachable_voxels, &FusionResult::obstacle_voxels, &FusionResult::measured_voxels,
                        &FusionResult::occluded_voxels, &FusionResult::free_voxels, &FusionResult::unknown_voxels}) {
    EXPECT_EQ(windowed.*count_of, whole.*count_of);
  }
  std::vector<uint32_t> members;
  for (std::size_t k = 0; k < n; ++k)
    if (whole.obstacle[k]) members.push_back(static_cast<uint32_t>(k));
  EXPECT_EQ(windowed.obstacle_cells, members);
  EXPECT_GT(members.size(), 0u);
  // The whole lattice as the window: the same again; a window outside the lattice is refused.
  EXPECT_EQ(restricted(lattice, packed, C, CellWindow::all(lattice)).obstacle, whole.obstacle);
  EXPECT_EQ(windowed.stale_sensors, whole.stale_sensors);
  EXPECT_THROW(restricted(lattice, packed, C, CellWindow{Vec3i(0, 0, 0), lattice.dims() + Vec3i(1, 0, 0)}),
               std::invalid_argument);
  EXPECT_THROW(restricted(lattice, packed, VoxelMask(n - 1), window), std::invalid_argument);
}

TEST(Fusion, BoundingWindowIsTheSmallestBoxOfTheMembers) {
  const Lattice lattice(0.1, Box{Vec3(-1.5, -1.5, 0), Vec3(1.5, 1.5, 1.2)});
  const std::size_t n = lattice.size();
  VoxelMask m(n, 0);
  EXPECT_TRUE(bounding_window(lattice, m).empty());
  EXPECT_EQ(bounding_window(lattice, m).size(), 0u);
  m[lattice.index(lattice.min_cell() + Vec3i(3, 7, 2))] = 1;
  m[lattice.index(lattice.min_cell() + Vec3i(20, 4, 9))] = 5;
  const CellWindow w = bounding_window(lattice, m);
  EXPECT_EQ(w.lo, Vec3i(3, 4, 2));
  EXPECT_EQ(w.hi, Vec3i(21, 8, 10));
  m.back() = 1;
  EXPECT_EQ(bounding_window(lattice, m).hi, lattice.dims());
  EXPECT_THROW(bounding_window(lattice, VoxelMask(n + 1)), std::invalid_argument);
}

TEST(Fusion, ReusedResultEqualsFreshResult) {
  const Lattice lattice(0.1, Box{Vec3(-1.5, -1.5, 0), Vec3(1.5, 1.5, 1.2)});
  std::mt19937 rng(9);
  const std::size_t n = lattice.size();
  FusionResult reused;
  for (int frame = 0; frame < 5; ++frame) {
    std::bernoulli_distribution d(0.5);
    VoxelMask C(n, 0), O(n, 0), P(n, 0), F(n, 0);
    for (std::size_t k = 0; k < n; ++k) {
      // Reachable blocks change from frame to frame, so previously written blocks must be cleared.
      C[k] = ((k / 4096 + frame) % 3 == 0) && d(rng);
      O[k] = d(rng);
      P[k] = O[k] && d(rng);
      F[k] = !O[k] && d(rng);
    }
    const std::vector<SensorSetsView> views = {{"s", &P, &O, &F, false}};
    fuse_into(lattice, C, views, {}, reused);
    const FusionResult fresh = fuse_reference(lattice, C, views);
    ASSERT_EQ(reused.obstacle, fresh.obstacle) << frame;
    ASSERT_EQ(reused.measured, fresh.measured) << frame;
    ASSERT_EQ(reused.free, fresh.free) << frame;
    EXPECT_EQ(reused.free_voxels, fresh.free_voxels);
  }
}

// The bit-set fusion (what the pipeline runs) against the cell-by-cell oracle: sensors with and without
// F, a stale one, both stale policies, null sets, sparse reachability; then restricted to a subset of C.
TEST(FusionBits, MatchesCellByCellOracleOnRandomSets) {
  const Lattice lattice(0.1, Box{Vec3(-1.5, -1.5, 0), Vec3(1.5, 1.5, 1.2)});
  std::mt19937 rng(31);
  const std::size_t n = lattice.size();
  for (int trial = 0; trial < 5; ++trial) {
    auto random_mask = [&](double p) {
      std::bernoulli_distribution d(p);
      VoxelMask m(n);
      for (auto& v : m) v = d(rng) ? static_cast<uint8_t>(1 + rng() % 200) : 0;  // any nonzero is a member
      return m;
    };
    VoxelMask C = random_mask(0.6);
    for (std::size_t k = 0; k < n; ++k)
      if ((k / 700) % 3 == 1) C[k] = 0;  // whole words with no member of C
    const int sensors = 1 + trial;
    std::vector<VoxelMask> P, O, F;
    std::vector<CellBits> Pb, Ob, Fb;
    for (int i = 0; i < sensors; ++i) {
      P.push_back(random_mask(0.05));
      O.push_back(random_mask(0.3));
      F.push_back(random_mask(0.4));
    }
    for (int i = 0; i < sensors; ++i) {
      Pb.push_back(pack(P[i]));
      Ob.push_back(pack(O[i]));
      Fb.push_back(pack(F[i]));
    }
    // Sensor 1 has no F (a planar laser), sensor 3 no P and O, sensor 2 is stale.
    std::vector<SensorSetsView> views;
    std::vector<SensorBitsView> bit_views;
    for (int i = 0; i < sensors; ++i) {
      const bool no_f = i == 1, no_po = i == 3, stale = i == 2;
      const std::string name = std::string("s").append(std::to_string(i));
      views.push_back({name, no_po ? nullptr : &P[i], no_po ? nullptr : &O[i], no_f ? nullptr : &F[i], stale});
      bit_views.push_back({name, no_po ? nullptr : &Pb[i], no_po ? nullptr : &Ob[i], no_f ? nullptr : &Fb[i], stale});
    }
    const CellBits Cb = pack(C);
    for (StalePolicy policy : {StalePolicy::unknown, StalePolicy::keep_obstacles}) {
      const FusedBits fast = fuse_bits(Cb, bit_views, {policy});
      const FusionResult slow = fuse_reference(lattice, C, views, {policy});
      EXPECT_EQ(fast.obstacle.bytes(), slow.obstacle);
      EXPECT_EQ(fast.measured.bytes(), slow.measured);
      EXPECT_EQ(fast.free.bytes(), slow.free);
      for (auto [got, want] : {std::pair{fast.reachable_voxels, slow.reachable_voxels},
                               {fast.obstacle_voxels, slow.obstacle_voxels},
                               {fast.measured_voxels, slow.measured_voxels},
                               {fast.occluded_voxels, slow.occluded_voxels},
                               {fast.free_voxels, slow.free_voxels},
                               {fast.unknown_voxels, slow.unknown_voxels}})
        EXPECT_EQ(got, want);
      EXPECT_EQ(fast.stale_sensors, slow.stale_sensors);
      // Reused buffers: the same sets.
      FusedBits again = fast;
      fuse_bits_into(Cb, bit_views, {policy}, again);
      EXPECT_EQ(again.obstacle, fast.obstacle);
      EXPECT_EQ(again.free, fast.free);
      // Restricted to C' ⊆ C: as fusing with C' itself.
      VoxelMask narrow = C;
      for (std::size_t k = 0; k < n; ++k) narrow[k] = narrow[k] && (rng() % 3 != 0);
      const FusedBits narrowed = restricted(fast, pack(narrow));
      const FusionResult direct = fuse_reference(lattice, narrow, views, {policy});
      EXPECT_EQ(narrowed.obstacle.bytes(), direct.obstacle);
      EXPECT_EQ(narrowed.measured.bytes(), direct.measured);
      EXPECT_EQ(narrowed.free.bytes(), direct.free);
      EXPECT_EQ(narrowed.obstacle_voxels, direct.obstacle_voxels);
      EXPECT_EQ(narrowed.free_voxels, direct.free_voxels);
      EXPECT_EQ(narrowed.unknown_voxels, direct.unknown_voxels);
      EXPECT_EQ(narrowed.reachable_voxels, direct.reachable_voxels);
    }
  }
  const CellBits small(n - 1);
  EXPECT_THROW(fuse_bits(CellBits(n), {{"cam", &small, nullptr, nullptr, false}}), std::invalid_argument);
  EXPECT_THROW(restricted(FusedBits{}, CellBits(n)), std::invalid_argument);
}

// Each sensor's members confined to a range of words (a laser's few rows, a camera's frustum), the range given in
// the view: the same sets as the oracle, with ranges that overlap, nest, touch, are empty or cover everything; and
// members outside a sensor's range are not read (the caller's guarantee is what the fusion relies on).
TEST(FusionBits, WordRangesGiveTheSetsOfTheOracle) {
  const Lattice lattice(0.1, Box{Vec3(-1.5, -1.5, 0), Vec3(1.5, 1.5, 1.2)});
  std::mt19937 rng(47);
  const std::size_t n = lattice.size(), words = (n + 63) / 64;
  for (int trial = 0; trial < 6; ++trial) {
    auto random_mask = [&](double p, std::size_t begin, std::size_t end) {
      std::bernoulli_distribution d(p);
      VoxelMask m(n);
      for (std::size_t k = 64 * begin; k < std::min(n, 64 * end); ++k) m[k] = d(rng);
      return m;
    };
    std::bernoulli_distribution dc(0.7);
    VoxelMask C(n);
    for (auto& v : C) v = dc(rng);
    const int sensors = 2 + trial % 3;
    std::vector<std::pair<std::size_t, std::size_t>> ranges;
    for (int i = 0; i < sensors; ++i) {
      std::size_t a = rng() % (words + 1), b = rng() % (words + 1);
      if (a > b) std::swap(a, b);
      if (i == 0 && trial % 2 == 0) a = 0, b = words;                              // everything
      if (i == 1 && trial == 3) b = a;                                             // empty
      if (i == 1 && trial == 5) a = ranges[0].second, b = std::min(words, a + 5);  // touching sensor 0's
      ranges.emplace_back(a, b);
    }
    std::vector<VoxelMask> P, O, F;
    for (int i = 0; i < sensors; ++i) {
      const auto [a, b] = ranges[static_cast<std::size_t>(i)];
      P.push_back(random_mask(0.05, a, b));
      O.push_back(random_mask(0.3, a, b));
      F.push_back(random_mask(0.5, a, b));
      for (std::size_t k = 0; k < n; ++k) O[i][k] = O[i][k] || P[i][k];
    }
    std::vector<CellBits> Pb, Ob, Fb;
    for (int i = 0; i < sensors; ++i) Pb.push_back(pack(P[i])), Ob.push_back(pack(O[i])), Fb.push_back(pack(F[i]));
    std::vector<SensorSetsView> views;
    std::vector<SensorBitsView> bit_views;
    for (int i = 0; i < sensors; ++i) {
      const std::string name = std::string("s").append(std::to_string(i));
      const bool stale = trial == 4 && i == 1;
      views.push_back({name, &P[i], &O[i], &F[i], stale});
      SensorBitsView v{name, &Pb[i], &Ob[i], &Fb[i], stale};
      v.words_begin = ranges[static_cast<std::size_t>(i)].first;
      v.words_end = ranges[static_cast<std::size_t>(i)].second;
      bit_views.push_back(v);
    }
    for (StalePolicy policy : {StalePolicy::unknown, StalePolicy::keep_obstacles}) {
      const FusedBits fast = fuse_bits(pack(C), bit_views, {policy});
      const FusionResult slow = fuse_reference(lattice, C, views, {policy});
      EXPECT_EQ(fast.obstacle.bytes(), slow.obstacle) << "trial " << trial;
      EXPECT_EQ(fast.measured.bytes(), slow.measured) << "trial " << trial;
      EXPECT_EQ(fast.free.bytes(), slow.free) << "trial " << trial;
      EXPECT_EQ(fast.obstacle_voxels, slow.obstacle_voxels);
      EXPECT_EQ(fast.measured_voxels, slow.measured_voxels);
      EXPECT_EQ(fast.free_voxels, slow.free_voxels);
      EXPECT_EQ(fast.reachable_voxels, slow.reachable_voxels);
    }
  }
  // A member outside its sensor's range is not read: a laser's P given words [0, 1) misses a member in word 2.
  CellBits C(n), P(n);
  for (std::size_t k = 0; k < 192; ++k) C.set(k);
  P.set(130);
  SensorBitsView view{"laser", &P, &P, nullptr, false};
  EXPECT_EQ(fuse_bits(C, {view}).obstacle_voxels, 1u);
  view.words_end = 1;
  EXPECT_EQ(fuse_bits(C, {view}).obstacle_voxels, 0u);
}

// The bit trick that counts members where the CPU has no popcnt instruction (fusion picks one at run time: both
// count the same).
TEST(FusionBits, PopcountCountsTheMembers) {
  std::mt19937_64 rng(3);
  for (int k = 0; k < 2000; ++k) {
    const uint64_t x = k < 64 ? (uint64_t{1} << k) - 1 : k < 128 ? ~uint64_t{0} << (k - 64) : rng() & rng();
    EXPECT_EQ(popcount(x), static_cast<std::size_t>(std::popcount(x))) << x;
  }
  EXPECT_EQ(popcount(~uint64_t{0}), 64u);
}

// pack() through a window takes exactly the members inside it, on lattices whose rows are not whole
// words; the whole-mask pack takes all of them.
TEST(FusionBits, PackTakesTheWindowsMembers) {
  std::mt19937 rng(5);
  for (const Box& box : {Box{Vec3(0, 0, 0), Vec3(0.7, 0.5, 0.3)}, Box{Vec3(-1, -1, 0), Vec3(2.3, 1.1, 0.9)}}) {
    const Lattice lattice(0.1, box);
    const std::size_t n = lattice.size();
    VoxelMask mask(n);
    for (auto& v : mask) v = rng() % 3 == 0 ? static_cast<uint8_t>(1 + rng() % 255) : 0;
    const CellBits all = pack(mask);
    EXPECT_EQ(all.bytes(), [&] {
      VoxelMask m(n);
      for (std::size_t k = 0; k < n; ++k) m[k] = mask[k] != 0;
      return m;
    }());
    EXPECT_EQ(all.count(), count(mask));
    const Vec3i d = lattice.dims();
    for (int trial = 0; trial < 20; ++trial) {
      Vec3i lo, hi;
      for (int a = 0; a < 3; ++a) {
        lo[a] = static_cast<int>(rng() % static_cast<unsigned>(d[a]));
        hi[a] = lo[a] + 1 + static_cast<int>(rng() % static_cast<unsigned>(d[a] - lo[a]));
      }
      const CellWindow w{lo, hi};
      const CellBits got = pack(lattice, mask, w);
      for (std::size_t k = 0; k < n; ++k) {
        const Vec3i rel = lattice.cell(k) - lattice.min_cell();
        ASSERT_EQ(got.test(k), w.contains(rel) && mask[k] != 0) << "cell " << k;
      }
    }
    EXPECT_TRUE(pack(lattice, mask, CellWindow{}).none());
    EXPECT_THROW(pack(lattice, VoxelMask(n - 1), CellWindow::all(lattice)), std::invalid_argument);
    EXPECT_THROW(pack(lattice, mask, CellWindow{Vec3i::Zero(), d + Vec3i::Ones()}), std::invalid_argument);
  }
}

// pack_below_into (the pipeline's path from the sweep's ticks) against the byte path: the mask
// values < threshold packed through its bounding window, and that window; bits_window against
// bounding_window of the union, inside random windows.
TEST(FusionBits, PackBelowIsThePackOfTheMaskBelow) {
  std::mt19937 rng(9);
  for (const Box& box : {Box{Vec3(0, 0, 0), Vec3(0.7, 0.5, 0.3)}, Box{Vec3(-1, -1, 0), Vec3(2.3, 1.1, 0.9)},
                         Box{Vec3(0, 0, 0), Vec3(6.5, 0.3, 0.2)}}) {
    const Lattice lattice(0.1, box);
    const std::size_t n = lattice.size();
    const Vec3i d = lattice.dims();
    for (int density : {0, 1, 3, 50}) {
      std::vector<uint8_t> values(n, 255);
      for (auto& v : values) {
        if (density > 0 && static_cast<int>(rng() % 100) < density * 2) v = static_cast<uint8_t>(rng() % 256);
      }
      if (density == 1) values[n - 1] = 7;  // a member in the lattice's last (partial) word
      for (int threshold : {0, 1, 7, 100, 254, 255}) {
        const auto t = static_cast<uint8_t>(threshold);
        VoxelMask mask(n);
        for (std::size_t k = 0; k < n; ++k) mask[k] = values[k] < t;
        const CellWindow want = bounding_window(lattice, mask);
        CellBits got(3);  // reused: reassigned to the lattice
        const CellWindow w = pack_below_into(lattice, values, t, got);
        EXPECT_EQ(w.lo, want.lo) << threshold;
        EXPECT_EQ(w.hi, want.hi) << threshold;
        EXPECT_EQ(got, pack(mask)) << threshold;
        CellBits within;
        pack_below_into(lattice, values, t, want, within);
        EXPECT_EQ(within, pack(lattice, mask, want)) << threshold;
        EXPECT_EQ(bits_window(lattice, got, nullptr, CellWindow::all(lattice)).lo, want.lo);
        // Within candidates (C(t) within its sweep): exactly the candidates below the threshold, the last
        // partial word included; values outside the candidates are never taken.
        VoxelMask candidate_mask(n), both(n);
        for (std::size_t k = 0; k < n; ++k) {
          candidate_mask[k] = values[k] < 255 || rng() % 3 == 0;
          both[k] = candidate_mask[k] && mask[k];
        }
        if (density == 1) candidate_mask[n - 2] = 0, both[n - 2] = 0;  // a word with cells below but no candidate
        CellBits among(5);                                             // reused: reassigned
        pack_below_into(values, t, pack(candidate_mask), among);
        EXPECT_EQ(among, pack(both)) << threshold;
      }
    }
    // The union of two sets inside random windows.
    VoxelMask a(n), b(n);
    for (std::size_t k = 0; k < n; ++k) {
      a[k] = rng() % 40 == 0;
      b[k] = rng() % 90 == 0;
    }
    const CellBits ab = pack(a), bb = pack(b);
    for (int trial = 0; trial < 30; ++trial) {
      Vec3i lo, hi;
      for (int ax = 0; ax < 3; ++ax) {
        lo[ax] = static_cast<int>(rng() % static_cast<unsigned>(d[ax]));
        hi[ax] = lo[ax] + 1 + static_cast<int>(rng() % static_cast<unsigned>(d[ax] - lo[ax]));
      }
      const CellWindow win{lo, hi};
      VoxelMask inside(n, 0);
      for (std::size_t k = 0; k < n; ++k)
        inside[k] = win.contains(lattice.cell(k) - lattice.min_cell()) && (a[k] != 0 || (trial % 2 == 0 && b[k] != 0));
      const CellWindow want = bounding_window(lattice, inside);
      const CellWindow got = bits_window(lattice, ab, trial % 2 == 0 ? &bb : nullptr, win);
      EXPECT_EQ(got.lo, want.lo) << trial;
      EXPECT_EQ(got.hi, want.hi) << trial;
    }
    EXPECT_TRUE(bits_window(lattice, ab, &bb, CellWindow{}).empty());
    CellBits out;
    EXPECT_THROW(pack_below_into(lattice, std::vector<uint8_t>(n - 1), 3, out), std::invalid_argument);
    EXPECT_THROW(pack_below_into(std::vector<uint8_t>(n - 1), 3, CellBits(n), out), std::invalid_argument);
    EXPECT_THROW(
        pack_below_into(lattice, std::vector<uint8_t>(n), 3, CellWindow{Vec3i::Zero(), d + Vec3i::Ones()}, out),
        std::invalid_argument);
    EXPECT_THROW(bits_window(lattice, CellBits(n + 1), nullptr, CellWindow::all(lattice)), std::invalid_argument);
  }
}

}  // namespace
}  // namespace closerange::fuse
