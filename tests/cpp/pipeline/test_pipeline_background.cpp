// The next sweep of C(t) on a thread of its own (PipelineConfig::background_sweep): the frames it
// gives equal those without the thread, C(t) still holds every sampled admissible motion where it
// takes over, a Pipeline destroyed with a sweep in flight ends, and the worker hands exceptions on.
// `make test-tsan` runs the PipelineThreads tests under ThreadSanitizer.
#include "background_worker.hpp"
#include "pipeline/camera_config.hpp"
#include "reach/robot_motions.hpp"

#include <gtest/gtest.h>
#include <closerange/pipeline.hpp>

#include <chrono>
#include <cmath>
#include <numbers>
#include <stdexcept>
#include <thread>

namespace closerange {
namespace {

//! The built-in robot with its platform, one depth camera 2 m behind it looking along +x.
PipelineConfig moving_config(double resolution) {
  PipelineConfig config = test::built_in_robot();
  config.resolution = resolution;
  config.sensors.push_back(test::camera_along_x("cam", 80, 60, Vec3(-2.0, 0.0, 1.0), 0.2));
  return config;
}

//! Every arm joint swinging at its velocity limit (the bench's moving stream in miniature).
Eigen::VectorXd swinging(const robot::RobotModel& robot, double t) {
  const auto n = static_cast<Eigen::Index>(robot.joint_names().size());
  Eigen::VectorXd q(n);
  for (Eigen::Index j = 0; j < n; ++j) {
    double v = 0.0;
    for (const robot::Joint& joint : robot.joints()) {
      if (joint.name == robot.joint_names()[static_cast<std::size_t>(j)]) v = joint.max_velocity;
    }
    const double a = 0.5, w = v / a;  // peak speed a·w = the joint's limit
    q[j] = a * std::sin(w * t + static_cast<double>(j));
  }
  return q;
}

//! A wall at `depth` with a nearer box that moves with k.
sensor::RangeImage scene(const sensor::SensorModel& model, int k) {
  const auto& camera = std::get<sensor::DepthCamera>(model);
  sensor::RangeImage image{camera.width, camera.height, {}};
  image.value.assign(static_cast<std::size_t>(camera.width) * camera.height, 3.5f);
  for (int v = 20; v < 40; ++v)
    for (int u = 10 + k; u < 30 + k; ++u) image.value[static_cast<std::size_t>(v) * image.width + u] = 2.3f;
  return image;
}

TEST(PipelineThreads, BackgroundSweepGivesTheFramesOfNone) {
  // The arm at its velocity limits, joint states every 10 ms, a camera frame every 50 ms: which
  // sweep serves a frame, and so every set and distance, follows from the joint states alone.
  PipelineConfig with = moving_config(0.1), without = with;
  without.background_sweep = false;
  Pipeline a(with), b(without);
  const auto n = static_cast<Eigen::Index>(a.robot().joint_names().size());
  int taken_over = 0, swept = 0;
  for (int k = 0; k < 60; ++k) {
    const double t = 0.01 * k;
    const Eigen::VectorXd q = swinging(a.robot(), t);
    if (k % 5 == 0) {
      a.set_sensor_frame(0, t, scene(with.sensors[0].model, k / 5), q);
      b.set_sensor_frame(0, t, scene(with.sensors[0].model, k / 5), q);
    }
    const FrameResult ra = a.update(t, q, Eigen::VectorXd::Zero(n));
    const FrameResult rb = b.update(t, q, Eigen::VectorXd::Zero(n));
    ASSERT_EQ(ra.reach_swept, rb.reach_swept) << "frame " << k;
    ASSERT_EQ(ra.reach_background, rb.reach_background) << "frame " << k;
    ASSERT_EQ(ra.reach_tau, rb.reach_tau) << "frame " << k;
    ASSERT_EQ(ra.reachable, rb.reachable) << "frame " << k;
    ASSERT_EQ(ra.fusion.obstacle, rb.fusion.obstacle) << "frame " << k;
    ASSERT_EQ(ra.fusion.free, rb.fusion.free) << "frame " << k;
    ASSERT_EQ(ra.distance.min_distance_bound, rb.distance.min_distance_bound) << "frame " << k;
    ASSERT_EQ(ra.min_distance_unseen_bound, rb.min_distance_unseen_bound) << "frame " << k;
    EXPECT_FALSE(rb.reach_waited);  // without the thread nothing is waited for
    EXPECT_GE(ra.timings.reach_wait, 0.0);
    EXPECT_LE(ra.timings.reach_wait, ra.timings.reachability);
    taken_over += ra.reach_background;
    swept += ra.reach_swept && !ra.reach_background;
  }
  // τ grows 10 ms per frame at the limits, the slack is 50 ms: the next sweep takes over every few
  // frames, and only the first frame sweeps at its own joint state.
  EXPECT_GT(taken_over, 8);
  EXPECT_EQ(swept, 1);
}

TEST(Pipeline, NextSweepTakingOverMissesNoSampledMotion) {
  // Where the next sweep takes over, C(t) is it advanced by τ from the earlier joint state it was
  // swept at: it still holds every cell sampled admissible motions from the current state reach
  // (corner motions at the velocity limits included), no later than they reach it.
  PipelineConfig config = moving_config(0.1);
  config.sensors.clear();
  Pipeline pipeline(config);
  const reach::testing::MovingRobot moving(pipeline.robot(), config.robot.platform, 0.03);
  const Lattice& lattice = pipeline.lattice();
  const auto n = static_cast<Eigen::Index>(pipeline.robot().joint_names().size());
  std::mt19937 rng(9);
  int checked = 0;
  for (int k = 0; k < 40; ++k) {
    const double t = 0.01 * k;
    const Eigen::VectorXd q = swinging(pipeline.robot(), t);
    const FrameResult r = pipeline.update(t, q, Eigen::VectorXd::Zero(n));
    if (!r.reach_background) continue;
    ++checked;
    EXPECT_GT(r.reach_tau, 0.0);
    EXPECT_LE(r.reach_tau, config.reach_slack);
    const std::vector<float> min_time = r.min_time();
    for (int s = 0; s < 300; ++s) {
      const auto motion = moving.sample(q, config.horizon, rng, s % 3 == 0);
      moving.for_each_point(motion, [&](const Vec3& p) {
        const Vec3i c = lattice.cell_of(p);
        if (!lattice.contains(c)) return;
        const std::size_t i = lattice.index(c);
        ASSERT_TRUE(r.reachable.test(i)) << "frame " << k << " " << p.transpose();
        ASSERT_LE(min_time[i], motion.time + 1e-9) << "frame " << k << " " << p.transpose();
      });
    }
  }
  EXPECT_GT(checked, 5);
}

TEST(PipelineThreads, DestroyedWithASweepInFlight) {
  // At 0.05 m a sweep takes tens of ms: the pipeline goes right after the frame that started the
  // next one. The destructor waits for it (no hang, nothing leaked: ASan / TSan check the rest).
  PipelineConfig config = moving_config(0.05);
  config.sensors.clear();
  for (int run = 0; run < 3; ++run) {
    auto pipeline = std::make_unique<Pipeline>(config);
    const auto n = static_cast<Eigen::Index>(pipeline->robot().joint_names().size());
    bool started = false;
    for (int k = 0; !started && k < 20; ++k) {
      const FrameResult r = pipeline->update(0.01 * k, swinging(pipeline->robot(), 0.01 * k), Eigen::VectorXd::Zero(n));
      started = r.reach_tau >= PipelineConfig::kBackgroundTrigger * config.reach_slack;
    }
    ASSERT_TRUE(started);
    const auto t0 = std::chrono::steady_clock::now();
    pipeline.reset();
    EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), 60.0);
  }
}

