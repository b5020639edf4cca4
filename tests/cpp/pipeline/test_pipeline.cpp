// End-to-end checks of Pipeline::update on the built-in robot with analytic sensor data.
#include "pipeline/camera_config.hpp"
#include "reach/robot_motions.hpp"

#include <gtest/gtest.h>
#include <closerange/pipeline.hpp>

#include <cmath>
#include <iostream>
#include <limits>
#include <numbers>
#include <string>
#include <variant>

namespace closerange {
namespace {

using test::camera_config;

sensor::RangeImage flat_image(const sensor::SensorModel& model, float depth) {
  const auto& camera = std::get<sensor::DepthCamera>(model);
  sensor::RangeImage image{camera.width, camera.height, {}};
  image.value.assign(static_cast<std::size_t>(camera.width) * camera.height, depth);
  return image;
}

TEST(Pipeline, ReusedReachableSetMissesNoSampledMotionOnAFastArmMotion) {
  // The arm swinging at its velocity limits, joint states every 10 ms: the C(t) advanced from an
  // earlier sweep (within the slack) holds every cell that sampled admissible motions from the
  // current state reach, no later than they reach it.
  PipelineConfig reused_config = camera_config();
  reused_config.sensors.clear();
  PipelineConfig fresh_config = reused_config;
  fresh_config.reach_slack = 0.0;
  Pipeline reused(reused_config), fresh(fresh_config);
  const reach::testing::MovingRobot moving(reused.robot(), reused_config.robot.platform, 0.03);
  const Lattice& lattice = reused.lattice();
  const auto n = static_cast<Eigen::Index>(reused.robot().joint_names().size());
  std::mt19937 rng(4);
  int swept = 0, advanced = 0;
  double largest_growth = 0.0;
  for (int k = 0; k < 30; ++k) {
    const double t = 0.01 * k;
    Eigen::VectorXd q(n);
    for (Eigen::Index j = 0; j < n; ++j) {
      const double v = moving.velocity[static_cast<std::size_t>(j)];
      ASSERT_TRUE(v > 0.0 && std::isfinite(v));
      const double a = 0.5, w = v / a;  // peak speed a·w = the joint's limit
      q[j] = a * std::sin(w * t + static_cast<double>(j));
    }
    const FrameResult r = reused.update(t, q, Eigen::VectorXd::Zero(n));
    (r.reach_swept ? swept : advanced) += 1;
    const std::vector<float> min_time = r.min_time();
    ASSERT_EQ(min_time.size(), r.reachable.size());
    for (std::size_t i = 0; i < min_time.size(); ++i) ASSERT_EQ(std::isfinite(min_time[i]), r.reachable.test(i)) << i;
    for (int s = 0; s < 200; ++s) {
      const auto motion = moving.sample(q, reused_config.horizon, rng);
      moving.for_each_point(motion, [&](const Vec3& p) {
        const Vec3i c = lattice.cell_of(p);
        if (!lattice.contains(c)) return;
        const std::size_t i = lattice.index(c);
        ASSERT_TRUE(r.reachable.test(i)) << "frame " << k << " " << p.transpose();
        ASSERT_LE(min_time[i], motion.time + 1e-9) << "frame " << k << " " << p.transpose();
      });
    }
    const FrameResult f = fresh.update(t, q, Eigen::VectorXd::Zero(n));
    ASSERT_TRUE(f.reach_swept);
    largest_growth =
        std::max(largest_growth, static_cast<double>(r.reachable.count()) / static_cast<double>(f.reachable.count()));
  }
  std::cout << "reused C(t): " << swept << " sweeps, " << advanced << " advanced; at most " << largest_growth
            << "x the cells of a fresh sweep\n";
  // At full speed the slack (0.05 s) lasts a few frames of 10 ms; the set grows by its motion only.
  EXPECT_GT(swept, 3);
  EXPECT_GT(advanced, 10);
  EXPECT_LT(largest_growth, 1.5);
}

TEST(Pipeline, WallBeyondTheRobotIsObstacleOnlyWhereReachable) {
  Pipeline pipeline(camera_config());
  const Eigen::VectorXd q = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(pipeline.robot().joint_names().size()));
  // A wall at x = 1.5 m (3.5 m depth): the robot stands between camera and wall.
  pipeline.set_sensor_frame(0, 0.0, flat_image(pipeline.config().sensors[0].model, 3.5f), q);
  const FrameResult result = pipeline.update(0.0, q, Eigen::VectorXd::Zero(q.size()));

