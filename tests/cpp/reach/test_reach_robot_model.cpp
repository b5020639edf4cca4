//! ReachabilityGrid on the real RobotModel of the built-in robot (omni_lwr.urdf with the default
//! setup's platform): the sample points cover the collision surfaces within their spacing, and
//! sampled admissible motions (RobotModel::state(q + δ), platform Trans(dx, dy, 0)·Rz(ψ)) stay in C(t).
#include "reach/robot_motions.hpp"

#include <gtest/gtest.h>
#include <closerange/reach/reachability_grid.hpp>

#include <filesystem>
#include <iostream>
#include <unordered_map>

namespace closerange::reach {
namespace {

namespace fs = std::filesystem;

const robot::RobotModel& built_in() {
  static const robot::RobotModel model([] {
    robot::RobotModelConfig config;
    config.urdf = fs::path(CLOSERANGE_DATA_DIR) / "robots" / "omni_lwr.urdf";
    config.platform = robot::PlatformConfig{1.0, 1.0, 1.5};
    return config;
  }());
  return model;
}

//! The default scene's first arm keyframe.
Eigen::VectorXd working_q() {
  Eigen::VectorXd q(7);
  q << 0.0, 0.4, 0.0, -1.2, 0.0, 0.8, 0.0;
  return q;
}

//! Largest distance from a dense surface sample to the nearest sample point.
double covering_radius(const std::vector<Vec3>& dense, const Points3& points, double cell) {
  struct Hash {
    std::size_t operator()(const Vec3i& k) const {
      return static_cast<std::size_t>(k.x()) * 73856093u ^ static_cast<std::size_t>(k.y()) * 19349663u ^
             static_cast<std::size_t>(k.z()) * 83492791u;
    }
  };
  std::unordered_map<Vec3i, std::vector<Vec3>, Hash> grid;
  auto key = [cell](const Vec3& p) { return Vec3i((p / cell).array().floor().cast<int>()); };
  for (Eigen::Index i = 0; i < points.rows(); ++i)
    grid[key(points.row(i).transpose())].push_back(points.row(i).transpose());
  double worst = 0.0;
  for (const Vec3& p : dense) {
    const Vec3i k = key(p);
    double best = std::numeric_limits<double>::infinity();
    for (int dz = -2; dz <= 2; ++dz)
      for (int dy = -2; dy <= 2; ++dy)
        for (int dx = -2; dx <= 2; ++dx) {
          const auto it = grid.find(k + Vec3i(dx, dy, dz));
          if (it == grid.end()) continue;
          for (const Vec3& s : it->second) best = std::min(best, (s - p).norm());
        }
    worst = std::max(worst, best);
  }
  return worst;
}

//! The robot stage's claim "every surface point lies within `spacing` of a sample point" holds only
//! up to the density of its candidates (16 per spacing²): measured 1.08·s at 0.05 m and 1.16·s at
//! 0.025 m on this robot. The reach configuration therefore uses kCoverFactor·spacing.
constexpr double kCoverFactor = 1.25;

TEST(ReachRobotModel, SamplePointsCoverTheCollisionSurfacesWithin125PercentOfTheirSpacing) {
  const robot::RobotModel& model = built_in();
  const robot::RobotState state = model.state(working_q());
  std::mt19937 rng(5);
  for (double spacing : {0.05, 0.025}) {
    std::vector<Vec3> dense;
    for (std::size_t l = 0; l < model.link_names().size(); ++l) {
      for (const Vec3& p : testing::dense_surface(model.collision_mesh(static_cast<int>(l)), 0.006, rng)) {
        dense.push_back(state.T_base_link[l] * p);
      }
    }
    const double radius = covering_radius(dense, model.sample_points_base(state, spacing), spacing);
    std::cout << "[reach] sample points at " << spacing << " m: " << dense.size()
              << " dense surface samples, covering radius " << radius << " m\n";
    EXPECT_GT(radius, 0.5 * spacing);  // the dense samples do reach between the points
    EXPECT_LE(radius, kCoverFactor * spacing);
  }
}

struct SafetyCase {
  double resolution;
  AlignedSweep aligned;
  int motions;
  unsigned seed;
  RevoluteSweep arm = RevoluteSweep::sampled;
  double sweep_cell = 0.0;  //!< 0: the lattice resolution (the default)
  AlignedBalls balls = AlignedBalls::cells;
};

//! Every lattice cell a dense sample of the moved robot touches is in C(t) at no greater time; a
//! third of the motions are corners (every joint and the platform at its velocity or position limit).
//! Returns |C|.
std::size_t expect_safe(const SafetyCase& c) {
  const robot::RobotModel& model = built_in();
  const testing::MovingRobot robot(model, robot::PlatformConfig{1.0, 1.0, 1.5}, 0.03);
  const Lattice lattice(c.resolution, Box{Vec3(-2.5, -2.5, 0.0), Vec3(2.5, 2.5, 2.2)});
  // The pipeline's configuration (cpp/src/pipeline.cpp) with the default setup, the point radius
  // widened to what the sample points really cover.
  const double spacing = std::min(0.05, c.resolution / 2.0);
  ReachabilityGrid::Config config;
  config.point_radius = kCoverFactor * spacing;
  config.sweep_cell = c.sweep_cell;
  config.aligned_sweep = c.aligned;
  config.revolute_sweep = c.arm;
  config.aligned_balls = c.balls;
  const Eigen::VectorXd q = working_q();
  const robot::RobotState state = model.state(q);
  std::vector<int> links;
  const Points3 points = model.sample_points_base(state, spacing, &links);
  const ReachableSet set = ReachabilityGrid(config).compute(lattice, state, points, links);
  std::mt19937 rng(c.seed);
  std::vector<uint8_t> sampled(lattice.size(), 0);
  std::size_t failures = 0;
  for (int k = 0; k < c.motions && failures < 5; ++k) {
    const auto m = robot.sample(q, config.horizon, rng, k % 3 == 0);  // a third are corners
    robot.for_each_point(m, [&](const Vec3& p) {
      const Vec3i cell = lattice.cell_of(p);
      if (!lattice.contains(cell)) return;
      const std::size_t i = lattice.index(cell);
      sampled[i] = 1;
      if (!(set.reachable[i] && static_cast<double>(set.min_time[i]) <= m.time)) {
        if (++failures <= 5) {
          ADD_FAILURE() << "motion " << k << ": point " << p.transpose() << " at " << m.time << " s, cell min_time "
                        << set.min_time[i];
        }
      }
    });
  }
  const std::size_t n_sampled = count(sampled);
  std::cout << "[reach] built-in robot r=" << c.resolution << " h=" << set.sweep_cell
            << (c.aligned == AlignedSweep::exact ? " exact" : " sampled")
            << (c.arm == RevoluteSweep::polar ? " polar arm" : " sampled arm")
            << (c.balls == AlignedBalls::cells ? ", own balls as cells" : ", own balls sampled")
            << ": |C| = " << set.count() << ", sampled-motion set = " << n_sampled << ", ratio "
            << static_cast<double>(set.count()) / static_cast<double>(n_sampled) << "\n";
  EXPECT_LT(set.count(), 10 * n_sampled);
  return set.count();
}

TEST(ReachRobotModel, BuiltInRobotSampledMotionsStayInside) { expect_safe({0.10, AlignedSweep::exact, 10000, 1}); }

TEST(ReachRobotModel, BuiltInRobotSampledMotionsFinerLatticeAndSampledPlatform) {
  expect_safe({0.05, AlignedSweep::exact, 1500, 2});
  expect_safe({0.10, AlignedSweep::sampled, 1500, 3});
  expect_safe({0.10, AlignedSweep::exact, 1500, 4, RevoluteSweep::sampled, 0.05});  // the earlier default cell
}

// The own points of the exact platform and vertical-axis stages entered as cells (the default) and
// swept by sampling (the reference): both contain every sampled motion, corners included, and the
// cells differ from the reference by a few percent at most.
TEST(ReachRobotModel, BuiltInRobotOwnBallsAsCellsAgainstTheSampledReference) {
  for (double r : {0.10, 0.05}) {
    const int motions = r > 0.07 ? 6000 : 1500;
    const std::size_t cells = expect_safe({r, AlignedSweep::exact, motions, 8, RevoluteSweep::sampled, 0.0});
    const std::size_t reference =
        expect_safe({r, AlignedSweep::exact, motions, 8, RevoluteSweep::sampled, 0.0, AlignedBalls::sampled});
    const double ratio = static_cast<double>(cells) / static_cast<double>(reference);
    std::cout << "[reach] r=" << r << ": own balls as cells / sampled = " << ratio << "\n";
    EXPECT_GT(ratio, 0.95);
    EXPECT_LT(ratio, 1.03);
  }
}

TEST(ReachRobotModel, BuiltInRobotSampledMotionsPolarArm) {
  expect_safe({0.10, AlignedSweep::exact, 10000, 5, RevoluteSweep::polar});
  expect_safe({0.05, AlignedSweep::exact, 1500, 6, RevoluteSweep::polar});
}

}  // namespace
}  // namespace closerange::reach
