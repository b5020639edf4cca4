#include <gtest/gtest.h>
#include <closerange/robot/robot_model.hpp>

#include "robot/geometry.hpp"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <random>

namespace closerange::robot {
namespace {

namespace fs = std::filesystem;

//! A fresh temporary folder per test.
fs::path temp_dir(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() / ("closerange_robot_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

void write(const fs::path& file, const std::string& text) {
  fs::create_directories(file.parent_path());
  std::ofstream(file) << text;
}

//! A unit cube [0,1]³ as an ASCII STL (12 triangles, 8 distinct vertices).
std::string cube_stl() {
  const TriangleMesh box = transformed(box_mesh(Vec3::Ones()), Isometry3(Eigen::Translation3d(0.5, 0.5, 0.5)));
  std::string s = "solid cube\n";
  for (Eigen::Index f = 0; f < box.faces.rows(); ++f) {
    s += "facet normal 0 0 0\nouter loop\n";
    for (int k = 0; k < 3; ++k) {
      const Vec3 p = box.vertices.row(box.faces(f, k));
      s += "vertex " + std::to_string(p.x()) + " " + std::to_string(p.y()) + " " + std::to_string(p.z()) + "\n";
    }
    s += "endloop\nendfacet\n";
  }
  return s + "endsolid cube\n";
}

std::string message_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const std::exception& e) {
    return e.what();
  }
  return "";
}

// --- primitives -------------------------------------------------------------------------------

//! Largest signed distance of `p` to the face planes of a convex mesh (≤ 0: inside).
double convex_outside_distance(const TriangleMesh& mesh, const Vec3& p) {
  double d = -1e9;
  for (Eigen::Index f = 0; f < mesh.faces.rows(); ++f) {
    const Vec3 a = mesh.vertices.row(mesh.faces(f, 0)), b = mesh.vertices.row(mesh.faces(f, 1)),
               c = mesh.vertices.row(mesh.faces(f, 2));
    const Vec3 n = (b - a).cross(c - a).normalized();
    d = std::max(d, n.dot(p - a));
  }
  return d;
}

TEST(Primitives, SphereMeshContainsTheSphereAndHugsIt) {
  const double r = 0.3;
  const TriangleMesh mesh = sphere_mesh(r);
  EXPECT_EQ(mesh.vertices.rows(), 162);
  EXPECT_EQ(mesh.faces.rows(), 320);
  std::mt19937 rng(1);
  std::normal_distribution<double> normal;
  for (int i = 0; i < 2000; ++i) {
    const Vec3 p = r * Vec3(normal(rng), normal(rng), normal(rng)).normalized();
    ASSERT_LE(convex_outside_distance(mesh, p), 1e-12) << "sphere point outside its mesh: " << p.transpose();
  }
  for (Eigen::Index v = 0; v < mesh.vertices.rows(); ++v) {
    const double norm = mesh.vertices.row(v).norm();
    EXPECT_GE(norm, r - 1e-12);
    EXPECT_LE(norm, 1.02 * r);
  }
}

TEST(Primitives, CylinderMeshContainsTheCylinder) {
  const double r = 0.1, l = 0.4;
  const TriangleMesh mesh = cylinder_mesh(r, l);
  EXPECT_EQ(mesh.vertices.rows(), 66);
  EXPECT_EQ(mesh.faces.rows(), 128);
  std::mt19937 rng(2);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (int i = 0; i < 2000; ++i) {
    const double a = 2 * std::numbers::pi * u(rng), z = l * (u(rng) - 0.5);
    ASSERT_LE(convex_outside_distance(mesh, Vec3(r * std::cos(a), r * std::sin(a), z)), 1e-12);
    const double rr = r * std::sqrt(u(rng));
    ASSERT_LE(convex_outside_distance(mesh, Vec3(rr * std::cos(a), rr * std::sin(a), 0.5 * l)), 1e-12);
  }
  EXPECT_NEAR(mesh.vertices.col(2).maxCoeff(), 0.5 * l, 1e-15);
  EXPECT_LE(mesh.vertices.leftCols(2).rowwise().norm().maxCoeff(), r / std::cos(std::numbers::pi / 32) + 1e-12);
}

TEST(Primitives, BoxMeshIsTheBoxWithOutwardFaces) {
  const TriangleMesh mesh = box_mesh(Vec3(1.0, 2.0, 3.0));
  EXPECT_EQ(mesh.faces.rows(), 12);
  EXPECT_TRUE(mesh.vertices.colwise().maxCoeff().isApprox(Eigen::RowVector3d(0.5, 1.0, 1.5)));
  EXPECT_LE(convex_outside_distance(mesh, Vec3(0.49, 0.99, -1.49)), 0.0);
  EXPECT_GT(convex_outside_distance(mesh, Vec3(0.51, 0.0, 0.0)), 0.0);
}

TEST(SampleSurface, PointsAreOnTheSurfaceSpacedAndCoverIt) {
  const double s = 0.05;
  const TriangleMesh mesh = box_mesh(Vec3(0.4, 0.3, 0.2));
  const Points3 points = sample_surface(mesh, s);
  // On the surface: some coordinate on a face.
  for (Eigen::Index i = 0; i < points.rows(); ++i) {
    const Vec3 p = points.row(i);
    const double face =
        std::min({std::abs(std::abs(p.x()) - 0.2), std::abs(std::abs(p.y()) - 0.15), std::abs(std::abs(p.z()) - 0.1)});
    ASSERT_LE(face, 1e-12);
    ASSERT_LE(convex_outside_distance(mesh, p), 1e-12);
    for (Eigen::Index j = 0; j < i; ++j) ASSERT_GE((points.row(j) - points.row(i)).norm(), s - 1e-12);
  }
  // Covering: random surface points are within ~spacing of a sample.
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int k = 0; k < 500; ++k) {
    Vec3 p(0.2 * u(rng), 0.15 * u(rng), 0.1 * u(rng));
    p.z() = p.z() > 0 ? 0.1 : -0.1;  // a point on the top or bottom face
    const double nearest = (points.rowwise() - p.transpose()).rowwise().norm().minCoeff();
    ASSERT_LE(nearest, 1.2 * s);
  }
  // About one point per spacing² (a random close packing keeps ~0.6–0.9 of that).
  const double area = 2 * (0.4 * 0.3 + 0.4 * 0.2 + 0.3 * 0.2);
  EXPECT_GT(points.rows(), 0.4 * area / (s * s));
  EXPECT_LT(points.rows(), 1.2 * area / (s * s));
  EXPECT_EQ(sample_surface(mesh, s), points);  // deterministic
}

// --- URDF ---------------------------------------------------------------------------------------

const char* kTinyUrdf = R"(<?xml version="1.0"?>
<robot name="tiny">
  <link name="world"/>
  <joint name="mount" type="fixed">
    <parent link="world"/><child link="base_link"/>
    <origin xyz="0 0 0.5" rpy="0 0 1.5707963267948966"/>
  </joint>
  <link name="base_link">
    <collision><origin xyz="0 0 0.1"/><geometry><box size="0.2 0.2 0.2"/></geometry></collision>
  </link>
  <joint name="rev" type="revolute">
    <parent link="base_link"/><child link="arm"/>
    <origin xyz="0 0 0.2"/><axis xyz="0 0 1"/>
    <limit lower="-1" upper="1" effort="1" velocity="2"/>
  </joint>
  <link name="arm">
    <collision><geometry><mesh filename="package://tiny_pkg/meshes/cube.stl" scale="0.1 0.2 0.3"/></geometry></collision>
  </link>
  <joint name="slide" type="prismatic">
    <parent link="arm"/><child link="slider"/>
    <origin xyz="1 0 0"/><axis xyz="1 0 0"/>
    <limit lower="0" upper="0.5" effort="1" velocity="0.25"/>
  </joint>
  <link name="slider">
    <collision><origin xyz="0 0 1"/><geometry><mesh filename="meshes/cube.stl"/></geometry></collision>
  </link>
  <joint name="spin" type="continuous">
    <parent link="slider"/><child link="wheel"/>
    <origin xyz="0 1 0" rpy="1.5707963267948966 0 0"/><axis xyz="0 0 1"/>
  </joint>
  <link name="wheel">
    <collision><geometry><cylinder radius="0.1" length="0.05"/></geometry></collision>
  </link>
  <joint name="finger" type="prismatic">
    <parent link="arm"/><child link="finger_link"/>
    <origin xyz="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-2" upper="2" effort="1" velocity="5"/>
    <mimic joint="slide" multiplier="-2" offset="0.1"/>
  </joint>
  <link name="finger_link">
    <collision><geometry><sphere radius="0.05"/></geometry></collision>
  </link>
</robot>
)";

