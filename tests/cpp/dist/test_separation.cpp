#include <gtest/gtest.h>
#include <closerange/dist/separation.hpp>

#include <cmath>

namespace closerange::dist {
namespace {

TEST(Separation, HandComputedProtectiveDistance) {
  SeparationConfig config;
  config.human_speed = 1.6;
  config.reaction_time = 0.1;
  config.stopping_time = 0.3;
  config.intrusion_distance = 0.2;
  config.sensor_uncertainty = 0.05;
  config.robot_uncertainty = 0.01;
  // v_r = 1 m/s, S_s = v_r · T_s = 0.3 (no deceleration given).
  // S_h = 1.6 · 0.4 = 0.64; S_r = 0.1; S_s = 0.3; C = 0.2; Z_d = 0.05; Z_r = 0.01 → S_p = 1.30, A = 0.90.
  SeparationInput in{1.5, DistanceKind::bound, 0.1, 1.0};
  SeparationResult r = separation(config, in);
  EXPECT_NEAR(r.human_term, 0.64, 1e-12);
  EXPECT_NEAR(r.reaction_term, 0.1, 1e-12);
  EXPECT_NEAR(r.stopping_term, 0.3, 1e-12);
  EXPECT_NEAR(r.protective_distance, 1.30, 1e-12);
  EXPECT_NEAR(r.minimum_distance, 0.90, 1e-12);
  EXPECT_DOUBLE_EQ(r.speed_factor, 1.0);
  EXPECT_NEAR(*r.margin, 0.2, 1e-12);
  in.distance = 1.1;  // (1.1 − 0.9) / 0.4 = 0.5
  r = separation(config, in);
  EXPECT_NEAR(r.speed_factor, 0.5, 1e-12);
  EXPECT_NEAR(r.allowed_speed, 0.5, 1e-12);
  in.distance = 0.85;
  EXPECT_DOUBLE_EQ(separation(config, in).speed_factor, 0.0);
  // Centre distance: Z_d gains (√3/2)·0.1.
  in.kind = DistanceKind::centres;
  in.distance = 1.1;
  r = separation(config, in);
  EXPECT_NEAR(r.human_uncertainty, 0.05 + std::sqrt(3.0) / 20, 1e-12);
  EXPECT_NEAR(r.speed_factor, (1.1 - 0.9 - std::sqrt(3.0) / 20) / 0.4, 1e-12);
}

TEST(Separation, StoppingDistanceModels) {
  SeparationConfig config;
  config.robot_deceleration = 2.0;
  SeparationInput in{std::nullopt, DistanceKind::bound, 0.1, 1.0};
  EXPECT_NEAR(separation(config, in).stopping_term, 0.25, 1e-12);  // 1² / (2·2)
  config.stopping_distance = 0.4;
  EXPECT_NEAR(separation(config, in).stopping_term, 0.4, 1e-12);  // measured value wins
  EXPECT_DOUBLE_EQ(separation(config, in).speed_factor, 1.0);     // no obstacle
}

TEST(Separation, StationaryRobotAndMonotoneFactor) {
  SeparationConfig config;
  config.min_speed_factor = 0.2;
  SeparationInput in{0.5, DistanceKind::bound, 0.1, 0.0};
  // v_r = 0: S_p = A = 1.6 · 0.4 = 0.64.
  EXPECT_DOUBLE_EQ(separation(config, in).speed_factor, 0.0);
  in.distance = 0.65;
  EXPECT_DOUBLE_EQ(separation(config, in).speed_factor, 1.0);
  in.robot_speed = 1.5;
  double last = -1.0;
  for (double d = 0.0; d < 3.0; d += 0.01) {
    in.distance = d;
    const SeparationResult r = separation(config, in);
    EXPECT_GE(r.speed_factor, last) << d;
    EXPECT_TRUE(r.speed_factor == 0.0 || r.speed_factor >= 0.2);
    EXPECT_LE(r.speed_factor, 1.0);
    // Whenever the robot may move, the protective distance at that speed fits in d.
    if (r.speed_factor > 0.0) {
      EXPECT_LE(r.minimum_distance + r.speed_factor * (r.protective_distance - r.minimum_distance), d + 1e-12);
    }
    last = r.speed_factor;
  }
  EXPECT_DOUBLE_EQ(last, 1.0);
}

TEST(Separation, InvalidConfigNamesTheField) {
  SeparationConfig config;
  config.reaction_time = -0.1;
  try {
    separation(config, {});
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("reaction_time"), std::string::npos);
  }
  config = {};
  config.robot_deceleration = 0.0;
  EXPECT_THROW(separation(config, {}), std::invalid_argument);
}

}  // namespace
}  // namespace closerange::dist
