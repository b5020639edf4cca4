// PipelineConfig::all_sensor_sets and sensors_in_reach: the pipeline's own per-sensor sets within C(t),
// for sensor placement evaluation (SPEC §3.3), against classifying each frame again.
#include <gtest/gtest.h>
#include <closerange/coverage.hpp>
#include <closerange/pipeline.hpp>
#include <closerange/render/render.hpp>
#include "pipeline/camera_config.hpp"

#include <cmath>
#include <numbers>
#include <span>
#include <stdexcept>
#include <vector>

namespace closerange {
namespace {

using test::camera_config;

//! coverage::account's one pass against counting sensors_in_reach's rows cell by cell, with made-up distances
//! (0 to 0.96 m): counts, weighted sums (pairwise_sum of each class's weights in cell order), per sensor, and
//! the unknown cells with those within 0.3 m, and their distances.
void expect_account_counts_the_rows(const FrameResult& r, const SensorsInReach& in) {
  std::vector<double> d(in.cells), all, observed, two_plus, hidden;
  std::vector<std::vector<double>> seen_w(in.present.size()), alone_w(in.present.size());
  std::vector<int64_t> cells, unknown, near;
  std::vector<double> unknown_d, near_d;
  r.reachable.for_each([&](std::size_t k) { cells.push_back(static_cast<int64_t>(k)); });
  for (std::size_t c = 0; c < in.cells; ++c) d[c] = 0.01 * static_cast<double>((c * 37) % 97);
  for (std::size_t c = 0; c < in.cells; ++c) {
    const double w = 1.0 / (1.0 + d[c] / 0.5);
    int by = 0;
    for (std::size_t row = 0; row * in.cells < in.observed.size(); ++row) by += in.observed[row * in.cells + c];
    all.push_back(w);
    if (by > 0) observed.push_back(w);
    if (by > 1) two_plus.push_back(w);
    if (by == 0 && in.robot[c]) hidden.push_back(w);
    if (by == 0) {
      unknown.push_back(cells[c]);
      unknown_d.push_back(d[c]);
    }
    if (by == 0 && d[c] <= 0.3) {
      near.push_back(cells[c]);
      near_d.push_back(d[c]);
    }
    std::size_t row = 0;
    for (std::size_t i = 0; i < in.present.size(); ++i) {
      if (!in.present[i]) continue;
      if (in.observed[row * in.cells + c]) seen_w[i].push_back(w);
      if (in.observed[row * in.cells + c] && by == 1) alone_w[i].push_back(w);
      ++row;
    }
  }
  const coverage::FrameAccount a = coverage::account(r, d, 0.5, 0.3);
  EXPECT_EQ(a.reachable, static_cast<int64_t>(in.cells));
  EXPECT_EQ(a.observed, static_cast<int64_t>(observed.size()));
  EXPECT_EQ(a.observed_2plus, static_cast<int64_t>(two_plus.size()));
  EXPECT_EQ(a.robot_hidden, static_cast<int64_t>(hidden.size()));
  EXPECT_EQ(a.w_reachable, coverage::pairwise_sum(all));
  EXPECT_EQ(a.w_observed, coverage::pairwise_sum(observed));
  EXPECT_EQ(a.w_observed_2plus, coverage::pairwise_sum(two_plus));
  EXPECT_EQ(a.w_robot_hidden, coverage::pairwise_sum(hidden));
  EXPECT_EQ(a.present, in.present);
  for (std::size_t i = 0; i < in.present.size(); ++i) {
    EXPECT_EQ(a.sensor_observed[i], static_cast<int64_t>(seen_w[i].size()));
    EXPECT_EQ(a.sensor_unique[i], static_cast<int64_t>(alone_w[i].size()));
    EXPECT_EQ(a.sensor_w_observed[i], coverage::pairwise_sum(seen_w[i]));
    EXPECT_EQ(a.sensor_w_unique[i], coverage::pairwise_sum(alone_w[i]));
  }
  EXPECT_EQ(a.unknown, unknown);
  EXPECT_EQ(a.near_unknown, near);
  EXPECT_EQ(a.unknown_d, unknown_d);
  EXPECT_EQ(a.near_unknown_d, near_d);
  EXPECT_THROW(coverage::account(r, std::vector<double>(in.cells + 1), 0.5, 0.3), std::invalid_argument);
}

TEST(PipelineCoverage, PairwiseSumIsNumpysOrder) {
  // Below 8 values a running sum; up to 128 eight running sums; above, the halves (cut at a multiple of 8) apart.
  // 1e16 + 1 + ... shows the order: each 1 added to 1e16 alone is lost, added to the other ones first it is not.
  std::vector<double> a(16, 1.0);
  a[0] = 1e16;
  double eight[8] = {};
  for (std::size_t i = 0; i < a.size(); ++i) eight[i % 8] += a[i];
  EXPECT_EQ(coverage::pairwise_sum(a),
            ((eight[0] + eight[1]) + (eight[2] + eight[3])) + ((eight[4] + eight[5]) + (eight[6] + eight[7])));
  EXPECT_EQ(coverage::pairwise_sum(std::span<const double>(a).first(7)), 1e16);  // a running sum: each 1 is lost
  std::vector<double> b(200, 1.0);
  b[0] = 1e16;  // 200 values: halves of 96 and 104, the second (ones alone) summed exactly
  EXPECT_EQ(coverage::pairwise_sum(b), coverage::pairwise_sum(std::span<const double>(b).first(96)) + 104.0);
  EXPECT_EQ(coverage::pairwise_sum(std::vector<double>{}), 0.0);
}

TEST(PipelineCoverage, SensorsInReachAreEachFramesOwnClassificationWithinReach) {
  // The camera's frame (a wall at 3.5 m; the robot in front of it hides part of it), then the arm moving:
  // every frame's per-sensor cells of C(t) equal classifying the frame again within that frame's C(t),
  // and the fusion equals that of a pipeline without the option.
  PipelineConfig config = camera_config();
  Pipeline plain(config);
  config.all_sensor_sets = true;
  Pipeline pipeline(config);
  const auto n = static_cast<Eigen::Index>(pipeline.robot().joint_names().size());
  const sensor::Sensor& camera = pipeline.config().sensors[0];
  // The robot at q = 0 as the camera sees it, the wall behind it.
  const robot::RobotState state = pipeline.robot().state(Eigen::VectorXd::Zero(n));
  const Isometry3 T_sensor_base = camera.T_frame_sensor.inverse();
  std::vector<TriangleMesh> meshes;
  for (const TriangleMesh& mesh : pipeline.robot().collision_meshes_base(state))
    meshes.push_back(transformed(mesh, T_sensor_base));
  sensor::RangeImage image = render::render(camera.model, meshes).range;
  for (float& v : image.value)
    if (!std::isfinite(v)) v = 3.5f;
  pipeline.set_sensor_frame(0, 0.0, image, Eigen::VectorXd::Zero(n));
  plain.set_sensor_frame(0, 0.0, image, Eigen::VectorXd::Zero(n));
  std::size_t robot_cells = 0, observed_cells = 0;
  for (int k = 0; k < 8; ++k) {
    const Eigen::VectorXd q = Eigen::VectorXd::Constant(n, 0.1 * std::sin(0.3 * k));
    const FrameResult r = pipeline.update(0.01 * k, q, Eigen::VectorXd::Zero(n));
    const FrameResult p = plain.update(0.01 * k, q, Eigen::VectorXd::Zero(n));
    EXPECT_EQ(r.fusion.obstacle, p.fusion.obstacle);
    EXPECT_EQ(r.fusion.free, p.fusion.free);
    EXPECT_EQ(r.fusion.measured, p.fusion.measured);
    ASSERT_EQ(p.sensors[0].sets, nullptr);
    EXPECT_EQ(sensors_in_reach(p).present, std::vector<uint8_t>{0});

    classify::Config again;
    again.free_space = pipeline.config().free_space;
    const VoxelMask reachable = r.reachable.bytes();
    again.restrict_to = reachable;
    const classify::SensorSets own = classify::compute_sensor_sets(
        pipeline.lattice(), camera, r.sensors[0].T_base_sensor, *r.sensors[0].rays, again);
    const SensorsInReach in = sensors_in_reach(r);
    ASSERT_EQ(in.present, std::vector<uint8_t>{1});
    ASSERT_EQ(in.cells, r.fusion.reachable_voxels);
    ASSERT_EQ(in.observed.size(), in.cells);
    ASSERT_EQ(in.robot.size(), in.cells);
    std::size_t c = 0;
    for (std::size_t cell = 0; cell < r.reachable.size(); ++cell) {
      if (!r.reachable.test(cell)) continue;
      ASSERT_EQ(in.observed[c], (own.P[cell] || own.O[cell] || own.F[cell]) ? 1 : 0) << "frame " << k;
      ASSERT_EQ(in.robot[c], own.R[cell] ? 1 : 0) << "frame " << k;
      observed_cells += in.observed[c];
      robot_cells += in.robot[c];
      ++c;
    }
    EXPECT_EQ(c, in.cells);
    expect_account_counts_the_rows(r, in);
  }
  EXPECT_GT(observed_cells, 0u);
  EXPECT_GT(robot_cells, 0u);
  // Stale (timeout 0.2 s): the sensor is absent.
  const FrameResult stale = pipeline.update(0.5, Eigen::VectorXd::Zero(n), Eigen::VectorXd::Zero(n));
  EXPECT_EQ(sensors_in_reach(stale).present, std::vector<uint8_t>{0});
  EXPECT_TRUE(sensors_in_reach(stale).observed.empty());
}

TEST(PipelineCoverage, WithoutOctreeAndDistanceTheSetsAreTheSame) {
  // octree_and_distance off (what `closerange coverage` runs): the frames' C(t), fused sets, per-sensor sets and
  // margins equal the whole pipeline's, with the arm moving; no octree, no distance, speed factor 0.
  PipelineConfig config = camera_config();
  config.all_sensor_sets = true;
  Pipeline whole(config);
  config.octree_and_distance = false;
  Pipeline sets_only(config);
  const auto n = static_cast<Eigen::Index>(whole.robot().joint_names().size());
  const sensor::Sensor& camera = whole.config().sensors[0];
  const robot::RobotState state = whole.robot().state(Eigen::VectorXd::Zero(n));
  std::vector<TriangleMesh> meshes;
  for (const TriangleMesh& mesh : whole.robot().collision_meshes_base(state))
    meshes.push_back(transformed(mesh, camera.T_frame_sensor.inverse()));
  sensor::RangeImage image = render::render(camera.model, meshes).range;
  for (float& v : image.value)
    if (!std::isfinite(v)) v = 3.5f;
  whole.set_sensor_frame(0, 0.0, image, Eigen::VectorXd::Zero(n));
  sets_only.set_sensor_frame(0, 0.0, image, Eigen::VectorXd::Zero(n));
  for (int k = 0; k < 6; ++k) {
    const Eigen::VectorXd q = Eigen::VectorXd::Constant(n, 0.1 * std::sin(0.3 * k));
    const FrameResult w = whole.update(0.01 * k, q, Eigen::VectorXd::Zero(n));
    const FrameResult s = sets_only.update(0.01 * k, q, Eigen::VectorXd::Zero(n));
    EXPECT_EQ(s.reachable, w.reachable);
    EXPECT_EQ(s.fusion.obstacle, w.fusion.obstacle);
    EXPECT_EQ(s.fusion.free, w.fusion.free);
    EXPECT_EQ(s.fusion.measured, w.fusion.measured);
    ASSERT_EQ(s.sensors.size(), w.sensors.size());
    EXPECT_EQ(s.sensors[0].margin, w.sensors[0].margin);
    EXPECT_EQ(s.age_margin, w.age_margin);
    const SensorsInReach a = sensors_in_reach(s), b = sensors_in_reach(w);
    EXPECT_EQ(a.present, b.present);
    EXPECT_EQ(a.observed, b.observed);
    EXPECT_EQ(a.robot, b.robot);
    EXPECT_NE(w.octree, nullptr);
    EXPECT_EQ(s.octree, nullptr);
    EXPECT_FALSE(s.distance.min_distance_bound.has_value());
    EXPECT_FALSE(s.min_distance_now.has_value());
    EXPECT_EQ(s.separation.speed_factor, 0.0);
    EXPECT_EQ(s.timings.octree, 0.0);
    EXPECT_EQ(s.timings.distance, 0.0);
  }
}

//! The slots reuse a retired frame's sets only once nobody else holds them: sets a caller keeps (its FrameResults)
//! stay as they were while new frames come, and every frame's sets are its own classification, whether the
//! caller keeps the results or drops them (then the storage is recycled).
TEST(PipelineCoverage, RecycledSetsLeaveKeptResultsAlone) {
  for (bool keep : {true, false}) {
    SCOPED_TRACE(keep ? "results kept" : "results dropped");
    PipelineConfig config = camera_config();
    config.all_sensor_sets = true;
    Pipeline pipeline(config);
    const auto n = static_cast<Eigen::Index>(pipeline.robot().joint_names().size());
    const sensor::Sensor& camera = pipeline.config().sensors[0];
    const robot::RobotState state = pipeline.robot().state(Eigen::VectorXd::Zero(n));
    const Isometry3 T_sensor_base = camera.T_frame_sensor.inverse();
    std::vector<TriangleMesh> meshes;
    for (const TriangleMesh& mesh : pipeline.robot().collision_meshes_base(state))
      meshes.push_back(transformed(mesh, T_sensor_base));
    const sensor::RangeImage robot_image = render::render(camera.model, meshes).range;
    std::vector<FrameResult> kept;
    std::vector<classify::SensorSets> copies;
    for (int k = 0; k < 8; ++k) {
      // A new frame every update (the wall nearer each time), the arm moving.
      sensor::RangeImage image = robot_image;
      for (float& v : image.value)
        if (!std::isfinite(v)) v = static_cast<float>(3.5 - 0.2 * k);
      pipeline.set_sensor_frame(0, 0.01 * k, image, Eigen::VectorXd::Zero(n));
      const Eigen::VectorXd q = Eigen::VectorXd::Constant(n, 0.1 * std::sin(0.3 * k));
      FrameResult r = pipeline.update(0.01 * k, q, Eigen::VectorXd::Zero(n));
      ASSERT_NE(r.sensors[0].sets, nullptr);
      classify::Config again;
      again.free_space = pipeline.config().free_space;
      const VoxelMask reachable = r.reachable.bytes();
      again.restrict_to = reachable;
      const classify::SensorSets own = classify::compute_sensor_sets(
          pipeline.lattice(), camera, r.sensors[0].T_base_sensor, *r.sensors[0].rays, again);
      const classify::SensorSets& sets = *r.sensors[0].sets;
      for (std::size_t cell = 0; cell < r.reachable.size(); ++cell) {
        if (!r.reachable.test(cell)) continue;
        ASSERT_EQ(sets.O[cell] != 0, own.O[cell] != 0) << "frame " << k << " cell " << cell;
        ASSERT_EQ(sets.F[cell] != 0, own.F[cell] != 0) << "frame " << k << " cell " << cell;
        ASSERT_EQ(sets.P[cell] != 0, own.P[cell] != 0) << "frame " << k << " cell " << cell;
      }
      if (keep) {
        copies.push_back(sets);
        kept.push_back(std::move(r));
      }
    }
    for (std::size_t k = 0; k < kept.size(); ++k) {
      const classify::SensorSets& now = *kept[k].sensors[0].sets;
      EXPECT_TRUE(now.P == copies[k].P && now.O == copies[k].O && now.F == copies[k].F) << "kept frame " << k;
    }
  }
}

}  // namespace
}  // namespace closerange