  EXPECT_GT(result.fusion.reachable_voxels, 0u);
  EXPECT_TRUE(result.fusion.stale_sensors.empty());
  // Every obstacle voxel is reachable (O(t) ⊆ C(t)), measured ⊆ obstacle, free ∩ obstacle = ∅.
  for (std::size_t i = 0; i < pipeline.lattice().size(); ++i) {
    if (result.fusion.obstacle.test(i)) {
      ASSERT_TRUE(result.reachable.test(i));
    }
    if (result.fusion.measured.test(i)) {
      ASSERT_TRUE(result.fusion.obstacle.test(i));
    }
    if (result.fusion.free.test(i)) {
      ASSERT_FALSE(result.fusion.obstacle.test(i));
    }
  }
  // The wall's cells near the robot are measured obstacles; the distance bound is below the
  // paper's centre distance plus the voxel error, and never negative.
  ASSERT_TRUE(result.distance.min_distance_bound.has_value());
  EXPECT_GE(*result.distance.min_distance_bound, 0.0);
  EXPECT_LE(*result.distance.min_distance_bound, *result.distance.min_distance + 1e-9);
  EXPECT_GT(result.fusion.measured_voxels, 0u);
  EXPECT_GT(result.timings.total, 0.0);
  EXPECT_GE(result.timings.total, result.timings.reachability);
}

TEST(Pipeline, SetsKeptAcrossFramesFuseAsSetsWithinEachFramesReachableSet) {
  // One camera frame, then joint states every 10 ms with the arm moving: the fused O(t), M(t) and
  // F(t) of every frame equal fusing that sensor's sets classified within that frame's C(t) alone.
  Pipeline pipeline(camera_config());
  const auto n = static_cast<Eigen::Index>(pipeline.robot().joint_names().size());
  const sensor::Sensor& camera = pipeline.config().sensors[0];
  // A wall at 3.5 m with a box-shaped bump nearer the camera (an occluding obstacle).
  sensor::RangeImage image = flat_image(camera.model, 3.5f);
  for (int v = 40; v < 80; ++v)
    for (int u = 60; u < 100; ++u) image.value[static_cast<std::size_t>(v) * image.width + u] = 2.4f;
  pipeline.set_sensor_frame(0, 0.0, image, Eigen::VectorXd::Zero(n));
  int reused = 0;
  for (int k = 0; k < 12; ++k) {
    Eigen::VectorXd q = Eigen::VectorXd::Constant(n, 0.1 * std::sin(0.3 * k));
    const FrameResult r = pipeline.update(0.01 * k, q, Eigen::VectorXd::Zero(n));
    reused += !r.reach_swept;
    classify::Config config;
    config.free_space = pipeline.config().free_space;
    const VoxelMask reachable = r.reachable.bytes();
    config.restrict_to = reachable;
    const classify::SensorSets own = classify::compute_sensor_sets(
        pipeline.lattice(), camera, r.sensors[0].T_base_sensor, *r.sensors[0].rays, config);
    const fuse::FusionResult expected =
        fuse::fuse(pipeline.lattice(), reachable, {fuse::SensorSetsView{"cam", &own.P, &own.O, &own.F, false}});
    EXPECT_EQ(r.fusion.obstacle.bytes(), expected.obstacle) << "frame " << k;
    EXPECT_EQ(r.fusion.measured.bytes(), expected.measured) << "frame " << k;
    EXPECT_EQ(r.fusion.free.bytes(), expected.free) << "frame " << k;
    EXPECT_GT(r.fusion.obstacle_voxels, 0u);
    EXPECT_GT(r.fusion.free_voxels, 0u);
  }
  EXPECT_GT(reused, 5);
  // The camera goes stale (timeout 0.2 s) with the arm still: its sets leave the fusion at once.
  const Eigen::VectorXd q_last = Eigen::VectorXd::Constant(n, 0.1 * std::sin(0.3 * 11));
  const FrameResult stale = pipeline.update(0.5, q_last, Eigen::VectorXd::Zero(n));
  EXPECT_FALSE(stale.reach_swept);
  ASSERT_EQ(stale.fusion.stale_sensors, std::vector<std::string>{"cam"});
  EXPECT_EQ(stale.fusion.obstacle_voxels, 0u);
  EXPECT_EQ(stale.fusion.free_voxels, 0u);
}

//! The distance's obstacle index is kept while O(t) stays the same set: every frame's distances equal those
//! from an index built from that frame's O(t), whether the index was reused (robot still or moving within
//! unchanged obstacles) or built anew (a new camera frame moves the obstacle).
TEST(Pipeline, KeptObstacleIndexGivesTheDistancesOfAFreshOne) {
  Pipeline pipeline(camera_config());
  const auto n = static_cast<Eigen::Index>(pipeline.robot().joint_names().size());
  const sensor::Sensor& camera = pipeline.config().sensors[0];
  auto bump_image = [&](int u0) {
    sensor::RangeImage image = flat_image(camera.model, 3.5f);
    for (int v = 40; v < 80; ++v)
      for (int u = u0; u < u0 + 40; ++u) image.value[static_cast<std::size_t>(v) * image.width + u] = 2.4f;
    return image;
  };
  pipeline.set_sensor_frame(0, 0.0, bump_image(60), Eigen::VectorXd::Zero(n));
  int reused = 0, rebuilt = 0;
  for (int k = 0; k < 10; ++k) {
    if (k == 6) pipeline.set_sensor_frame(0, 0.06, bump_image(20), Eigen::VectorXd::Zero(n));
    const Eigen::VectorXd q = Eigen::VectorXd::Constant(n, k < 3 ? 0.0 : 0.002 * k);
    const FrameResult r = pipeline.update(0.01 * k, q, Eigen::VectorXd::Zero(n));
    ASSERT_GT(r.fusion.obstacle_voxels, 0u);
    (r.obstacles_reused ? reused : rebuilt) += 1;
    if (k == 6) {
      EXPECT_FALSE(r.obstacles_reused);  // the obstacle moved
    }
    dist::RobotGeometry geometry;
    geometry.sample_points_base =
        pipeline.robot().sample_points_base(r.robot_state, pipeline.config().sample_spacing, &geometry.link_of_point);
    geometry.link_meshes_base = pipeline.robot().collision_meshes_base(r.robot_state);
    geometry.link_names = pipeline.robot().link_names();
    const dist::DistanceResult fresh =
        dist::min_distance(geometry, dist::ObstacleIndex(pipeline.lattice(), r.fusion.obstacle.bytes()));
    EXPECT_EQ(r.distance.min_distance, fresh.min_distance) << "frame " << k;
    EXPECT_EQ(r.distance.min_distance_bound, fresh.min_distance_bound) << "frame " << k;
    EXPECT_EQ(r.distance.boundary_voxels, fresh.boundary_voxels) << "frame " << k;
    EXPECT_EQ(r.distance.link, fresh.link) << "frame " << k;
  }
  EXPECT_GE(reused, 2);
  EXPECT_GE(rebuilt, 2);  // the first frame and the new camera frame
}

TEST(Pipeline, StaleSensorContributesNothing) {
  Pipeline pipeline(camera_config());
  const Eigen::VectorXd q = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(pipeline.robot().joint_names().size()));
  pipeline.set_sensor_frame(0, 0.0, flat_image(pipeline.config().sensors[0].model, 3.5f), q);
  const FrameResult result = pipeline.update(1.0, q, Eigen::VectorXd::Zero(q.size()));  // 1 s > timeout 0.2 s
  ASSERT_EQ(result.fusion.stale_sensors.size(), 1u);
  EXPECT_EQ(result.fusion.stale_sensors[0], "cam");
  EXPECT_EQ(result.fusion.obstacle_voxels, 0u);
  EXPECT_EQ(result.fusion.free_voxels, 0u);
  EXPECT_FALSE(result.distance.min_distance.has_value());
}

