//! CompactReachableSet and reach::advanced: a wider sweep kept and advanced in time.
#include <closerange/reach/reachability_grid.hpp>

#include "sweep.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace closerange::reach {

VoxelMask CompactReachableSet::members() const {
  VoxelMask out(ticks.size());
  const uint8_t* __restrict t = ticks.data();
  uint8_t* __restrict in = out.data();
  for (std::size_t i = 0; i < ticks.size(); ++i) in[i] = t[i] != kUnreachable;
  return out;
}

CompactReachableSet compact(const ReachableSet& set, double horizon) {
  if (!(horizon > 0.0)) throw std::invalid_argument("compact: horizon must be positive");
  CompactReachableSet out;
  out.tick = detail::compact_tick_edge(horizon);
  out.dims = set.dims;
  out.sweep_cell = set.sweep_cell;
  out.ticks.resize(set.min_time.size());
  // Rounded down (a lower bound); a time above the horizon (none should be) keeps the last tick.
  for (std::size_t i = 0; i < set.min_time.size(); ++i) out.ticks[i] = detail::compact_tick(set.min_time[i], out.tick);
  return out;
}

namespace {

void check_advance(double tau, double horizon) {
  if (!(tau >= 0.0 && std::isfinite(tau))) throw std::invalid_argument("advanced: tau must be finite and >= 0");
  if (!(horizon > 0.0)) throw std::invalid_argument("advanced: horizon must be positive");
}

//! Whether a cell of tick k of `wider` is in the advanced set: max(0, k·tick − tau) ≤ horizon.
bool in_advanced(const CompactReachableSet& wider, int k, double tau, double horizon) {
  return k != CompactReachableSet::kUnreachable && std::max(0.0, k * wider.tick - tau) <= horizon;
}

}  // namespace

uint8_t advanced_threshold(const CompactReachableSet& wider, double tau, double horizon) {
  check_advance(tau, horizon);
  // The members are the cells whose tick is at most the last tick still in (ticks only grow with time).
  int last = -1;
  while (last + 1 < CompactReachableSet::kUnreachable && in_advanced(wider, last + 1, tau, horizon)) ++last;
  return static_cast<uint8_t>(last + 1);  // last < kUnreachable: at most 255
}

VoxelMask advanced_members(const CompactReachableSet& wider, double tau, double horizon) {
  const uint8_t threshold = advanced_threshold(wider, tau, horizon);
  VoxelMask out(wider.ticks.size());
  const std::size_t size = wider.ticks.size();
  const uint8_t* __restrict ticks = wider.ticks.data();
  uint8_t* __restrict in = out.data();
  for (std::size_t i = 0; i < size; ++i) in[i] = ticks[i] < threshold;  // a loop the compiler vectorises
  return out;
}

ReachableSet advanced(const CompactReachableSet& wider, double tau, double horizon) {
  check_advance(tau, horizon);
  ReachableSet out;
  out.dims = wider.dims;
  out.sweep_cell = wider.sweep_cell;
  out.min_time.resize(wider.ticks.size());
  out.reachable.resize(wider.ticks.size());
  // One value per tick: the table is exact for every cell with that tick.
  constexpr float kInf = std::numeric_limits<float>::infinity();
  std::array<float, 256> time_of;
  std::array<uint8_t, 256> in_of;
  for (int k = 0; k < 256; ++k) {
    const double t = k == CompactReachableSet::kUnreachable ? kInf : std::max(0.0, k * wider.tick - tau);
    auto f = static_cast<float>(t);
    if (f > t) f = std::nextafter(f, 0.0f);  // a lower bound after rounding too
    in_of[k] = in_advanced(wider, k, tau, horizon);
    time_of[k] = in_of[k] ? f : kInf;
  }
  for (std::size_t i = 0; i < wider.ticks.size(); ++i) {
    out.min_time[i] = time_of[wider.ticks[i]];
    out.reachable[i] = in_of[wider.ticks[i]];
  }
  return out;
}

}  // namespace closerange::reach