struct TinyRobot {
  fs::path dir, urdf;
  explicit TinyRobot(const std::string& name, const std::string& text = kTinyUrdf) : dir(temp_dir(name)) {
    urdf = dir / "robot" / "tiny.urdf";
    write(urdf, text);
    write(dir / "robot" / "meshes" / "cube.stl", cube_stl());  // relative URI
    write(dir / "pkg" / "meshes" / "cube.stl", cube_stl());    // package://tiny_pkg
  }
  RobotModelConfig config() const {
    RobotModelConfig c;
    c.urdf = urdf;
    c.package_paths["tiny_pkg"] = dir / "pkg";
    return c;
  }
};

TEST(RobotModel, TinyUrdfForwardKinematics) {
  const TinyRobot tiny("fk");
  testing::internal::CaptureStderr();
  const RobotModel model(tiny.config());
  const std::string warnings = testing::internal::GetCapturedStderr();
  EXPECT_NE(warnings.find("'spin'"), std::string::npos) << warnings;
  EXPECT_NE(warnings.find("sweeps its whole range"), std::string::npos) << warnings;

  EXPECT_EQ(model.joint_names(), (std::vector<std::string>{"rev", "slide", "spin"}));
  const double a = 0.3, d = 0.2, c = 0.7;
  const RobotState state = model.state(Eigen::Vector3d(a, d, c));
  auto pose = [&](const char* link) { return state.T_base_link[model.link_index(link)]; };
  // B = base_link: world sits 0.5 below B, rotated by −90° about z.
  EXPECT_TRUE(pose("base_link").isApprox(Isometry3::Identity(), 1e-12));
  EXPECT_TRUE(pose("world").translation().isApprox(Vec3(0, 0, -0.5), 1e-12));
  EXPECT_TRUE(pose("world").linear().isApprox(
      Eigen::AngleAxisd(-std::numbers::pi / 2, Vec3::UnitZ()).toRotationMatrix(), 1e-12));
  const Eigen::Matrix3d R_arm = Eigen::AngleAxisd(a, Vec3::UnitZ()).toRotationMatrix();
  EXPECT_TRUE(pose("arm").linear().isApprox(R_arm, 1e-12));
  EXPECT_TRUE(pose("arm").translation().isApprox(Vec3(0, 0, 0.2), 1e-12));
  const Vec3 p_slider = Vec3(0, 0, 0.2) + R_arm * Vec3(1 + d, 0, 0);
  EXPECT_TRUE(pose("slider").translation().isApprox(p_slider, 1e-12));
  const Eigen::Matrix3d R_wheel =
      R_arm * Eigen::AngleAxisd(std::numbers::pi / 2, Vec3::UnitX()) * Eigen::AngleAxisd(c, Vec3::UnitZ());
  EXPECT_TRUE(pose("wheel").linear().isApprox(R_wheel, 1e-12));
  EXPECT_TRUE(pose("wheel").translation().isApprox(p_slider + R_arm * Vec3(0, 1, 0), 1e-12));
  // Mimic: finger = −2·slide + 0.1 along z of arm.
  EXPECT_TRUE(pose("finger_link").translation().isApprox(Vec3(0, 0, 0.2 + (-2 * d + 0.1)), 1e-12));

  // Motions: leaves before roots, each with its parent chain, in B.
  ASSERT_EQ(state.motions.size(), 4u);
  std::map<std::string, int> at;
  for (std::size_t i = 0; i < state.motions.size(); ++i) at[state.motions[i].name] = static_cast<int>(i);
  for (std::size_t i = 0; i < state.motions.size(); ++i) {
    EXPECT_TRUE(state.motions[i].parent_joint == -1 || state.motions[i].parent_joint > static_cast<int>(i));
  }
  EXPECT_EQ(state.motions[at["spin"]].parent_joint, at["slide"]);
  EXPECT_EQ(state.motions[at["slide"]].parent_joint, at["rev"]);
  EXPECT_EQ(state.motions[at["finger"]].parent_joint, at["rev"]);
  EXPECT_EQ(state.motions[at["rev"]].parent_joint, -1);
  const JointMotion& slide = state.motions[at["slide"]];
  EXPECT_TRUE(slide.prismatic);
  EXPECT_TRUE(slide.axis_base.isApprox(R_arm * Vec3::UnitX(), 1e-12));
  EXPECT_NEAR(slide.lower_delta, -d, 1e-15);
  EXPECT_NEAR(slide.upper_delta, 0.5 - d, 1e-15);
  EXPECT_EQ(slide.max_velocity, 0.25);
  const JointMotion& finger = state.motions[at["finger"]];
  EXPECT_EQ(finger.max_velocity, 0.5);  // |−2| · 0.25
  EXPECT_NEAR(finger.lower_delta, -2 - (-2 * d + 0.1), 1e-15);
  const JointMotion& spin = state.motions[at["spin"]];
  EXPECT_TRUE(std::isinf(spin.max_velocity));
  EXPECT_TRUE(std::isinf(spin.lower_delta) && spin.lower_delta < 0 && std::isinf(spin.upper_delta));
  EXPECT_TRUE(spin.axis_base.isApprox(R_wheel.col(2), 1e-12));
  EXPECT_TRUE(spin.origin_base.isApprox(pose("wheel").translation(), 1e-12));
  EXPECT_EQ(state.link_motion[model.link_index("wheel")], at["spin"]);
  EXPECT_EQ(state.link_motion[model.link_index("base_link")], -1);

  // Name map, NaN and missing joints.
  const RobotState same = model.state(std::map<std::string, double>{{"rev", a}, {"slide", d}, {"spin", c}});
  EXPECT_TRUE(same.T_base_link[model.link_index("wheel")].isApprox(pose("wheel"), 1e-15));
  const std::string nan_message = message_of([&] { model.state(Eigen::Vector3d(a, std::nan(""), c)); });
  EXPECT_NE(nan_message.find("'slide'"), std::string::npos) << nan_message;
  EXPECT_THROW(model.state(Eigen::Vector3d(a, std::nan(""), c)), std::invalid_argument);
  const std::string missing = message_of([&] { model.state(std::map<std::string, double>{{"rev", a}, {"slide", d}}); });
  EXPECT_NE(missing.find("'spin'"), std::string::npos) << missing;
  EXPECT_THROW(model.state(Eigen::Vector2d(a, d)), std::invalid_argument);
}