TEST(PipelineThreads, WorkerHandsOnResultsAndExceptions) {
  BackgroundWorker<int> worker;
  EXPECT_FALSE(worker.busy());
  std::future<int> thrown = worker.submit([]() -> int { throw std::runtime_error("sweep failed"); });
  EXPECT_THROW(
      {
        try {
          thrown.get();
        } catch (const std::runtime_error& e) {
          EXPECT_STREQ(e.what(), "sweep failed");
          throw;
        }
      },
      std::runtime_error);
  // The worker goes on after a job threw; jobs run one at a time, in order.
  std::future<int> first = worker.submit([] {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    return 1;
  });
  std::future<int> second = worker.submit([] { return 2; });  // waits for the first to finish
  EXPECT_EQ(first.wait_for(std::chrono::seconds(0)), std::future_status::ready);
  EXPECT_EQ(second.get(), 2);
  EXPECT_EQ(first.get(), 1);
}

TEST(PipelineThreads, WorkerDestroyedWithAJobInFlightWaitsForIt) {
  std::future<int> result;
  {
    BackgroundWorker<int> worker;
    result = worker.submit([] {
      std::this_thread::sleep_for(std::chrono::milliseconds(30));
      return 7;
    });
  }
  // The job was running (it finished) or had not started (dropped: a broken promise).
  try {
    EXPECT_EQ(result.get(), 7);
  } catch (const std::future_error& e) {
    EXPECT_EQ(e.code(), std::future_errc::broken_promise);
  }
}

}  // namespace
}  // namespace closerange
