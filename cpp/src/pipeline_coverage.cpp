// Each sensor's sets restricted to C(t), for sensor placement evaluation (SPEC §3.3 `closerange coverage`).
#include <closerange/coverage.hpp>
#include <closerange/pipeline.hpp>

#include <algorithm>
#include <bit>
#include <cstdint>
#include <cstring>
#include <span>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

namespace closerange {

namespace {

//! The frame's sensors that hold sets (config order); throws when a present one's sets are not on the lattice.
std::vector<std::pair<std::size_t, const classify::SensorSets*>> present_sets(const FrameResult& result,
                                                                              const char* what) {
  const std::size_t size = result.reachable.size();
  std::vector<std::pair<std::size_t, const classify::SensorSets*>> out;
  for (std::size_t i = 0; i < result.sensors.size(); ++i) {
    const classify::SensorSets* sets = result.sensors[i].sets.get();
    if (!sets) continue;
    for (const VoxelMask* mask : {&sets->P, &sets->O, &sets->R, &sets->F}) {
      if (mask->size() != size) {
        throw std::invalid_argument(std::string(what) + ": " + result.sensors[i].name +
                                    "'s sets do not hold P, O, R and F on the lattice (the pipeline needs "
                                    "all_sensor_sets)");
      }
    }
    out.emplace_back(i, sets);
  }
  return out;
}

}  // namespace

namespace {

//! Bit b of the result: whether any of a[k0 + b], b2[k0 + b], c[k0 + b] is nonzero (b < count ≤ 64). Eight bytes at a
//! time: a nonzero byte's bits folded into its lowest, the eight lowest bits gathered by one multiplication.
uint64_t nonzero_bits(const uint8_t* a, const uint8_t* b2, const uint8_t* c, std::size_t k0, std::size_t count) {
  uint64_t out = 0;
  std::size_t i = 0;
  for (; i + 8 <= count; i += 8) {
    uint64_t x = 0, y = 0, z = 0;
    std::memcpy(&x, a + k0 + i, 8);
    if (b2) std::memcpy(&y, b2 + k0 + i, 8);
    if (c) std::memcpy(&z, c + k0 + i, 8);
    uint64_t v = x | y | z;
    v |= v >> 4;
    v |= v >> 2;
    v |= v >> 1;
    v &= 0x0101010101010101ULL;
    out |= ((v * 0x0102040810204080ULL) >> 56) << i;
  }
  for (; i < count; ++i) {
    const bool set = a[k0 + i] != 0 || (b2 && b2[k0 + i] != 0) || (c && c[k0 + i] != 0);
    out |= static_cast<uint64_t>(set) << i;
  }
  return out;
}

}  // namespace

coverage::FrameAccount coverage::account(const FrameResult& result, std::span<const double> d, double weight_length,
                                         double near) {
  const std::size_t n = result.reachable.count();
  if (d.size() != n) throw std::invalid_argument("coverage account: one distance per cell of C(t)");
  const auto sensors = present_sets(result, "coverage account");
  const std::size_t m = sensors.size(), count = result.sensors.size(), size = result.reachable.size();
  FrameAccount out;
  out.present.assign(count, 0);
  out.sensor_observed.assign(count, 0);
  out.sensor_unique.assign(count, 0);
  out.sensor_w_observed.assign(count, 0.0);
  out.sensor_w_unique.assign(count, 0.0);
  // Each class's weights in cell order, summed as numpy sums w[mask] once the pass is done. The buffers keep their
  // size from frame to frame (no allocation, no fresh pages) and are written by position: a class's values are
  // [0, its count).
  thread_local std::vector<double> all, observed, two_plus, robot_hidden;
  thread_local std::vector<std::vector<double>> seen_w, alone_w;
  auto room = [n](std::vector<double>& v) {
    if (v.size() < n) v.resize(n);
  };
  for (std::vector<double>* v : {&all, &observed, &two_plus, &robot_hidden}) room(*v);
  seen_w.resize(std::max(seen_w.size(), m));
  alone_w.resize(std::max(alone_w.size(), m));
  for (std::size_t j = 0; j < m; ++j) {
    room(seen_w[j]);
    room(alone_w[j]);
  }
  // the weights first, in a loop of their own: the two divisions per cell pipeline (and vectorise) there, the same
  // doubles as one by one (the numpy path's operations, in its order)
  for (std::size_t c = 0; c < n; ++c) all[c] = 1.0 / (1.0 + d[c] / weight_length);
  thread_local std::vector<int64_t> unknown_k, near_k;
  thread_local std::vector<double> unknown_d, near_d;
  if (unknown_k.size() < n) {
    unknown_k.resize(n), near_k.resize(n);
    unknown_d.resize(n), near_d.resize(n);
  }
  std::size_t n_obs = 0, n_two = 0, n_robot = 0, n_unknown = 0, n_near = 0;
  std::vector<std::size_t> n_seen(m, 0), n_alone(m, 0);
  std::vector<uint64_t> seen(m);
  // Word by word of C(t): each sensor's P ∪ O ∪ F (and R, where no sensor saw a cell) as bits, 64 cells at a time,
  // the classes as bit operations; then each cell of C(t) in increasing order hands its weight to its classes.
  const uint64_t* reach = result.reachable.words();
  std::size_t c = 0;
  for (std::size_t w = 0; w < result.reachable.word_count(); ++w) {
    const uint64_t r = reach[w];
    if (r == 0) continue;
    const std::size_t k0 = w << 6, span = std::min<std::size_t>(64, size - k0);
    uint64_t any = 0, two = 0;
    for (std::size_t j = 0; j < m; ++j) {
      const classify::SensorSets& s = *sensors[j].second;
      seen[j] = r & nonzero_bits(s.P.data(), s.O.data(), s.F.data(), k0, span);
      two |= any & seen[j];
      any |= seen[j];
    }
    const uint64_t single = any & ~two, unseen = r & ~any;
    uint64_t robot = 0;
    if (unseen != 0) {
      for (std::size_t j = 0; j < m; ++j)
        robot |= nonzero_bits(sensors[j].second->R.data(), nullptr, nullptr, k0, span);
      robot &= unseen;
    }
    for (uint64_t bits = r; bits != 0; bits &= bits - 1, ++c) {
      const uint64_t bit = bits & (~bits + 1);
      const double wc = all[c];
      if (any & bit) {
        observed[n_obs++] = wc;
        if (two & bit) two_plus[n_two++] = wc;
        for (std::size_t j = 0; j < m; ++j) {
          if (!(seen[j] & bit)) continue;
          seen_w[j][n_seen[j]++] = wc;
          if (single & bit) alone_w[j][n_alone[j]++] = wc;
        }
        continue;
      }
      const auto k = static_cast<int64_t>(k0 + static_cast<std::size_t>(std::countr_zero(bits)));
      unknown_k[n_unknown] = k;
      unknown_d[n_unknown++] = d[c];
      if (d[c] <= near) {
        near_k[n_near] = k;
        near_d[n_near++] = d[c];
      }
      if (robot & bit) robot_hidden[n_robot++] = wc;
    }
  }
  auto head = [](const std::vector<double>& v, std::size_t k) { return std::span<const double>(v.data(), k); };
  out.unknown.assign(unknown_k.begin(), unknown_k.begin() + static_cast<std::ptrdiff_t>(n_unknown));
  out.unknown_d.assign(unknown_d.begin(), unknown_d.begin() + static_cast<std::ptrdiff_t>(n_unknown));
  out.near_unknown.assign(near_k.begin(), near_k.begin() + static_cast<std::ptrdiff_t>(n_near));
  out.near_unknown_d.assign(near_d.begin(), near_d.begin() + static_cast<std::ptrdiff_t>(n_near));
  out.reachable = static_cast<int64_t>(n);
  out.observed = static_cast<int64_t>(n_obs);
  out.observed_2plus = static_cast<int64_t>(n_two);
  out.robot_hidden = static_cast<int64_t>(n_robot);
  out.w_reachable = pairwise_sum(head(all, n));
  out.w_observed = pairwise_sum(head(observed, n_obs));
  out.w_observed_2plus = pairwise_sum(head(two_plus, n_two));
  out.w_robot_hidden = pairwise_sum(head(robot_hidden, n_robot));
  for (std::size_t j = 0; j < m; ++j) {
    const std::size_t i = sensors[j].first;
    out.present[i] = 1;
    out.sensor_observed[i] = static_cast<int64_t>(n_seen[j]);
    out.sensor_unique[i] = static_cast<int64_t>(n_alone[j]);
    out.sensor_w_observed[i] = pairwise_sum(head(seen_w[j], n_seen[j]));
    out.sensor_w_unique[i] = pairwise_sum(head(alone_w[j], n_alone[j]));
  }
  return out;
}

SensorsInReach sensors_in_reach(const FrameResult& result) {
  std::vector<int64_t> members;  // C(t)'s cells in index order
  members.reserve(result.reachable.count());
  result.reachable.for_each([&](std::size_t k) { members.push_back(static_cast<int64_t>(k)); });
  SensorsInReach out;
  out.cells = members.size();
  out.present.assign(result.sensors.size(), 0);
  out.robot.assign(members.size(), 0);
  for (const auto& [i, sets] : present_sets(result, "sensors_in_reach")) {
    out.present[i] = 1;
    const std::size_t row = out.observed.size();
    out.observed.resize(row + members.size());
    uint8_t* observed = out.observed.data() + row;
    for (std::size_t c = 0; c < members.size(); ++c) {
      const auto k = static_cast<std::size_t>(members[c]);
      observed[c] = (sets->P[k] | sets->O[k] | sets->F[k]) != 0 ? 1 : 0;
      out.robot[c] = static_cast<uint8_t>(out.robot[c] | (sets->R[k] != 0 ? 1 : 0));
    }
  }
  return out;
}

}  // namespace closerange