TEST(RobotModel, TransferTimeIsTheSlowestJointMimicsIncluded) {
  const TinyRobot tiny("transfer");
  testing::internal::CaptureStderr();
  const RobotModel model(tiny.config());
  RobotModelConfig slow_finger = tiny.config();
  slow_finger.joint_velocity["finger"] = 0.1;
  const RobotModel slow(slow_finger);
  testing::internal::GetCapturedStderr();
  const Eigen::Vector3d q0(0.0, 0.0, 0.0), q1(0.5, 0.1, 3.0);
  // rev 0.5 / 2, slide 0.1 / 0.25, spin (no velocity limit) 0, finger |−2·0.1| / (2·0.25).
  EXPECT_DOUBLE_EQ(model.transfer_time(q0, q1), 0.4);
  EXPECT_DOUBLE_EQ(model.transfer_time(q1, q0), 0.4);
  EXPECT_DOUBLE_EQ(model.transfer_time(q1, q1), 0.0);
  EXPECT_DOUBLE_EQ(slow.transfer_time(q0, q1), 2.0);  // the finger's own limit: 0.2 / 0.1
  // Outside a limit (rev beyond 1, slide beyond 0.5) the straight path is not admissible.
  EXPECT_EQ(model.transfer_time(q0, Eigen::Vector3d(1.5, 0.0, 0.0)), std::numeric_limits<double>::infinity());
  EXPECT_EQ(model.transfer_time(Eigen::Vector3d(0.0, 0.6, 0.0), q0), std::numeric_limits<double>::infinity());
  EXPECT_EQ(model.transfer_time(q0, Eigen::Vector3d(0.0, std::nan(""), 0.0)), std::numeric_limits<double>::infinity());
  EXPECT_THROW(model.transfer_time(q0, Eigen::Vector2d(0.0, 0.0)), std::invalid_argument);
}

