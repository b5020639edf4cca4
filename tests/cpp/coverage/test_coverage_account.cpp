// coverage::account (one fused frame's classes on C(t)) against the cell-by-cell count it replaced, on random sets.
#include <gtest/gtest.h>
#include <closerange/coverage.hpp>
#include <closerange/pipeline.hpp>

#include <cstdint>
#include <memory>
#include <random>
#include <vector>

namespace closerange {
namespace {

//! The classes cell by cell over C(t) in increasing order, each class's weights summed by pairwise_sum: the oracle.
coverage::FrameAccount reference(const FrameResult& r, const std::vector<double>& d, double length, double near) {
  coverage::FrameAccount out;
  const std::size_t count = r.sensors.size();
  out.present.assign(count, 0);
  out.sensor_observed.assign(count, 0);
  out.sensor_unique.assign(count, 0);
  out.sensor_w_observed.assign(count, 0.0);
  out.sensor_w_unique.assign(count, 0.0);
  std::vector<double> all, observed, two_plus, robot_hidden;
  std::vector<std::vector<double>> seen_w(count), alone_w(count);
  std::size_t c = 0;
  r.reachable.for_each([&](std::size_t k) {
    const double w = 1.0 / (1.0 + d[c] / length);
    all.push_back(w);
    int by = 0;
    bool robot = false;
    std::vector<uint8_t> seen(count, 0);
    for (std::size_t i = 0; i < count; ++i) {
      const auto& s = r.sensors[i].sets;
      if (!s) continue;
      seen[i] = (s->P[k] | s->O[k] | s->F[k]) != 0;
      by += seen[i];
      robot = robot || s->R[k] != 0;
    }
    if (by > 0) {
      observed.push_back(w);
      if (by >= 2) two_plus.push_back(w);
      for (std::size_t i = 0; i < count; ++i) {
        if (!seen[i]) continue;
        seen_w[i].push_back(w);
        if (by == 1) alone_w[i].push_back(w);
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
  out.reachable = static_cast<int64_t>(all.size());
  out.observed = static_cast<int64_t>(observed.size());
  out.observed_2plus = static_cast<int64_t>(two_plus.size());
  out.robot_hidden = static_cast<int64_t>(robot_hidden.size());
  out.w_reachable = coverage::pairwise_sum(all);
  out.w_observed = coverage::pairwise_sum(observed);
  out.w_observed_2plus = coverage::pairwise_sum(two_plus);
  out.w_robot_hidden = coverage::pairwise_sum(robot_hidden);
  for (std::size_t i = 0; i < count; ++i) {
    if (!r.sensors[i].sets) continue;
    out.present[i] = 1;
    out.sensor_observed[i] = static_cast<int64_t>(seen_w[i].size());
    out.sensor_unique[i] = static_cast<int64_t>(alone_w[i].size());
    out.sensor_w_observed[i] = coverage::pairwise_sum(seen_w[i]);
    out.sensor_w_unique[i] = coverage::pairwise_sum(alone_w[i]);
  }
  return out;
}

TEST(CoverageAccount, EqualsTheCellByCellCountOnRandomSets) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  // lattice sizes that end within a word and on one; sensors absent, sparse and dense
  for (const std::size_t size :
       {std::size_t{1}, std::size_t{63}, std::size_t{64}, std::size_t{1000}, std::size_t{4103}}) {
    for (int trial = 0; trial < 6; ++trial) {
      FrameResult r;
      r.reachable = fuse::CellBits(size);
      const double reach = 0.2 + 0.15 * trial;
      for (std::size_t k = 0; k < size; ++k)
        if (unit(rng) < reach) r.reachable.set(k);
      const std::size_t sensors = 1 + static_cast<std::size_t>(trial % 4);
      for (std::size_t i = 0; i < sensors; ++i) {
        SensorView view;
        view.name = "s" + std::to_string(i);
        if (i != 1 || trial % 2 == 0) {  // sensor 1 absent every other trial
          auto sets = std::make_shared<classify::SensorSets>();
          const double density = 0.05 + 0.3 * unit(rng);
          for (VoxelMask* mask : {&sets->P, &sets->O, &sets->R, &sets->F}) {
            mask->assign(size, 0);
            for (std::size_t k = 0; k < size; ++k)
              if (unit(rng) < density) (*mask)[k] = static_cast<uint8_t>(1 + rng() % 255);
          }
          view.sets = sets;
        }
        r.sensors.push_back(view);
      }
      const std::size_t n = r.reachable.count();
      std::vector<double> d(n);
      for (double& v : d) v = 1.5 * unit(rng);
      const auto got = coverage::account(r, d, 0.5, 0.5);
      const auto want = reference(r, d, 0.5, 0.5);
      EXPECT_EQ(got.reachable, want.reachable);
      EXPECT_EQ(got.observed, want.observed);
      EXPECT_EQ(got.observed_2plus, want.observed_2plus);
      EXPECT_EQ(got.robot_hidden, want.robot_hidden);
      // bit for bit: the same weights summed in the same order
      EXPECT_EQ(got.w_reachable, want.w_reachable);
      EXPECT_EQ(got.w_observed, want.w_observed);
      EXPECT_EQ(got.w_observed_2plus, want.w_observed_2plus);
      EXPECT_EQ(got.w_robot_hidden, want.w_robot_hidden);
      EXPECT_EQ(got.present, want.present);
      EXPECT_EQ(got.sensor_observed, want.sensor_observed);
      EXPECT_EQ(got.sensor_unique, want.sensor_unique);
      EXPECT_EQ(got.sensor_w_observed, want.sensor_w_observed);
      EXPECT_EQ(got.sensor_w_unique, want.sensor_w_unique);
      EXPECT_EQ(got.unknown, want.unknown);
      EXPECT_EQ(got.unknown_d, want.unknown_d);
      EXPECT_EQ(got.near_unknown, want.near_unknown);
      EXPECT_EQ(got.near_unknown_d, want.near_unknown_d);
    }
  }
}

}  // namespace
}  // namespace closerange
