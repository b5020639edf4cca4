//! libFuzzer harness: URDF files through urdfdom and closerange's robot model
//! (cpp/src/robot/robot_model.cpp): tree checks, limits, mimic joints, collision geometry
//! (package:// and relative mesh URIs beside it: meshes/cube.stl, package://pkg/cube.stl), then
//! forward kinematics at q = 0. Every input must give a model or throw a std::exception.
#include <closerange/robot/robot_model.hpp>

#include <unistd.h>

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <stdexcept>
#include <string>

using namespace closerange;

namespace {

const char* const kCube =
    "solid c\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 0 1 0\nendloop\nendfacet\n"
    "facet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 0 1 0\nvertex 0 0 1\nendloop\nendfacet\nendsolid c\n";

std::filesystem::path prepare() {
  const std::filesystem::path dir =
      std::filesystem::temp_directory_path() / ("closerange_fuzz_urdf_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir / "robot" / "meshes");
  std::filesystem::create_directories(dir / "pkg");
  std::ofstream(dir / "robot" / "meshes" / "cube.stl") << kCube;
  std::ofstream(dir / "pkg" / "cube.stl") << kCube;
  std::cerr.setstate(std::ios::failbit);  // the model's warnings (one per input) would flood the log
  return dir;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* bytes, std::size_t size) {
  static const std::filesystem::path dir = prepare();
  const std::filesystem::path urdf = dir / "robot" / "robot.urdf";
  std::ofstream(urdf, std::ios::binary | std::ios::trunc).write(reinterpret_cast<const char*>(bytes), size);
  robot::RobotModelConfig config;
  config.urdf = urdf;
  config.package_paths["pkg"] = dir / "pkg";
  try {
    const robot::RobotModel model(config);
    const Eigen::VectorXd q = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(model.joint_names().size()));
    const robot::RobotState state = model.state(q);
    if (state.T_base_link.size() != model.link_names().size()) __builtin_trap();
  } catch (const std::exception&) {
  }
  return 0;
}
