// Per-frame helpers of sensor placement evaluation (SPEC §3.3 `closerange coverage`).
#include <closerange/coverage.hpp>

#include <algorithm>
#include <cstring>
#include <numeric>
#include <stdexcept>

namespace closerange::coverage {

namespace {

//! The lattice position of increasing flat indices without a division per cell: the row (k / nx) and its
//! y and z follow the cells with forward steps, at most one per row of the lattice over a whole pass.
struct RowCursor {
  int64_t nx, ny;
  int64_t row_start = 0, y = 0, z = 0;  //!< of the row holding the last cell: its first index, y, z
  //! Moves to the row of k (≥ the last cell's); then k − row_start is k's x.
  void advance(int64_t k) {
    while (k >= row_start + nx) {
      row_start += nx;
      if (++y == ny) {
        y = 0;
        ++z;
      }
    }
  }
};

}  // namespace

std::vector<int64_t> members(const VoxelMask& mask) {
  const std::size_t size = mask.size();
  const uint8_t* data = mask.data();
  std::size_t count = 0;
  for (std::size_t k = 0; k < size; ++k) count += data[k] != 0 ? 1 : 0;
  // branch-free: every cell writes its index, only set ones advance (one spare slot for the last write)
  std::vector<int64_t> out(count + 1);
  std::size_t n = 0;
  for (std::size_t k = 0; k < size && n < count; ++k) {
    out[n] = static_cast<int64_t>(k);
    n += data[k] != 0 ? 1 : 0;
  }
  out.resize(count);
  return out;
}

Components components(std::span<const int64_t> cells, int64_t nx, int64_t ny, int64_t nz) {
  if (nx <= 0 || ny <= 0 || nz <= 0) throw std::invalid_argument("components: the lattice's dims must be positive");
  const std::size_t n = cells.size();
  const int64_t layer = nx * ny;
  for (std::size_t i = 0; i < n; ++i) {
    if (cells[i] < 0 || cells[i] >= layer * nz || (i > 0 && cells[i] <= cells[i - 1]))
      throw std::invalid_argument("components: cells must be strictly increasing lattice indices");
  }
  // Union-find over the cells' positions; every root is the first (smallest) cell of its set.
  std::vector<std::size_t> parent(n);
  auto find = [&parent](std::size_t a) {
    while (parent[a] != a) {
      parent[a] = parent[parent[a]];
      a = parent[a];
    }
    return a;
  };
  auto unite = [&](std::size_t a, std::size_t b) {
    a = find(a);
    b = find(b);
    if (a < b) parent[b] = a;
    if (b < a) parent[a] = b;
  };
  // The −y and −z neighbours of increasing cells are increasing too: one forward cursor each.
  std::size_t below_y = 0, below_z = 0;
  RowCursor at{nx, ny};
  for (std::size_t i = 0; i < n; ++i) {
    const int64_t k = cells[i];
    parent[i] = i;
    at.advance(k);
    if (k > at.row_start && i > 0 && cells[i - 1] == k - 1) unite(i, i - 1);
    if (at.y > 0) {
      const int64_t target = k - nx;
      while (cells[below_y] < target) ++below_y;
      if (cells[below_y] == target) unite(i, below_y);
    }
    if (k >= layer) {
      const int64_t target = k - layer;
      while (cells[below_z] < target) ++below_z;
      if (cells[below_z] == target) unite(i, below_z);
    }
  }
  Components out;
  out.label.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    const std::size_t root = find(i);
    if (root == i) {
      out.label[i] = static_cast<int32_t>(out.size.size());
      out.size.push_back(0);
    } else {
      out.label[i] = out.label[root];  // root < i: numbered already
    }
    ++out.size[static_cast<std::size_t>(out.label[i])];
  }
  return out;
}

std::vector<Spot> largest(const Components& c, std::span<const int64_t> cells, int64_t nx, int64_t ny,
                          const std::array<int64_t, 3>& min_cell, double resolution, std::size_t count) {
  if (c.label.size() != cells.size()) throw std::invalid_argument("largest: one label per cell");
  std::vector<int32_t> order(c.size.size());
  std::iota(order.begin(), order.end(), 0);
  count = std::min(count, order.size());
  std::partial_sort(order.begin(), order.begin() + static_cast<std::ptrdiff_t>(count), order.end(),
                    [&c](int32_t a, int32_t b) {
                      const int64_t sa = c.size[static_cast<std::size_t>(a)], sb = c.size[static_cast<std::size_t>(b)];
                      return sa != sb ? sa > sb : a < b;
                    });
  std::vector<Spot> out(count);
  std::vector<int32_t> slot(c.size.size(), -1);  // label -> its place in out
  for (std::size_t s = 0; s < count; ++s) {
    out[s].label = order[s];
    out[s].size = c.size[static_cast<std::size_t>(order[s])];
    slot[static_cast<std::size_t>(order[s])] = static_cast<int32_t>(s);
  }
  RowCursor at{nx, ny};
  for (std::size_t i = 0; i < cells.size(); ++i) {
    const int32_t s = slot[static_cast<std::size_t>(c.label[i])];
    if (s < 0) continue;
    const int64_t k = cells[i];
    at.advance(k);
    const int64_t xyz[3] = {k - at.row_start + min_cell[0], at.y + min_cell[1], at.z + min_cell[2]};
    for (int a = 0; a < 3; ++a)
      out[static_cast<std::size_t>(s)].centroid[static_cast<std::size_t>(a)] +=
          (static_cast<double>(xyz[a]) + 0.5) * resolution;
  }
  for (Spot& spot : out)
    for (double& v : spot.centroid) v /= static_cast<double>(spot.size);
  return out;
}

double pairwise_sum(std::span<const double> a) {
  // numpy's pairwise_sum (loops_utils.h), the order of its additions kept exactly
  const std::size_t n = a.size();
  if (n < 8) {
    double res = 0.0;
    for (const double v : a) res += v;
    return res;
  }
  if (n <= 128) {
    double r[8];
    for (std::size_t j = 0; j < 8; ++j) r[j] = a[j];
    std::size_t i = 8;
    for (; i < n - (n % 8); i += 8)
      for (std::size_t j = 0; j < 8; ++j) r[j] += a[i + j];
    double res = ((r[0] + r[1]) + (r[2] + r[3])) + ((r[4] + r[5]) + (r[6] + r[7]));
    for (; i < n; ++i) res += a[i];
    return res;
  }
  std::size_t half = n / 2;
  half -= half % 8;
  return pairwise_sum(a.first(half)) + pairwise_sum(a.subspan(half));
}

}  // namespace closerange::coverage
