#include <closerange/core/types.hpp>

namespace closerange {

TriangleMesh transformed(const TriangleMesh& mesh, const Isometry3& T_to_from) {
  TriangleMesh out;
  out.faces = mesh.faces;
  out.vertices = (mesh.vertices * T_to_from.linear().transpose()).rowwise() + T_to_from.translation().transpose();
  return out;
}

TriangleMesh merged(const std::vector<TriangleMesh>& meshes) {
  Eigen::Index nv = 0, nf = 0;
  for (const auto& m : meshes) {
    nv += m.vertices.rows();
    nf += m.faces.rows();
  }
  TriangleMesh out;
  out.vertices.resize(nv, 3);
  out.faces.resize(nf, 3);
  Eigen::Index v = 0, f = 0;
  for (const auto& m : meshes) {
    out.vertices.middleRows(v, m.vertices.rows()) = m.vertices;
    out.faces.middleRows(f, m.faces.rows()) = m.faces.array() + static_cast<int32_t>(v);
    v += m.vertices.rows();
    f += m.faces.rows();
  }
  return out;
}

}  // namespace closerange
