#include "robot/geometry.hpp"

#include <assimp/config.h>
#include <assimp/postprocess.h>
#include <assimp/scene.h>
#include <assimp/Importer.hpp>

#include <algorithm>
#include <array>
#include <cctype>
#include <cmath>
#include <cstring>
#include <fstream>
#include <map>
#include <numbers>
#include <stdexcept>
#include <unordered_map>

namespace closerange::robot {
namespace {

TriangleMesh from_lists(const std::vector<Vec3>& vertices, const std::vector<std::array<int32_t, 3>>& faces) {
  TriangleMesh mesh;
  mesh.vertices.resize(static_cast<Eigen::Index>(vertices.size()), 3);
  mesh.faces.resize(static_cast<Eigen::Index>(faces.size()), 3);
  for (std::size_t i = 0; i < vertices.size(); ++i) mesh.vertices.row(static_cast<Eigen::Index>(i)) = vertices[i];
  for (std::size_t i = 0; i < faces.size(); ++i) {
    mesh.faces.row(static_cast<Eigen::Index>(i)) << faces[i][0], faces[i][1], faces[i][2];
  }
  return mesh;
}

//! Adds vertices by exact position, returning the index of an existing vertex at the same position.
class VertexPool {
 public:
  int32_t add(const Vec3& p) {
    const std::array<double, 3> key{p.x(), p.y(), p.z()};
    const auto [it, inserted] = index_.emplace(key, static_cast<int32_t>(vertices_.size()));
    if (inserted) vertices_.push_back(p);
    return it->second;
  }
  std::vector<Vec3> vertices_;