TEST(Pipeline, RejectsBadInputNamingIt) {
  PipelineConfig config = camera_config();
  config.sensors[0].frame = "no_such_link";
  EXPECT_THROW({ Pipeline p(config); }, std::invalid_argument);
  Pipeline pipeline(camera_config());
  const Eigen::VectorXd q = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(pipeline.robot().joint_names().size()));
  sensor::RangeImage small{10, 10, std::vector<float>(100, 1.0f)};
  try {
    pipeline.set_sensor_frame(0, 0.0, small, q);
    FAIL() << "a wrong image size must throw";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("cam"), std::string::npos) << e.what();
  }
  Eigen::VectorXd nan_q = q;
  nan_q[2] = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(pipeline.set_sensor_frame(0, 0.0, flat_image(pipeline.config().sensors[0].model, 3.5f), nan_q),
               std::invalid_argument);
}

}  // namespace
}  // namespace closerange

namespace closerange {
namespace {

TEST(Pipeline, ParallelSensorsGiveTheSameFrame) {
  PipelineConfig config = camera_config();
  sensor::Sensor second = config.sensors[0];
  second.name = "cam2";
  second.T_frame_sensor.translation() = Vec3(-2.0, 0.5, 1.2);
  config.sensors.push_back(second);
  PipelineConfig parallel_config = config;
  parallel_config.threads = 2;
  Pipeline serial(config), parallel(parallel_config);
  const Eigen::VectorXd q = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(serial.robot().joint_names().size()));
  for (Pipeline* p : {&serial, &parallel}) {
    p->set_sensor_frame(0, 0.0, flat_image(config.sensors[0].model, 3.5f), q);
    p->set_sensor_frame(1, 0.0, flat_image(config.sensors[1].model, 2.5f), q);
  }
  const FrameResult a = serial.update(0.0, q, Eigen::VectorXd::Zero(q.size()));
  const FrameResult b = parallel.update(0.0, q, Eigen::VectorXd::Zero(q.size()));
  EXPECT_EQ(a.fusion.obstacle, b.fusion.obstacle);
  EXPECT_EQ(a.fusion.free, b.fusion.free);
  EXPECT_EQ(a.fusion.measured, b.fusion.measured);
  EXPECT_EQ(a.distance.min_distance, b.distance.min_distance);
}

TEST(Pipeline, NewIntrinsicsBetweenFramesClassifyAsAFreshPipelineWithThem) {
  // A CameraInfo with another focal length and centre arrives after the frame was used: the next
  // update classifies the kept frame with the new intrinsics, as a pipeline built with them does.
  Pipeline changed(camera_config());
  auto camera = std::get<sensor::DepthCamera>(changed.config().sensors[0].model);
  camera.fx *= 1.3;
  camera.fy *= 1.3;
  camera.cx += 7.0;
  PipelineConfig with_new = camera_config();
  std::get<sensor::DepthCamera>(with_new.sensors[0].model) = camera;
  Pipeline fresh(with_new);
  const auto n = static_cast<Eigen::Index>(changed.robot().joint_names().size());
  const Eigen::VectorXd q = Eigen::VectorXd::Zero(n);
  sensor::RangeImage image = flat_image(changed.config().sensors[0].model, 3.5f);
  for (int v = 30; v < 90; ++v)
    for (int u = 20; u < 70; ++u) image.value[static_cast<std::size_t>(v) * image.width + u] = 2.2f;
  changed.set_sensor_frame(0, 0.0, image, q);
  fresh.set_sensor_frame(0, 0.0, image, q);
  const FrameResult before = changed.update(0.0, q, Eigen::VectorXd::Zero(n));
  changed.set_camera_model(0, camera);
  const FrameResult after = changed.update(0.01, q, Eigen::VectorXd::Zero(n));
  const FrameResult expected = fresh.update(0.01, q, Eigen::VectorXd::Zero(n));
  EXPECT_FALSE(after.reach_swept);  // the same sweep: only the sensor's part was redone
  EXPECT_EQ(after.fusion.obstacle, expected.fusion.obstacle);
  EXPECT_EQ(after.fusion.free, expected.fusion.free);
  EXPECT_EQ(after.fusion.measured, expected.fusion.measured);
  EXPECT_NE(after.fusion.obstacle, before.fusion.obstacle);  // the intrinsics did matter
}

}  // namespace
}  // namespace closerange