TEST(RobotModel, CollisionMeshesFromPackageAndRelativeUris) {
  const TinyRobot tiny("meshes");
  testing::internal::CaptureStderr();
  const RobotModel model(tiny.config());
  testing::internal::GetCapturedStderr();
  const TriangleMesh& arm = model.collision_mesh(model.link_index("arm"));  // package://, scale
  EXPECT_EQ(arm.vertices.rows(), 8);
  EXPECT_EQ(arm.faces.rows(), 12);
  EXPECT_TRUE(arm.vertices.colwise().maxCoeff().isApprox(Eigen::RowVector3d(0.1, 0.2, 0.3), 1e-6));
  EXPECT_TRUE(arm.vertices.colwise().minCoeff().isZero(1e-6));
  const TriangleMesh& slider = model.collision_mesh(model.link_index("slider"));  // relative, collision origin
  EXPECT_TRUE(slider.vertices.colwise().minCoeff().isApprox(Eigen::RowVector3d(0, 0, 1), 1e-6));
  EXPECT_TRUE(slider.vertices.colwise().maxCoeff().isApprox(Eigen::RowVector3d(1, 1, 2), 1e-6));
  EXPECT_EQ(model.collision_mesh(model.link_index("world")).faces.rows(), 0);
  EXPECT_EQ(model.collision_mesh(model.link_index("finger_link")).vertices.rows(), 162);

  // In B at a state; sample points at the same state lie on those meshes.
  const RobotState state = model.state(Eigen::Vector3d(0.4, 0.1, -1.0));
  const auto meshes = model.collision_meshes_base(state);
  const int slider_link = model.link_index("slider");
  EXPECT_TRUE(meshes[slider_link].vertices.isApprox(transformed(slider, state.T_base_link[slider_link]).vertices));
  std::vector<int> link_of_point;
  const Points3 points = model.sample_points_base(state, 0.05, &link_of_point);
  ASSERT_EQ(static_cast<Eigen::Index>(link_of_point.size()), points.rows());
  const Points3 points_slider = model.sample_points_link(slider_link, 0.05);
  Eigen::Index row = 0;
  for (std::size_t i = 0; i < link_of_point.size(); ++i) {
    if (link_of_point[i] != slider_link) continue;
    const Vec3 expected = state.T_base_link[slider_link] * Vec3(points_slider.row(row++).transpose());
    ASSERT_TRUE(points.row(static_cast<Eigen::Index>(i)).transpose().isApprox(expected, 1e-12));
  }
  EXPECT_EQ(row, points_slider.rows());
}

