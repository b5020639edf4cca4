//! libFuzzer harness: collision mesh files through closerange's checks and assimp
//! (cpp/src/robot/geometry.cpp load_mesh_file). The first byte picks the format (.stl, .dae,
//! .obj); the rest is the file. Every input must load as a mesh or throw std::runtime_error.
#include "robot/geometry.hpp"

#include <unistd.h>

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <string>

using namespace closerange;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* bytes, std::size_t size) {
  if (size < 1) return 0;
  static const char* const kExtensions[] = {".stl", ".dae", ".obj"};
  static const std::filesystem::path dir =
      std::filesystem::temp_directory_path() / ("closerange_fuzz_mesh_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  const std::filesystem::path file = dir / (std::string("mesh") + kExtensions[bytes[0] % 3]);
  std::ofstream(file, std::ios::binary | std::ios::trunc).write(reinterpret_cast<const char*>(bytes + 1), size - 1);
  try {
    const TriangleMesh mesh = robot::load_mesh_file(file, Vec3(1.0, 1.0, 1.0));
    if (mesh.faces.rows() == 0 || mesh.faces.rows() > static_cast<Eigen::Index>(robot::kMaxMeshFaces)) __builtin_trap();
    for (Eigen::Index f = 0; f < mesh.faces.rows(); ++f)
      for (int k = 0; k < 3; ++k)
        if (mesh.faces(f, k) < 0 || mesh.faces(f, k) >= mesh.vertices.rows()) __builtin_trap();
  } catch (const std::runtime_error&) {
  }
  return 0;
}