namespace closerange {
namespace {

//! The reference of min_distance_unseen_bound: dist::min_distance to the whole mask C(t) \ F(t) of frame `r`.
std::optional<double> whole_set_unseen_bound(const Pipeline& pipeline, const FrameResult& r) {
  VoxelMask unseen(r.reachable.size(), 0);
  for (std::size_t c = 0; c < unseen.size(); ++c) unseen[c] = r.reachable.test(c) && !r.fusion.free.test(c);
  dist::RobotGeometry geometry;
  geometry.sample_points_base =
      pipeline.robot().sample_points_base(r.robot_state, pipeline.config().sample_spacing, &geometry.link_of_point);
  geometry.link_meshes_base = pipeline.robot().collision_meshes_base(r.robot_state);
  geometry.link_names = pipeline.robot().link_names();
  return dist::min_distance(geometry, dist::ObstacleIndex(pipeline.lattice(), unseen)).min_distance_bound;
}

//! The camera_config camera moved to the front of the platform, looking along +x away from the robot.
PipelineConfig front_camera_config(const Isometry3& T_moved = Isometry3::Identity()) {
  PipelineConfig config = camera_config();
  Isometry3 T = config.sensors[0].T_frame_sensor;
  T.translation() = Vec3(0.7, 0.0, 1.0);
  config.sensors[0].T_frame_sensor = T_moved * T;
  config.sensors[0].timeout = 1.0;
  return config;
}

sensor::RangeImage wall_with_bump(const sensor::SensorModel& model) {
  sensor::RangeImage image = flat_image(model, 1.5f);
  for (int v = 40; v < 80; ++v)
    for (int u = 60; u < 100; ++u) image.value[static_cast<std::size_t>(v) * image.width + u] = 1.0f;
  return image;
}

TEST(Pipeline, FrameMovedByOdometryEqualsTheSensorMountedWhereItIsNow) {
  // SPEC §1.10: the frame captured in B(t_i), placed in B(t) by T_B(t)←B(t_i), gives the sets of a
  // camera mounted at T_B(t)←B(t_i)·mount that took the same image; kept sets are reused only for
  // the transform they were classified with.
  Pipeline moving(front_camera_config());
  const auto n = static_cast<Eigen::Index>(moving.robot().joint_names().size());
  const Eigen::VectorXd q = Eigen::VectorXd::Zero(n);
  const sensor::RangeImage image = wall_with_bump(moving.config().sensors[0].model);
  moving.set_sensor_frame(0, 0.0, image, q);
  std::vector<Isometry3> transforms(4, Isometry3::Identity());
  transforms[1] = Eigen::Translation3d(-0.12, 0.05, 0.0) * Eigen::AngleAxisd(0.1, Vec3::UnitZ());
  transforms[2] = transforms[1];
  transforms[3] = Eigen::Translation3d(-0.3, -0.1, 0.0) * Eigen::AngleAxisd(-0.25, Vec3::UnitZ());
  for (std::size_t k = 0; k < transforms.size(); ++k) {
    FrameMotion motion;
    motion.sensors = {SensorMotion{transforms[k], 0.0}};
    const double stamp = 0.01 * static_cast<double>(k + 1);
    const FrameResult got = moving.update(stamp, q, Eigen::VectorXd::Zero(n), motion);
    Pipeline reference(front_camera_config(transforms[k]));
    reference.set_sensor_frame(0, 0.0, image, q);
    const FrameResult want = reference.update(stamp, q, Eigen::VectorXd::Zero(n));
    EXPECT_EQ(got.fusion.obstacle, want.fusion.obstacle) << "transform " << k;
    EXPECT_EQ(got.fusion.measured, want.fusion.measured) << "transform " << k;
    EXPECT_EQ(got.fusion.free, want.fusion.free) << "transform " << k;
    EXPECT_GT(got.fusion.measured_voxels, 0u);
    EXPECT_TRUE(got.sensors[0].T_base_sensor.isApprox(want.sensors[0].T_base_sensor, 1e-12));
    ASSERT_TRUE(got.distance.min_distance_bound && want.distance.min_distance_bound);
    EXPECT_NEAR(*got.distance.min_distance_bound, *want.distance.min_distance_bound, 1e-12);
    // with odometry: m = human_speed · a (no platform term), the unseen bound ≤ the bound
    EXPECT_NEAR(got.age_margin, 1.6 * stamp, 1e-12);
    EXPECT_NEAR(*got.min_distance_now, std::max(0.0, *got.distance.min_distance_bound - 1.6 * stamp), 1e-12);
    ASSERT_TRUE(got.min_distance_unseen_bound);
    EXPECT_LE(*got.min_distance_unseen_bound, *got.distance.min_distance_bound);
  }
}

TEST(Pipeline, DataAgeMarginsAndJointStateAge) {
  Pipeline pipeline(front_camera_config());
  const auto n = static_cast<Eigen::Index>(pipeline.robot().joint_names().size());
  const Eigen::VectorXd q = Eigen::VectorXd::Zero(n);
  pipeline.set_sensor_frame(0, 0.0, wall_with_bump(pipeline.config().sensors[0].model), q);
  // Without odometry, with a platform: (human_speed + hypot(vx, vy) + ψ̇·ρ) · a, ρ = hypot(2.5, 2.5).
  const FrameResult r = pipeline.update(0.05, q, Eigen::VectorXd::Zero(n));
  const double margin = (1.6 + std::hypot(1.0, 1.0) + 1.5 * std::hypot(2.5, 2.5)) * 0.05;
  EXPECT_NEAR(r.age_margin, margin, 1e-12);
  ASSERT_TRUE(r.sensors[0].age);
  EXPECT_NEAR(*r.sensors[0].age, 0.05, 1e-12);
  ASSERT_TRUE(r.distance.min_distance_bound && r.min_distance_now);
  EXPECT_NEAR(*r.min_distance_now, std::max(0.0, *r.distance.min_distance_bound - margin), 1e-12);
  EXPECT_FALSE(r.joint_state_stale);
  // A joint state older than the timeout stops the robot, whatever the distance.
  FrameMotion old;
  old.joint_state_age = 0.11;
  const FrameResult stale = pipeline.update(0.06, q, Eigen::VectorXd::Zero(n), old);
  EXPECT_TRUE(stale.joint_state_stale);
  EXPECT_EQ(stale.separation.speed_factor, 0.0);
  // Bad motion input names what is wrong.
  FrameMotion two;
  two.sensors.resize(2);
  EXPECT_THROW(pipeline.update(0.07, q, Eigen::VectorXd::Zero(n), two), std::invalid_argument);
  FrameMotion negative;
  negative.sensors = {SensorMotion{Isometry3::Identity(), -1.0}};
  EXPECT_THROW(pipeline.update(0.07, q, Eigen::VectorXd::Zero(n), negative), std::invalid_argument);
  FrameMotion nan_age;
  nan_age.joint_state_age = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(pipeline.update(0.07, q, Eigen::VectorXd::Zero(n), nan_age), std::invalid_argument);
}

}  // namespace
}  // namespace closerange

