//! A surface measured within the noise margin of the sensor (free end m − margin(m) ≤ 0, floored to 0 mm in the
//! ray table) is still a seen surface: its cells are in O (SPEC §4), never in F. The table stores such a ray's lane 3
//! (65535 − max f) as 65535, the "no ray" value, so a footprint holding only such rays must not be taken for one
//! without rays.
#include <gtest/gtest.h>
#include <closerange/classify/projection.hpp>

#include "classify/ray_span.hpp"
#include "classify/scene.hpp"

namespace closerange::classify {
namespace {

//! Cells of P (the obstacle points) missing from O, and cells of P in F.
std::pair<std::size_t, std::size_t> surface_misses(const SensorSets& sets) {
  std::size_t not_in_o = 0, in_f = 0;
  for (std::size_t i = 0; i < sets.P.size(); ++i) {
    not_in_o += sets.P[i] && !sets.O[i];
    in_f += sets.P[i] && sets.F[i];
  }
  return {not_in_o, in_f};
}

void check_surface_in_o(const sensor::Sensor& sensor, const Isometry3& T, const std::vector<testing::Primitive>& scene,
                        const Lattice& lattice) {
  const auto rays = testing::render(sensor, T, scene);
  std::size_t measured = 0;
  for (std::size_t k = 0; k < rays.label.size(); ++k) {
    if (rays.label[k] != filter::RayLabel::obstacle) continue;
    ++measured;
    const double m = std::max<double>(rays.range.value[k], sensor::range_min(sensor.model));
    ASSERT_LE(m - sensor.noise.margin(m), 0.0) << "the scene must put every return within the noise margin";
  }
  ASSERT_GT(measured, 100u);
  const PreparedRays prepared = prepare_rays(lattice, sensor, T, rays);
  for (const auto& [name, sets] : {std::pair{"fast", compute_sensor_sets(prepared)},
                                   {"by nodes", detail::compute_sensor_sets_by_nodes(prepared, {})},
                                   {"by voxels", detail::compute_sensor_sets_by_voxels(prepared, {})}}) {
    ASSERT_GT(testing::count_not_in(sets.P, VoxelMask(sets.P.size(), 0)), 10u) << name;
    const auto [not_in_o, in_f] = surface_misses(sets);
    EXPECT_EQ(not_in_o, 0u) << name << ": surface cells left out of O";
    EXPECT_EQ(in_f, 0u) << name << ": surface cells in F";
  }
}

//! A camera (range_min 0.6 m) with a 0.75 m noise margin before a wall at 0.7 m filling its image: every ray's free
//! end is ≤ 0.
TEST(SensorSetsNoiseMargin, CameraWallWithinMargin) {
  const Lattice lattice(0.05, Box{Vec3(0.0, -0.8, -0.6), Vec3(1.6, 0.8, 0.6)});
  auto camera = testing::make_camera(64, 48);
  camera.noise = sensor::NoiseModel{0.25, 0.0, 0.0, 3.0};
  const Isometry3 T = testing::camera_looking_along_x(Vec3(0.02, 0.03, 0.01));
  testing::Primitive wall;
  wall.box = Box{Vec3(0.72, -50, -50), Vec3(0.8, 50, 50)};
  check_surface_in_o(camera, T, {wall}, lattice);
}

//! The same for a lidar (range_min 0.2 m, margin 0.6 m) in a room whose walls lie 0.25 m off: the column path.
TEST(SensorSetsNoiseMargin, LidarWallsWithinMargin) {
  const Lattice lattice(0.05, Box{Vec3(-0.5, -0.5, -0.4), Vec3(0.5, 0.5, 0.4)});
  auto lidar = testing::make_lidar();
  lidar.noise = sensor::NoiseModel{0.2, 0.0, 0.0, 3.0};
  Isometry3 T = Isometry3::Identity();
  T.translation() = Vec3(0.01, 0.02, 0.0);
  std::vector<testing::Primitive> room;
  for (int a = 0; a < 2; ++a)
    for (double s : {-1.0, 1.0}) {
      testing::Primitive wall;
      Vec3 lo(-50, -50, -50), hi(50, 50, 50);
      (s > 0 ? lo : hi)[a] = 0.25 * s;
      (s > 0 ? hi : lo)[a] = 0.3 * s;
      wall.box = Box{lo, hi};
      room.push_back(wall);
    }
  check_surface_in_o(lidar, T, room, lattice);
}

}  // namespace
}  // namespace closerange::classify
