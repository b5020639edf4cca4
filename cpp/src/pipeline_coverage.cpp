// Each sensor's sets restricted to C(t), for sensor placement evaluation (SPEC §3.3 `closerange coverage`).
#include <closerange/coverage.hpp>
#include <closerange/pipeline.hpp>

#include <algorithm>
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

coverage::FrameAccount coverage::account(const FrameResult& result, std::span<const double> d, double weight_length,
                                         double near) {
  const std::size_t n = result.reachable.count();
  if (d.size() != n) throw std::invalid_argument("coverage account: one distance per cell of C(t)");
  const auto sensors = present_sets(result, "coverage account");
  const std::size_t m = sensors.size(), count = result.sensors.size();
  FrameAccount out;
  out.present.assign(count, 0);
  out.sensor_observed.assign(count, 0);
  out.sensor_unique.assign(count, 0);
  out.sensor_w_observed.assign(count, 0.0);
  out.sensor_w_unique.assign(count, 0.0);
  // each class's weights in cell order, summed as numpy sums w[mask] once the pass is done; the buffers keep their
  // capacity from frame to frame (no allocation and no fresh pages per frame)
  thread_local std::vector<double> all, observed, two_plus, robot_hidden;
  // the weights first, in a loop of their own: the two divisions per cell pipeline (and vectorise) there, the same
  // doubles as one by one (the numpy path's operations, in its order)
  all.resize(n);
  for (std::size_t c = 0; c < n; ++c) all[c] = 1.0 / (1.0 + d[c] / weight_length);
  thread_local std::vector<std::vector<double>> seen_w, alone_w;
  seen_w.resize(std::max(seen_w.size(), m));
  alone_w.resize(std::max(alone_w.size(), m));
  for (std::vector<double>* v : {&observed, &two_plus, &robot_hidden}) v->clear();
  for (std::size_t j = 0; j < m; ++j) {
    seen_w[j].clear();
    alone_w[j].clear();
  }
  out.unknown.reserve(n);
  out.unknown_d.reserve(n);
  std::vector<uint8_t> seen(m);
  std::size_t c = 0;
  result.reachable.for_each([&](std::size_t k) {
    const double w = all[c];
    int by = 0;
    bool robot = false;
    for (std::size_t j = 0; j < m; ++j) {
      const classify::SensorSets& s = *sensors[j].second;
      seen[j] = (s.P[k] | s.O[k] | s.F[k]) != 0 ? 1 : 0;
      by += seen[j];
      robot = robot || s.R[k] != 0;
    }
    if (by > 0) {
      observed.push_back(w);
      if (by >= 2) two_plus.push_back(w);
      for (std::size_t j = 0; j < m; ++j) {
        if (!seen[j]) continue;
        seen_w[j].push_back(w);
        if (by == 1) alone_w[j].push_back(w);
      }
    } else {
      out.unknown.push_back(static_cast<int64_t>(k));
      out.unknown_d.push_back(d[c]);
      if (d[c] <= near) {
        out.near_unknown.push_back(static_cast<int64_t>(k));
        out.near_unknown_d.push_back(d[c]);
      }
      if (robot) robot_hidden.push_back(w);
    }
    ++c;
  });
  out.reachable = static_cast<int64_t>(n);
  out.observed = static_cast<int64_t>(observed.size());
  out.observed_2plus = static_cast<int64_t>(two_plus.size());
  out.robot_hidden = static_cast<int64_t>(robot_hidden.size());
  out.w_reachable = pairwise_sum(all);
  out.w_observed = pairwise_sum(observed);
  out.w_observed_2plus = pairwise_sum(two_plus);
  out.w_robot_hidden = pairwise_sum(robot_hidden);
  for (std::size_t j = 0; j < m; ++j) {
    const std::size_t i = sensors[j].first;
    out.present[i] = 1;
    out.sensor_observed[i] = static_cast<int64_t>(seen_w[j].size());
    out.sensor_unique[i] = static_cast<int64_t>(alone_w[j].size());
    out.sensor_w_observed[i] = pairwise_sum(seen_w[j]);
    out.sensor_w_unique[i] = pairwise_sum(alone_w[j]);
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