namespace closerange {
namespace {

TEST(Pipeline, UnseenBoundIsTheBoundToReachableMinusFree) {
  // min_distance_unseen_bound = the guaranteed bound to C(t) \ F(t), against dist::min_distance on
  // that mask: with the robot outside the box (no sample point in an unseen cell: the full index)
  // and inside it (a sample point in an unknown cell: exactly 0).
  for (const bool robot_in_box : {false, true}) {
    PipelineConfig config = front_camera_config();
    if (!robot_in_box) config.bounds = Box{Vec3(1.2, -1.0, 0.0), Vec3(2.5, 1.0, 2.2)};
    Pipeline pipeline(config);
    const auto n = static_cast<Eigen::Index>(pipeline.robot().joint_names().size());
    const Eigen::VectorXd q = Eigen::VectorXd::Zero(n);
    pipeline.set_sensor_frame(0, 0.0, wall_with_bump(pipeline.config().sensors[0].model), q);
    const FrameResult r = pipeline.update(0.0, q, Eigen::VectorXd::Zero(n));
    const auto want = whole_set_unseen_bound(pipeline, r);
    ASSERT_TRUE(want.has_value()) << "robot in box " << robot_in_box;
    ASSERT_TRUE(r.min_distance_unseen_bound.has_value());
    EXPECT_NEAR(*r.min_distance_unseen_bound, *want, 1e-12) << "robot in box " << robot_in_box;
    if (robot_in_box) {
      EXPECT_EQ(*r.min_distance_unseen_bound, 0.0);
    } else {
      EXPECT_GT(*r.min_distance_unseen_bound, 0.3);
    }
    ASSERT_TRUE(r.distance.min_distance_bound.has_value());
    EXPECT_LE(*r.min_distance_unseen_bound, *r.distance.min_distance_bound);
  }
}

//! The unseen bound is searched near the robot first (Pipeline::kUnseenNear around its bounding box),
//! then everywhere: equal, bit for bit, to the bound over the whole C(t) \ F(t), with the box's front
//! face moved from near the platform to far from it (near hits, the fallback, and 0).
TEST(Pipeline, UnseenBoundNearTheRobotFirstEqualsTheWholeSetsBound) {
  int near = 0, far = 0;
  for (const double x0 : {0.55, 0.62, 0.7, 0.78, 0.9, 1.2}) {
    PipelineConfig config = front_camera_config();
    config.bounds = Box{Vec3(x0, -1.0, 0.0), Vec3(2.5, 1.0, 2.2)};
    Pipeline pipeline(config);
    const auto n = static_cast<Eigen::Index>(pipeline.robot().joint_names().size());
    const Eigen::VectorXd q = Eigen::VectorXd::Zero(n);
    pipeline.set_sensor_frame(0, 0.0, wall_with_bump(pipeline.config().sensors[0].model), q);
    const FrameResult r = pipeline.update(0.0, q, Eigen::VectorXd::Zero(n));
    const auto want = whole_set_unseen_bound(pipeline, r);
    ASSERT_TRUE(want.has_value()) << x0;
    ASSERT_TRUE(r.min_distance_unseen_bound.has_value()) << x0;
    EXPECT_EQ(*r.min_distance_unseen_bound, *want) << x0;
    if (*want > 0.0) {
      (*want <= Pipeline::kUnseenNear ? near : far) += 1;
    }
  }
  EXPECT_GE(near, 1);
  EXPECT_GE(far, 1);
}

TEST(Pipeline, RejectsBeamsThatWrapOntoEachOther) {
  // A full turn of columns is fine (360 of 1°: they span 359°); one more wraps onto the first and is rejected,
  // for a lidar and a laser scanner alike, with the sensor's name.
  constexpr double kDeg = std::numbers::pi / 180.0;
  for (const bool lidar : {true, false}) {
    for (const int count : {360, 361}) {
      PipelineConfig config = camera_config();
      test::add_laser_and_lidar(config);
      sensor::Sensor& s = config.sensors[lidar ? 2 : 1];
      if (lidar)
        std::get<sensor::Lidar>(s.model).azimuth_increment = kDeg,
        std::get<sensor::Lidar>(s.model).azimuth_count = count;
      else
        std::get<sensor::LaserScanner>(s.model).angle_increment = kDeg,
        std::get<sensor::LaserScanner>(s.model).count = count;
      if (count == 360) {
        EXPECT_NO_THROW({ Pipeline p(config); });
        continue;
      }
      try {
        Pipeline p(config);
        FAIL() << "beams over a full turn must throw";
      } catch (const std::invalid_argument& e) {
        EXPECT_NE(std::string(e.what()).find("sensors[" + s.name + "].angle"), std::string::npos) << e.what();
      }
    }
  }
}

}  // namespace
}  // namespace closerange
