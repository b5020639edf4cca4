// coverage::components and coverage::members (closerange coverage's blind spots) against a breadth-first
// search over the whole lattice.
#include <gtest/gtest.h>
#include <closerange/coverage.hpp>

#include <cstdint>
#include <queue>
#include <random>
#include <stdexcept>
#include <vector>

namespace closerange {
namespace {

//! Components by breadth-first search from each unvisited cell in increasing index order: the reference.
std::vector<int32_t> reference_labels(const std::vector<uint8_t>& grid, int64_t nx, int64_t ny, int64_t nz) {
  std::vector<int32_t> label(grid.size(), -1);
  int32_t next = 0;
  for (int64_t start = 0; start < static_cast<int64_t>(grid.size()); ++start) {
    if (!grid[static_cast<std::size_t>(start)] || label[static_cast<std::size_t>(start)] >= 0) continue;
    std::queue<int64_t> todo;
    todo.push(start);
    label[static_cast<std::size_t>(start)] = next;
    while (!todo.empty()) {
      const int64_t k = todo.front();
      todo.pop();
      const int64_t x = k % nx, y = (k / nx) % ny, z = k / (nx * ny);
      const int64_t steps[6][3] = {{-1, 0, 0}, {1, 0, 0}, {0, -1, 0}, {0, 1, 0}, {0, 0, -1}, {0, 0, 1}};
      for (const auto& s : steps) {
        const int64_t a = x + s[0], b = y + s[1], c = z + s[2];
        if (a < 0 || b < 0 || c < 0 || a >= nx || b >= ny || c >= nz) continue;
        const auto j = static_cast<std::size_t>((c * ny + b) * nx + a);
        if (grid[j] && label[j] < 0) {
          label[j] = next;
          todo.push(static_cast<int64_t>(j));
        }
      }
    }
    ++next;
  }
  return label;
}

TEST(CoverageComponents, EqualBreadthFirstSearchOnRandomGrids) {
  std::mt19937 rng(7);
  for (int trial = 0; trial < 60; ++trial) {
    const int64_t nx = 1 + trial % 9, ny = 1 + (trial / 3) % 7, nz = 1 + trial % 5;
    const double fill = 0.15 + 0.1 * (trial % 7);
    std::bernoulli_distribution on(fill);
    std::vector<uint8_t> grid(static_cast<std::size_t>(nx * ny * nz));
    for (auto& g : grid) g = on(rng) ? 1 : 0;
    const std::vector<int64_t> cells = coverage::members(grid);
    std::vector<int64_t> expected_cells;
    for (std::size_t k = 0; k < grid.size(); ++k)
      if (grid[k]) expected_cells.push_back(static_cast<int64_t>(k));
    ASSERT_EQ(cells, expected_cells);
    const coverage::Components c = coverage::components(cells, nx, ny, nz);
    const std::vector<int32_t> expected = reference_labels(grid, nx, ny, nz);
    ASSERT_EQ(c.label.size(), cells.size());
    std::vector<int64_t> sizes;
    for (std::size_t i = 0; i < cells.size(); ++i) {
      const int32_t want = expected[static_cast<std::size_t>(cells[i])];
      EXPECT_EQ(c.label[i], want) << "trial " << trial << " cell " << cells[i];
      if (static_cast<std::size_t>(want) >= sizes.size()) sizes.resize(static_cast<std::size_t>(want) + 1, 0);
      ++sizes[static_cast<std::size_t>(want)];
    }
    EXPECT_EQ(c.size, sizes) << "trial " << trial;
  }
}

TEST(CoverageComponents, CellsAcrossARowOrLayerEdgeAreNotNeighbours) {
  // 4 × 3 × 2: cell 3 (x = 3, y = 0) and cell 4 (x = 0, y = 1) are consecutive indices but not neighbours;
  // cell 11 (x = 3, y = 2, z = 0) and 12 (x = 0, y = 0, z = 1) neither.
  const coverage::Components c = coverage::components(std::vector<int64_t>{3, 4, 11, 12}, 4, 3, 2);
  EXPECT_EQ(c.label, (std::vector<int32_t>{0, 1, 2, 3}));
  const coverage::Components d = coverage::components(std::vector<int64_t>{0, 12}, 4, 3, 2);  // z neighbours
  EXPECT_EQ(d.label, (std::vector<int32_t>{0, 0}));
  EXPECT_EQ(d.size, (std::vector<int64_t>{2}));
  EXPECT_TRUE(coverage::components(std::vector<int64_t>{}, 4, 3, 2).size.empty());
}

TEST(CoverageComponents, LargestAreTheBiggestFirstWithTheirCentroids) {
  // 5 × 3 × 1 at 0.5 m from cell (−2, 0, 4): on row y = 0 {0, 1} and {3}, on row y = 2 {12, 13, 14}.
  const std::vector<int64_t> cells{0, 1, 3, 12, 13, 14};
  const coverage::Components c = coverage::components(cells, 5, 3, 1);
  EXPECT_EQ(c.size, (std::vector<int64_t>{2, 1, 3}));
  const std::vector<coverage::Spot> top = coverage::largest(c, cells, 5, 3, {-2, 0, 4}, 0.5, 2);
  ASSERT_EQ(top.size(), 2u);
  EXPECT_EQ(top[0].label, 2);
  EXPECT_EQ(top[0].size, 3);
  EXPECT_DOUBLE_EQ(top[0].centroid[0], 0.75);  // centres 0.25, 0.75, 1.25
  EXPECT_DOUBLE_EQ(top[0].centroid[1], 1.25);
  EXPECT_DOUBLE_EQ(top[0].centroid[2], 2.25);
  EXPECT_EQ(top[1].label, 0);
  EXPECT_DOUBLE_EQ(top[1].centroid[0], -0.5);                                   // centres −0.75, −0.25
  EXPECT_EQ(coverage::largest(c, cells, 5, 3, {0, 0, 0}, 0.5, 10).size(), 3u);  // all of them
  const std::vector<int64_t> apart{1, 3};  // two of one cell each: the tie goes to the first
  EXPECT_EQ(coverage::largest(coverage::components(apart, 5, 3, 1), apart, 5, 3, {0, 0, 0}, 0.5, 1)[0].label, 0);
  EXPECT_THROW(coverage::largest(c, apart, 5, 3, {0, 0, 0}, 0.5, 1), std::invalid_argument);
}

TEST(CoverageComponents, RejectsUnsortedOrOutsideCells) {
  EXPECT_THROW(coverage::components(std::vector<int64_t>{2, 1}, 4, 3, 2), std::invalid_argument);
  EXPECT_THROW(coverage::components(std::vector<int64_t>{1, 1}, 4, 3, 2), std::invalid_argument);
  EXPECT_THROW(coverage::components(std::vector<int64_t>{24}, 4, 3, 2), std::invalid_argument);
  EXPECT_THROW(coverage::components(std::vector<int64_t>{-1}, 4, 3, 2), std::invalid_argument);
}

}  // namespace
}  // namespace closerange
