// Each sensor's sets restricted to C(t), for sensor placement evaluation (SPEC §3.3 `closerange coverage`).
#include <closerange/pipeline.hpp>

#include <stdexcept>

namespace closerange {

SensorsInReach sensors_in_reach(const FrameResult& result) {
  const std::size_t size = result.reachable.size();
  std::vector<int64_t> members;  // C(t)'s cells in index order
  members.reserve(result.reachable.count());
  result.reachable.for_each([&](std::size_t k) { members.push_back(static_cast<int64_t>(k)); });
  SensorsInReach out;
  out.cells = members.size();
  out.present.assign(result.sensors.size(), 0);
  out.robot.assign(members.size(), 0);
  for (std::size_t i = 0; i < result.sensors.size(); ++i) {
    const classify::SensorSets* sets = result.sensors[i].sets.get();
    if (!sets) continue;
    for (const VoxelMask* mask : {&sets->P, &sets->O, &sets->R, &sets->F}) {
      if (mask->size() != size) {
        throw std::invalid_argument("sensors_in_reach: " + result.sensors[i].name +
                                    "'s sets do not hold P, O, R and F on the lattice (the pipeline needs "
                                    "all_sensor_sets)");
      }
    }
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