TEST(RobotModel, BaseFrameAndPlatform) {
  const TinyRobot tiny("base");
  RobotModelConfig config = tiny.config();
  config.base_frame = "world";
  config.platform = PlatformConfig{0.5, 0.4, 1.2};
  config.joint_velocity["spin"] = 3.0;
  testing::internal::CaptureStderr();
  const RobotModel model(config);
  EXPECT_EQ(testing::internal::GetCapturedStderr(), "");  // the override silences the warning
  const RobotState state = model.state(Eigen::Vector3d(0.0, 0.0, 0.0));
  EXPECT_TRUE(state.T_base_link[model.link_index("base_link")].translation().isApprox(Vec3(0, 0, 0.5)));
  ASSERT_EQ(state.motions.size(), 7u);
  const auto& m = state.motions;
  EXPECT_EQ(m[4].name, "platform_yaw");
  EXPECT_EQ(m[5].name, "platform_y");
  EXPECT_EQ(m[6].name, "platform_x");
  EXPECT_EQ(m[4].parent_joint, 5);
  EXPECT_EQ(m[5].parent_joint, 6);
  EXPECT_EQ(m[6].parent_joint, -1);
  EXPECT_FALSE(m[4].prismatic);
  EXPECT_TRUE(m[5].prismatic && m[6].prismatic);
  EXPECT_EQ(m[4].axis_base, Vec3::UnitZ());
  EXPECT_EQ(m[5].axis_base, Vec3::UnitY());
  EXPECT_EQ(m[6].axis_base, Vec3::UnitX());
  EXPECT_EQ(m[4].max_velocity, 1.2);
  EXPECT_EQ(m[5].max_velocity, 0.4);
  EXPECT_EQ(m[6].max_velocity, 0.5);
  for (int i = 0; i < 4; ++i) {
    if (m[i].name == "rev") {
      EXPECT_EQ(m[i].parent_joint, 4);
    }
    if (m[i].name == "spin") {
      EXPECT_EQ(m[i].max_velocity, 3.0);
    }
  }
  EXPECT_EQ(state.link_motion[model.link_index("world")], 4);
}

// --- errors -------------------------------------------------------------------------------------

void expect_one_line_error(const RobotModelConfig& config, const std::string& must_contain) {
  const std::string message = message_of([&] { RobotModel model(config); });
  EXPECT_NE(message.find(config.urdf.string()), std::string::npos) << message;
  EXPECT_NE(message.find(must_contain), std::string::npos) << message;
  EXPECT_EQ(message.find('\n'), std::string::npos) << message;
  EXPECT_THROW(RobotModel model(config), std::runtime_error);
}

std::string replaced(std::string text, const std::string& from, const std::string& to) {
  const auto at = text.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  return text.replace(at, from.size(), to);
}