 private:
  std::map<std::array<double, 3>, int32_t> index_;
};

}  // namespace

TriangleMesh box_mesh(const Vec3& size) {
  const Vec3 h = 0.5 * size;
  std::vector<Vec3> v;
  for (int i = 0; i < 8; ++i)
    v.emplace_back((i & 1 ? 1 : -1) * h.x(), (i & 2 ? 1 : -1) * h.y(), (i & 4 ? 1 : -1) * h.z());
  // Outward-facing (counter-clockwise seen from outside).
  const std::vector<std::array<int32_t, 3>> f{{0, 2, 3}, {0, 3, 1}, {4, 5, 7}, {4, 7, 6}, {0, 1, 5}, {0, 5, 4},
                                              {2, 6, 7}, {2, 7, 3}, {0, 4, 6}, {0, 6, 2}, {1, 3, 7}, {1, 7, 5}};
  return from_lists(v, f);
}

TriangleMesh cylinder_mesh(double radius, double length, int segments) {
  const double rv = radius / std::cos(std::numbers::pi / segments);
  std::vector<Vec3> v;
  for (int s = 0; s < 2; ++s) {
    const double z = (s == 0 ? -0.5 : 0.5) * length;
    for (int i = 0; i < segments; ++i) {
      const double a = 2.0 * std::numbers::pi * i / segments;
      v.emplace_back(rv * std::cos(a), rv * std::sin(a), z);
    }
  }
  const int32_t bottom = 2 * segments, top = 2 * segments + 1;
  v.emplace_back(0, 0, -0.5 * length);
  v.emplace_back(0, 0, 0.5 * length);
  std::vector<std::array<int32_t, 3>> f;
  for (int32_t i = 0; i < segments; ++i) {
    const int32_t j = (i + 1) % segments;
    f.push_back({i, j, segments + j});
    f.push_back({i, segments + j, segments + i});
    f.push_back({bottom, j, i});
    f.push_back({top, segments + i, segments + j});
  }
  return from_lists(v, f);
}

TriangleMesh sphere_mesh(double radius, int subdivisions) {
  const double t = (1.0 + std::sqrt(5.0)) / 2.0;
  std::vector<Vec3> v{{-1, t, 0},  {1, t, 0},  {-1, -t, 0}, {1, -t, 0}, {0, -1, t},  {0, 1, t},
                      {0, -1, -t}, {0, 1, -t}, {t, 0, -1},  {t, 0, 1},  {-t, 0, -1}, {-t, 0, 1}};
  for (auto& p : v) p.normalize();
  std::vector<std::array<int32_t, 3>> f{{0, 11, 5}, {0, 5, 1},  {0, 1, 7},   {0, 7, 10}, {0, 10, 11},
                                        {1, 5, 9},  {5, 11, 4}, {11, 10, 2}, {10, 7, 6}, {7, 1, 8},
                                        {3, 9, 4},  {3, 4, 2},  {3, 2, 6},   {3, 6, 8},  {3, 8, 9},
                                        {4, 9, 5},  {2, 4, 11}, {6, 2, 10},  {8, 6, 7},  {9, 8, 1}};
  for (int s = 0; s < subdivisions; ++s) {
    std::map<std::pair<int32_t, int32_t>, int32_t> midpoint;
    auto mid = [&](int32_t a, int32_t b) {
      const auto key = std::minmax(a, b);
      const auto it = midpoint.find(key);
      if (it != midpoint.end()) return it->second;
      v.push_back((v[a] + v[b]).normalized());
      return midpoint[key] = static_cast<int32_t>(v.size() - 1);
    };
    std::vector<std::array<int32_t, 3>> next;
    for (const auto& [a, b, c] : f) {
      const int32_t ab = mid(a, b), bc = mid(b, c), ca = mid(c, a);
      next.insert(next.end(), {{a, ab, ca}, {b, bc, ab}, {c, ca, bc}, {ab, bc, ca}});
    }
    f = std::move(next);
  }
  // Smallest distance of a face plane from the centre; scaling by r / d puts every face outside the sphere.
  double d_min = 1.0;
  for (const auto& [a, b, c] : f) {
    const Vec3 n = (v[b] - v[a]).cross(v[c] - v[a]).normalized();
    d_min = std::min(d_min, std::abs(n.dot(v[a])));
  }
  for (auto& p : v) p *= radius / d_min;
  return from_lists(v, f);
}

namespace {

//! The value of attribute `name` in the tag text `tag` ("" when absent).
std::string attribute(const std::string& tag, const std::string& name) {
  const std::string key = " " + name + "=";
  const std::size_t at = tag.find(key);
  if (at == std::string::npos || at + key.size() >= tag.size()) return "";
  const char quote = tag[at + key.size()];
  if (quote != '"' && quote != '\'') return "";
  const std::size_t end = tag.find(quote, at + key.size() + 1);
  return end == std::string::npos ? "" : tag.substr(at + key.size() + 1, end - at - key.size() - 1);
}

std::uintmax_t number_or(const std::string& text, std::uintmax_t fallback) {
  if (text.empty() || text.size() > 18) return fallback;
  std::uintmax_t value = 0;
  for (char c : text) {
    if (!std::isdigit(static_cast<unsigned char>(c))) return fallback;
    value = value * 10 + static_cast<std::uintmax_t>(c - '0');
  }
  return value;
}

//! COLLADA accessors must read inside their arrays: assimp 5.2 does not check (a float_array of
//! count="0" under an accessor of 3 × 3 values is a null dereference: fuzz_mesh, 2026-12-18).
void check_collada_accessors(const std::filesystem::path& file, const std::string& text) {
  std::map<std::string, std::uintmax_t> arrays;  // id -> values it holds (the fewer of count and its numbers)
  for (std::size_t at = text.find("<float_array"); at != std::string::npos; at = text.find("<float_array", at + 1)) {
    const std::size_t close = text.find('>', at);
    if (close == std::string::npos) break;
    const std::string tag = text.substr(at, close - at);
    const std::size_t end = text.find("</float_array>", close);
    std::uintmax_t numbers = 0;
    bool in_number = false;
    for (std::size_t p = close + 1; p < std::min(end, text.size()); ++p) {
      const bool space = std::isspace(static_cast<unsigned char>(text[p])) != 0;
      if (!space && !in_number) ++numbers;
      in_number = !space;
    }
    arrays[attribute(tag, "id")] = std::min(number_or(attribute(tag, "count"), 0), numbers);
  }
  for (std::size_t at = text.find("<accessor"); at != std::string::npos; at = text.find("<accessor", at + 1)) {
    const std::size_t close = text.find('>', at);
    if (close == std::string::npos) break;
    const std::string tag = text.substr(at, close - at);
    std::string source = attribute(tag, "source");
    if (!source.empty() && source[0] == '#') source.erase(0, 1);
    const auto it = arrays.find(source);
    if (it == arrays.end()) continue;  // a Name_array, int_array, …: not what assimp reads as positions
    const std::uintmax_t count = number_or(attribute(tag, "count"), 0), stride = number_or(attribute(tag, "stride"), 1);
    const std::uintmax_t offset = number_or(attribute(tag, "offset"), 0);
    if (count > 0 && (stride > it->second || offset + (count - 1) * stride + stride > it->second)) {
      throw std::runtime_error(file.string() + ": COLLADA accessor at byte " + std::to_string(at) + " reads " +
                               std::to_string(count) + " x " + std::to_string(stride) + " values of '" + source +
                               "', which holds " + std::to_string(it->second));
    }
  }
}

std::string lower_extension(const std::filesystem::path& file) {
  std::string ext = file.extension().string();
  for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return ext;
}

}  // namespace

void check_mesh_claims(const std::filesystem::path& file) {
  std::error_code error;
  const std::uintmax_t size = std::filesystem::file_size(file, error);
  if (error) throw std::runtime_error(file.string() + ": cannot read mesh: " + error.message());
  if (size > kMaxMeshBytes) {
    throw std::runtime_error(file.string() + ": mesh file of " + std::to_string(size) + " bytes, more than the " +
                             std::to_string(kMaxMeshBytes) + " a collision mesh may have");
  }
  const std::string ext = lower_extension(file);
  std::ifstream in(file, std::ios::binary);
  if (ext == ".stl" && size >= 84) {
    // Binary STL: an 80-byte header, a uint32 triangle count, 50 bytes per triangle. A file that
    // begins with "solid" and whose size does not match its count is ASCII STL (text, as assimp reads it).
    char head[84];
    in.read(head, 84);
    uint32_t count = 0;
    std::memcpy(&count, head + 80, 4);  // little-endian, as the format says (and as x86/ARM are)
    const bool ascii = std::strncmp(head, "solid", 5) == 0 && 84 + 50 * static_cast<std::uintmax_t>(count) != size;
    if (!ascii && 84 + 50 * static_cast<std::uintmax_t>(count) > size) {
      throw std::runtime_error(file.string() + ": binary STL claims " + std::to_string(count) + " triangles, but its " +
                               std::to_string(size) + " bytes hold at most " + std::to_string((size - 84) / 50));
    }
    if (!ascii && count > kMaxMeshFaces) {
      throw std::runtime_error(file.string() + ": binary STL has " + std::to_string(count) +
                               " triangles, more than the " + std::to_string(kMaxMeshFaces) +
                               " a collision mesh may have");
    }
  } else if (ext == ".dae") {
    // COLLADA arrays and primitives state their sizes (count="N"), and readers reserve that much
    // before reading: a count larger than the file's bytes (each value takes at least one) is a lie.
    const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    for (std::size_t at = text.find("count="); at != std::string::npos; at = text.find("count=", at + 6)) {
      std::size_t p = at + 6;
      if (p < text.size() && (text[p] == '"' || text[p] == '\'')) ++p;
      std::uintmax_t value = 0;
      bool digits = false;
      while (p < text.size() && std::isdigit(static_cast<unsigned char>(text[p])) && value <= size) {
        value = value * 10 + static_cast<std::uintmax_t>(text[p++] - '0');
        digits = true;
      }
      if (digits && value > size) {
        throw std::runtime_error(file.string() + ": COLLADA element at byte " + std::to_string(at) +
                                 " claims a count of more than " + std::to_string(size) +
                                 " values, more than the file's bytes can hold");
      }
    }
    check_collada_accessors(file, text);
  }
}

TriangleMesh load_mesh_file(const std::filesystem::path& file, const Vec3& scale) {
  if (!std::filesystem::is_regular_file(file)) {
    throw std::runtime_error(file.string() + ": mesh file not found");
  }
  check_mesh_claims(file);
  Assimp::Importer importer;
  // As ROS geometric_shapes: a COLLADA file's up_axis is not applied.
  importer.SetPropertyBool(AI_CONFIG_IMPORT_COLLADA_IGNORE_UP_DIRECTION, true);
  importer.SetPropertyInteger(AI_CONFIG_PP_SBP_REMOVE, aiPrimitiveType_POINT | aiPrimitiveType_LINE);
  const aiScene* scene = importer.ReadFile(file.string(), aiProcess_Triangulate | aiProcess_SortByPType);
  if (scene == nullptr || scene->mRootNode == nullptr) {
    std::string why = importer.GetErrorString();
    for (char& c : why)
      if (c == '\n' || c == '\r') c = ' ';
    throw std::runtime_error(file.string() + ": cannot read mesh: " + why);
  }
  VertexPool pool;
  std::vector<std::array<int32_t, 3>> faces;
  auto walk = [&](auto&& self, const aiNode* node, const aiMatrix4x4& T_file_parent) -> void {
    const aiMatrix4x4 T_file_node = T_file_parent * node->mTransformation;
    for (unsigned m = 0; m < node->mNumMeshes; ++m) {
      const aiMesh* mesh = scene->mMeshes[node->mMeshes[m]];
      for (unsigned fi = 0; fi < mesh->mNumFaces; ++fi) {
        const aiFace& face = mesh->mFaces[fi];
        if (face.mNumIndices != 3) continue;
        std::array<int32_t, 3> tri{};
        for (int k = 0; k < 3; ++k) {
          const aiVector3D p = T_file_node * mesh->mVertices[face.mIndices[k]];
          tri[k] = pool.add(Vec3(p.x, p.y, p.z));
        }
        faces.push_back(tri);
      }
    }
    for (unsigned c = 0; c < node->mNumChildren; ++c) self(self, node->mChildren[c], T_file_node);
  };
  std::size_t claimed = 0;  // the triangles the file gives, before walking (and copying) any of them
  auto count_faces = [&](auto&& self, const aiNode* node) -> void {
    for (unsigned m = 0; m < node->mNumMeshes; ++m) claimed += scene->mMeshes[node->mMeshes[m]]->mNumFaces;
    for (unsigned c = 0; c < node->mNumChildren; ++c) self(self, node->mChildren[c]);
  };
  count_faces(count_faces, scene->mRootNode);
  if (claimed > kMaxMeshFaces) {
    throw std::runtime_error(file.string() + ": mesh has " + std::to_string(claimed) +
                             " faces (instanced), more than the " + std::to_string(kMaxMeshFaces) +
                             " a collision mesh may have");
  }
  walk(walk, scene->mRootNode, aiMatrix4x4());
  if (faces.empty()) throw std::runtime_error(file.string() + ": mesh has no triangles");
  TriangleMesh mesh = from_lists(pool.vertices_, faces);
  mesh.vertices = mesh.vertices.array().rowwise() * scale.transpose().array();
  return mesh;
}

Points3 sample_surface(const TriangleMesh& mesh, double spacing) {
  if (!(spacing > 0.0) || !std::isfinite(spacing)) throw std::invalid_argument("sample spacing must be > 0");
  // Candidates: the vertices, then ~kDensity per spacing² of area, area-weighted with the carry
  // passed on between triangles, placed in each triangle by the R2 low-discrepancy sequence.
  constexpr double kDensity = 16.0;
  std::vector<Vec3> candidates;
  for (Eigen::Index i = 0; i < mesh.vertices.rows(); ++i) candidates.push_back(mesh.vertices.row(i).transpose());
  const double g = 1.32471795724474602596;  // plastic number
  const double a1 = 1.0 / g, a2 = 1.0 / (g * g);
  double carry = 0.0;
  long sequence = 0;
  for (Eigen::Index f = 0; f < mesh.faces.rows(); ++f) {
    const Vec3 a = mesh.vertices.row(mesh.faces(f, 0)), b = mesh.vertices.row(mesh.faces(f, 1)),
               c = mesh.vertices.row(mesh.faces(f, 2));
    const double area = 0.5 * (b - a).cross(c - a).norm();
    carry += area * kDensity / (spacing * spacing);
    const long n = static_cast<long>(std::floor(carry));
    carry -= static_cast<double>(n);
    for (long k = 0; k < n; ++k, ++sequence) {
      double u = std::fmod(0.5 + a1 * static_cast<double>(sequence), 1.0);
      double v = std::fmod(0.5 + a2 * static_cast<double>(sequence), 1.0);
      if (u + v > 1.0) u = 1.0 - u, v = 1.0 - v;
      candidates.push_back(a + u * (b - a) + v * (c - a));
    }
  }
  // Greedy thinning on a hash grid of cell size `spacing`.
  struct KeyHash {
    std::size_t operator()(const Vec3i& k) const {
      return static_cast<std::size_t>(k.x()) * 73856093u ^ static_cast<std::size_t>(k.y()) * 19349663u ^
             static_cast<std::size_t>(k.z()) * 83492791u;
    }
  };
  std::unordered_map<Vec3i, std::vector<int>, KeyHash> grid;
  std::vector<Vec3> kept;
  const double s2 = spacing * spacing;
  for (const Vec3& p : candidates) {
    const Vec3i key = (p / spacing).array().floor().cast<int>();
    bool near = false;
    for (int dx = -1; dx <= 1 && !near; ++dx)
      for (int dy = -1; dy <= 1 && !near; ++dy)
        for (int dz = -1; dz <= 1 && !near; ++dz) {
          const auto it = grid.find(key + Vec3i(dx, dy, dz));
          if (it == grid.end()) continue;
          for (int i : it->second) {
            if ((kept[i] - p).squaredNorm() < s2) {
              near = true;
              break;
            }
          }
        }
    if (near) continue;
    grid[key].push_back(static_cast<int>(kept.size()));
    kept.push_back(p);
  }
  Points3 out(static_cast<Eigen::Index>(kept.size()), 3);
  for (std::size_t i = 0; i < kept.size(); ++i) out.row(static_cast<Eigen::Index>(i)) = kept[i];
  return out;
}

}  // namespace closerange::robot