TEST(RobotModelErrors, UrdfsWithCyclesAreRefusedAndTheirParsedModelFreed) {
  // Regression (LeakSanitizer, make test-asan-cpp): urdfdom links hold their children by
  // shared_ptr, so these URDFs parse into reference cycles that leaked the whole parsed model.
  testing::internal::CaptureStderr();
  for (int round = 0; round < 3; ++round) {
    const TinyRobot loop(
        "loop_again",
        replaced(
            kTinyUrdf, "</robot>",
            "<joint name=\"back\" type=\"fixed\"><parent link=\"finger_link\"/><child link=\"arm\"/></joint></robot>"));
    expect_one_line_error(loop.config(), "arm");
    const TinyRobot cycle(
        "cycle_again",
        replaced(kTinyUrdf, "</robot>",
                 "<link name=\"a\"/><link name=\"b\"/>"
                 "<joint name=\"ab\" type=\"fixed\"><parent link=\"a\"/><child link=\"b\"/></joint>"
                 "<joint name=\"ba\" type=\"fixed\"><parent link=\"b\"/><child link=\"a\"/></joint></robot>"));
    expect_one_line_error(cycle.config(), "");
  }
  testing::internal::GetCapturedStderr();
}

TEST(RobotModelErrors, BadFilesThrowOneLineErrorsNamingTheFile) {
  testing::internal::CaptureStderr();
  {
    RobotModelConfig config;
    config.urdf = temp_dir("missing") / "nope.urdf";
    expect_one_line_error(config, "cannot read");
  }
  {
    const TinyRobot tiny("malformed", std::string(kTinyUrdf).substr(0, 400));
    expect_one_line_error(tiny.config(), "invalid URDF");
  }
  {
    const TinyRobot tiny("nomesh", replaced(kTinyUrdf, "meshes/cube.stl\"/>", "meshes/gone.stl\"/>"));
    expect_one_line_error(tiny.config(), "gone.stl");
  }
  {
    const TinyRobot tiny("nopackage");
    RobotModelConfig config = tiny.config();
    config.package_paths.clear();
    expect_one_line_error(config, "tiny_pkg");
  }
  {  // arm gets a second parent: finger_link -> arm closes a loop
    const TinyRobot tiny(
        "loop",
        replaced(
            kTinyUrdf, "</robot>",
            "<joint name=\"back\" type=\"fixed\"><parent link=\"finger_link\"/><child link=\"arm\"/></joint></robot>"));
    expect_one_line_error(tiny.config(), "arm");
  }
  {  // a closed cycle with no way to the root
    const TinyRobot tiny(
        "cycle", replaced(kTinyUrdf, "</robot>",
                          "<link name=\"a\"/><link name=\"b\"/>"
                          "<joint name=\"ab\" type=\"fixed\"><parent link=\"a\"/><child link=\"b\"/></joint>"
                          "<joint name=\"ba\" type=\"fixed\"><parent link=\"b\"/><child link=\"a\"/></joint></robot>"));
    expect_one_line_error(tiny.config(), "");
  }
  {
    const TinyRobot tiny("baseframe");
    RobotModelConfig config = tiny.config();
    config.base_frame = "nowhere";
    expect_one_line_error(config, "nowhere");
    config.base_frame = "slider";
    expect_one_line_error(config, "'slide'");
  }
  {
    const TinyRobot tiny("override");
    RobotModelConfig config = tiny.config();
    config.joint_velocity["elbow"] = 1.0;
    expect_one_line_error(config, "'elbow'");
  }
  testing::internal::GetCapturedStderr();
}

// --- COLLADA up_axis ----------------------------------------------------------------------------

//! A one-triangle COLLADA file with vertices (0,0,0), (1,0,0), (0,2,0) and the given up_axis.
std::string triangle_dae(const std::string& up_axis) {
  return R"(<?xml version="1.0" encoding="utf-8"?>
<COLLADA xmlns="http://www.collada.org/2005/11/COLLADASchema" version="1.4.1">
  <asset><unit name="meter" meter="1"/><up_axis>)" +
         up_axis + R"(</up_axis></asset>
  <library_geometries>
    <geometry id="tri" name="tri"><mesh>
      <source id="tri-pos">
        <float_array id="tri-pos-array" count="9">0 0 0 1 0 0 0 2 0</float_array>
        <technique_common><accessor source="#tri-pos-array" count="3" stride="3">
          <param name="X" type="float"/><param name="Y" type="float"/><param name="Z" type="float"/>
        </accessor></technique_common>
      </source>
      <vertices id="tri-vtx"><input semantic="POSITION" source="#tri-pos"/></vertices>
      <triangles count="1"><input semantic="VERTEX" source="#tri-vtx" offset="0"/><p>0 1 2</p></triangles>
    </mesh></geometry>
  </library_geometries>
  <library_visual_scenes>
    <visual_scene id="scene" name="scene">
      <node id="n" name="n"><instance_geometry url="#tri"/></node>
    </visual_scene>
  </library_visual_scenes>
  <scene><instance_visual_scene url="#scene"/></scene>
</COLLADA>
)";
}

TEST(MeshFiles, ColladaUpAxisIsIgnored) {
  const fs::path dir = temp_dir("dae");
  for (const std::string up : {"Z_UP", "Y_UP", "X_UP"}) {
    write(dir / (up + ".dae"), triangle_dae(up));
    const TriangleMesh mesh = load_mesh_file(dir / (up + ".dae"), Vec3(1, 1, 1));
    ASSERT_EQ(mesh.faces.rows(), 1) << up;
    EXPECT_TRUE(mesh.vertices.colwise().maxCoeff().isApprox(Eigen::RowVector3d(1, 2, 0), 1e-6)) << up << "\n"
                                                                                                << mesh.vertices;
    EXPECT_TRUE(mesh.vertices.colwise().minCoeff().isZero(1e-6)) << up;
  }
  write(dir / "broken.dae", "<COLLADA>");
  EXPECT_THROW(load_mesh_file(dir / "broken.dae", Vec3(1, 1, 1)), std::runtime_error);
  write(dir / "tri.obj", "v 0 0 0\nv 1 0 0\nv 0 2 0\nv 0 0 3\nf 1 2 3\nf 1 2 4 3\n");  // a quad is triangulated
  const TriangleMesh obj = load_mesh_file(dir / "tri.obj", Vec3(2, 1, 1));
  EXPECT_EQ(obj.faces.rows(), 3);
  EXPECT_EQ(obj.vertices.rows(), 4);
  EXPECT_TRUE(obj.vertices.colwise().maxCoeff().isApprox(Eigen::RowVector3d(2, 2, 3), 1e-6));
}

// --- hostile mesh files and URIs --------------------------------------------------------------

TEST(MeshFiles, ClaimsBeyondTheFileAreRefusedBeforeReading) {
  const fs::path dir = temp_dir("hostile");
  // A binary STL whose header claims a billion triangles and holds one.
  std::string stl(80, ' ');
  const uint32_t billion = 1'000'000'000;
  stl.append(reinterpret_cast<const char*>(&billion), 4);
  stl.append(50, '\0');
  write(dir / "billion.stl", stl);
  std::string what = message_of([&] { load_mesh_file(dir / "billion.stl", Vec3(1, 1, 1)); });
  EXPECT_NE(what.find("claims 1000000000 triangles"), std::string::npos) << what;
  EXPECT_NE(what.find("billion.stl"), std::string::npos) << what;
  // The same behind "solid" (an ASCII STL's keyword) is read as ASCII text, and refused as such.
  write(dir / "solid.stl", "solid" + stl.substr(5));
  what = message_of([&] { load_mesh_file(dir / "solid.stl", Vec3(1, 1, 1)); });
  EXPECT_NE(what.find("solid.stl: cannot read mesh"), std::string::npos) << what;
  // COLLADA arrays and primitives claiming a billion values.
  for (const std::string claim : {R"(count="9">0 0 0)", R"(<triangles count="1">)"}) {
    const std::string lie = claim[0] == 'c' ? R"(count="1000000000">0 0 0)" : R"(<triangles count="1000000000">)";
    write(dir / "lie.dae", replaced(triangle_dae("Z_UP"), claim, lie));
    what = message_of([&] { load_mesh_file(dir / "lie.dae", Vec3(1, 1, 1)); });
    EXPECT_NE(what.find("claims a count of more than"), std::string::npos) << what;
    EXPECT_EQ(what.find('\n'), std::string::npos) << what;
  }
  // Regression (fuzz_mesh, 2026-12-18: a null dereference in assimp 5.2): an accessor reading past its array.
  write(dir / "short.dae", replaced(triangle_dae("Z_UP"), R"(count="9">)", R"(count="0">)"));
  what = message_of([&] { load_mesh_file(dir / "short.dae", Vec3(1, 1, 1)); });
  EXPECT_NE(what.find("accessor"), std::string::npos) << what;
  EXPECT_NE(what.find("holds 0"), std::string::npos) << what;
  write(dir / "short.dae", replaced(triangle_dae("Z_UP"), "0 0 0 1 0 0 0 2 0<", "0 0 0 1 0 0<"));
  what = message_of([&] { load_mesh_file(dir / "short.dae", Vec3(1, 1, 1)); });
  EXPECT_NE(what.find("holds 6"), std::string::npos) << what;
  // An honest binary STL of one triangle still loads.
  std::string one(80, ' ');
  const uint32_t count = 1;
  one.append(reinterpret_cast<const char*>(&count), 4);
  const float tri[12] = {0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1, 0};
  one.append(reinterpret_cast<const char*>(tri), sizeof(tri));
  one.append(2, '\0');
  write(dir / "one.stl", one);
  EXPECT_EQ(load_mesh_file(dir / "one.stl", Vec3(1, 1, 1)).faces.rows(), 1);
}

TEST(RobotModelErrors, UrisThatLeaveTheirFolderAreRefused) {
  testing::internal::CaptureStderr();
  const TinyRobot tiny("escape");
  write(tiny.dir / "outside.stl", cube_stl());  // a real file, outside both folders
  for (const std::string uri : {"package://tiny_pkg/../outside.stl", "package://tiny_pkg/meshes/../../outside.stl",
                                "package://tiny_pkg//etc/passwd", "../outside.stl", "meshes/../../outside.stl"}) {
    const TinyRobot bad("escape", replaced(kTinyUrdf, "package://tiny_pkg/meshes/cube.stl", uri));
    write(bad.dir / "outside.stl", cube_stl());
    RobotModelConfig config = bad.config();
    const std::string what = message_of([&] { RobotModel model(config); });
    EXPECT_NE(what.find("lies outside"), std::string::npos) << uri << ": " << what;
    EXPECT_NE(what.find(uri), std::string::npos) << what;
  }
  // Going up and back down inside the folder is fine.
  const TinyRobot fine("escape", replaced(kTinyUrdf, "package://tiny_pkg/meshes/cube.stl",
                                          "package://tiny_pkg/meshes/../meshes/./cube.stl"));
  EXPECT_NO_THROW(RobotModel{fine.config()});
  testing::internal::GetCapturedStderr();
}

TEST(BuiltInRobot, LoadsWithLwrKinematicsAndAFewHundredSamplePoints) {
  RobotModelConfig config;
  config.urdf = fs::path(CLOSERANGE_DATA_DIR) / "robots" / "omni_lwr.urdf";
  config.platform = PlatformConfig{};
  const RobotModel model(config);
  ASSERT_EQ(model.joint_names().size(), 7u);
  const RobotState state = model.state(Eigen::VectorXd::Zero(7));
  const Vec3 flange = state.T_base_link[model.link_index("lwr_link_7")].translation();
  EXPECT_TRUE(flange.isApprox(Vec3(0.3, 0, 0.6 + 0.31 + 0.4 + 0.39 + 0.078), 1e-12)) << flange.transpose();
  EXPECT_EQ(state.motions.size(), 10u);
  EXPECT_NEAR(state.motions[0].max_velocity, 184.0 * std::numbers::pi / 180, 1e-9);
  const TriangleMesh& body = model.collision_mesh(model.link_index("base_link"));
  EXPECT_NEAR(body.vertices.col(2).maxCoeff(), 0.6, 1e-6);
  EXPECT_NEAR(body.vertices.col(0).maxCoeff() - body.vertices.col(0).minCoeff(), 1.2, 1e-6);
  const Points3 points = model.sample_points_base(state, 0.05);
  std::cout << "built-in robot: " << points.rows() << " sample points at 0.05 m\n";
  EXPECT_GT(points.rows(), 200);
}

}  // namespace
}  // namespace closerange::robot

namespace closerange::robot {
namespace {

TEST(RobotModel, ZeroVelocityLimitSweepsTheWholeRangeWithAWarning) {
  std::string text = kTinyUrdf;
  text.replace(text.find("velocity=\"2\""), 12, "velocity=\"0\"");
  const TinyRobot tiny("zero_velocity", text);
  testing::internal::CaptureStderr();
  const RobotModel model(tiny.config());
  const std::string warnings = testing::internal::GetCapturedStderr();
  EXPECT_NE(warnings.find("joint 'rev' has no velocity limit: it sweeps its whole range"), std::string::npos)
      << warnings;
  const RobotState state = model.state(Eigen::Vector3d(0.5, 0, 0));
  for (const JointMotion& motion : state.motions) {
    if (motion.name != "rev") continue;
    EXPECT_TRUE(std::isinf(motion.max_velocity));
    EXPECT_NEAR(motion.lower_delta, -1.5, 1e-15);  // its limits still hold
    EXPECT_NEAR(motion.upper_delta, 0.5, 1e-15);
  }
}

}  // namespace
}  // namespace closerange::robot
