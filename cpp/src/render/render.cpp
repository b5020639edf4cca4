#include <closerange/render/render.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

namespace closerange::render {
namespace {

constexpr double kNearClip = 1e-6;  // m: triangles are clipped to z >= this before projection
constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();

void check_rays(int width, int height) {
  if (width <= 0 || height <= 0) {
    throw std::invalid_argument("render: the sensor model has no rays (" + std::to_string(width) + " x " +
                                std::to_string(height) + ")");
  }
}

void check_faces(const std::vector<TriangleMesh>& meshes) {
  for (std::size_t m = 0; m < meshes.size(); ++m) {
    const auto nv = meshes[m].vertices.rows();
    const auto& faces = meshes[m].faces;
    if (faces.size() == 0) continue;
    if (faces.minCoeff() < 0 || faces.maxCoeff() >= nv) {
      throw std::invalid_argument("mesh " + std::to_string(m) + ": a face index is outside [0, " + std::to_string(nv) +
                                  ")");
    }
    if (!meshes[m].vertices.allFinite()) {
      throw std::invalid_argument("mesh " + std::to_string(m) + ": a vertex is not finite");
    }
  }
}

//! ceil(x) for 0 <= x < 2^31 without a library call.
inline int ceil_nonnegative(double x) {
  const int i = static_cast<int>(x);
  return i + (i < x);
}

//! One edge of a convex polygon as the line u = u0 + (v − v0)·slope, computed from its end points
//! in a canonical order (the one with the smaller v first), so that the two triangles sharing an
//! edge compute the bit-identical boundary: a pixel centre on it is covered by at least one of them.
struct EdgeLine {
  double u0 = 0.0, v0 = 0.0, slope = 0.0;
  double at(int v) const { return u0 + (v - v0) * slope; }
};

//! Rasterises one convex polygon (projected vertices, counter- or clockwise) into the z-buffer.
//! Per row, the covered pixel centres are the span between the polygon's left and right edges;
//! inverse depth is affine in (u, v): 1/z = wu·u + wv·v + w0 (the triangle's plane).
struct Rasteriser {
  const sensor::DepthCamera& camera;
  std::vector<float>& depth;
  std::vector<int32_t>& mesh_id;

  //! `plane(wu, wv, w0)` gives the inverse-depth plane; called only when some pixel centre may be covered.
  //! `n` (3 or 4) is a template argument: the edge loops unroll and `(i + 1) % n` is a constant.
  template <int n, class Plane>
  void polygon(const std::array<Eigen::Vector2d, 4>& q, Plane&& plane, int32_t id) {
    double umin = q[0].x(), umax = umin, vmin = q[0].y(), vmax = vmin;
    for (int i = 1; i < n; ++i) {
      umin = std::min(umin, q[i].x());
      umax = std::max(umax, q[i].x());
      vmin = std::min(vmin, q[i].y());
      vmax = std::max(vmax, q[i].y());
    }
    if (!(umax >= 0.0 && vmax >= 0.0 && umin <= camera.width - 1 && vmin <= camera.height - 1)) return;
    // Clamped in double first: near-plane vertices project far outside the image.
    const int v_first = ceil_nonnegative(std::max(0.0, vmin));
    const int v_last = static_cast<int>(std::min(camera.height - 1.0, vmax));  // floor: the value is >= 0
    const double u_first = ceil_nonnegative(std::max(0.0, umin));
    const double u_last = static_cast<int>(std::min(camera.width - 1.0, umax));
    if (v_first > v_last || u_first > u_last) return;
    // Signed area gives the orientation: with it, each edge bounds the span from the left or the right.
    double area = 0.0;
    for (int i = 0; i < n; ++i) area += q[i].x() * q[(i + 1) % n].y() - q[(i + 1) % n].x() * q[i].y();
    if (area == 0.0) return;
    double wu = 0.0, wv = 0.0, w0 = 0.0;
    if (!plane(wu, wv, w0)) return;
    // A horizontal edge of a convex polygon lies on its top or bottom row: the row range bounds it.
    std::array<EdgeLine, n> left, right;
    int n_left = 0, n_right = 0;
    for (int i = 0; i < n; ++i) {
      const auto& a = q[i];
      const auto& b = q[(i + 1) % n];
      if (a.y() == b.y()) continue;
      const auto& [p, r] = a.y() < b.y() ? std::pair{a, b} : std::pair{b, a};
      const EdgeLine line{p.x(), p.y(), (r.x() - p.x()) / (r.y() - p.y())};
      if (!std::isfinite(line.slope)) continue;  // horizontal to within a denormal: as horizontal
      // Interior on the left of a → b when the polygon turns counter-clockwise (area > 0).
      if ((b.y() > a.y()) == (area > 0.0)) {
        right[n_right++] = line;
      } else {
        left[n_left++] = line;
      }
    }
    const int width = camera.width;
    for (int v = v_first; v <= v_last; ++v) {
      double lo = u_first, hi = u_last;
      for (int i = 0; i < n_left; ++i) lo = std::max(lo, left[i].at(v));
      for (int i = 0; i < n_right; ++i) hi = std::min(hi, right[i].at(v));
      if (!(lo <= hi)) continue;
      const int ua = ceil_nonnegative(lo), ub = static_cast<int>(hi);  // 0 <= lo <= hi < width
      float* d = depth.data() + static_cast<std::size_t>(v) * width;
      int32_t* id_row = mesh_id.data() + static_cast<std::size_t>(v) * width;
      const double w_row = wv * v + w0;
      for (int u = ua; u <= ub; ++u) {
        const double w = wu * u + w_row;
        if (!(w > 0.0)) continue;
        const auto z = static_cast<float>(1.0 / w);
        if (!(d[u] <= z)) {  // NaN (empty) or farther
          d[u] = z;
          id_row[u] = id;
        }
      }
    }
  }
};

void render_camera(const sensor::DepthCamera& camera, const std::vector<TriangleMesh>& meshes, Rendering& out) {
  check_rays(camera.width, camera.height);
  check_faces(meshes);
  if (!(camera.fx > 0.0 && camera.fy > 0.0)) throw std::invalid_argument("render: camera fx and fy must be > 0");
  const auto n = static_cast<std::size_t>(camera.width) * camera.height;
  out.range.width = camera.width;
  out.range.height = camera.height;
  out.range.value.assign(n, kNaN);
  out.mesh_id.assign(n, -1);
  Rasteriser raster{camera, out.range.value, out.mesh_id};
  const double fx = camera.fx, fy = camera.fy, cx = camera.cx, cy = camera.cy;
  const double inv_fx = 1.0 / fx, inv_fy = 1.0 / fy, cx_fx = cx / fx, cy_fy = cy / fy;
  std::vector<Eigen::Vector2d> uv;
  std::vector<uint8_t> in_front;
  for (std::size_t m = 0; m < meshes.size(); ++m) {
    const auto& mesh = meshes[m];
    const auto nv = mesh.vertices.rows();
    uv.resize(nv);
    in_front.resize(nv);
    for (Eigen::Index i = 0; i < nv; ++i) {
      const double z = mesh.vertices(i, 2);
      in_front[i] = z >= kNearClip;
      if (in_front[i]) uv[i] = {fx * mesh.vertices(i, 0) / z + cx, fy * mesh.vertices(i, 1) / z + cy};
    }
    for (Eigen::Index f = 0; f < mesh.faces.rows(); ++f) {
      const int32_t i0 = mesh.faces(f, 0), i1 = mesh.faces(f, 1), i2 = mesh.faces(f, 2);
      if (in_front[i0] && in_front[i1] && in_front[i2]) {
        // No pixel centre inside the bounding box: nothing to do (most sub-pixel triangles).
        const double umin = std::min({uv[i0].x(), uv[i1].x(), uv[i2].x()});
        const double umax = std::max({uv[i0].x(), uv[i1].x(), uv[i2].x()});
        const double vmin = std::min({uv[i0].y(), uv[i1].y(), uv[i2].y()});
        const double vmax = std::max({uv[i0].y(), uv[i1].y(), uv[i2].y()});
        if (umax < 0.0 || vmax < 0.0 || umin > camera.width - 1 || vmin > camera.height - 1) continue;
        if (ceil_nonnegative(std::max(0.0, umin)) > static_cast<int>(std::min(camera.width - 1.0, umax)) ||
            ceil_nonnegative(std::max(0.0, vmin)) > static_cast<int>(std::min(camera.height - 1.0, vmax)))
          continue;
      }
      const Vec3 p0 = mesh.vertices.row(i0).transpose();
      const Vec3 p1 = mesh.vertices.row(i1).transpose();
      const Vec3 p2 = mesh.vertices.row(i2).transpose();
      const bool in0 = p0.z() >= kNearClip, in1 = p1.z() >= kNearClip, in2 = p2.z() >= kNearClip;
      if (!in0 && !in1 && !in2) continue;
      // Plane n·p = h; along pixel ray z·((u − cx)/fx, (v − cy)/fy, 1): 1/z = (n·ray)/h.
      auto plane = [&](double& wu, double& wv, double& w0) {
        const Vec3 normal = (p1 - p0).cross(p2 - p0);
        const double h = normal.dot(p0);
        if (!(h * h > 1e-28 * normal.squaredNorm())) return false;  // |h| <= 1e-14·|n|: seen edge-on (or degenerate)
        const double inv_h = 1.0 / h;                               // one division per triangle; the rest are products
        wu = normal.x() * inv_fx * inv_h;
        wv = normal.y() * inv_fy * inv_h;
        w0 = (normal.z() - normal.x() * cx_fx - normal.y() * cy_fy) * inv_h;
        return true;
      };
      std::array<Eigen::Vector2d, 4> q;
      int count = 0;
      if (in0 && in1 && in2) {
        q[0] = uv[i0];
        q[1] = uv[i1];
        q[2] = uv[i2];
        count = 3;
      } else {
        // Sutherland–Hodgman against z >= kNearClip: a triangle gives at most a quadrilateral.
        const std::array<Vec3, 3> p{p0, p1, p2};
        const std::array<bool, 3> in{in0, in1, in2};
        for (int k = 0; k < 3; ++k) {
          const Vec3& a = p[k];
          const Vec3& b = p[(k + 1) % 3];
          if (in[k]) q[count++] = {fx * a.x() / a.z() + cx, fy * a.y() / a.z() + cy};
          if (in[k] != in[(k + 1) % 3]) {
            // From the vertex in front, whichever way round this triangle has the edge: the
            // triangle on its other side clips it at the bit-identical point (watertight).
            const Vec3& front = in[k] ? a : b;
            const Vec3& behind = in[k] ? b : a;
            const double t = (kNearClip - front.z()) / (behind.z() - front.z());
            const Vec3 c = front + t * (behind - front);
            q[count++] = {fx * c.x() / kNearClip + cx, fy * c.y() / kNearClip + cy};
          }
        }
      }
      if (count == 3) {
        raster.polygon<3>(q, plane, static_cast<int32_t>(m));
      } else {
        raster.polygon<4>(q, plane, static_cast<int32_t>(m));
      }
    }
  }
}

template <class Model>
Rendering cast_all(const Model& model, const RayCaster& caster) {
  const int width = model.width_rays(), height = model.height_rays();
  check_rays(width, height);
  Rendering out;
  out.range.width = width;
  out.range.height = height;
  out.range.value.assign(static_cast<std::size_t>(width) * height, kNaN);
  out.mesh_id.assign(out.range.value.size(), -1);
  constexpr bool kCamera = std::is_same_v<Model, sensor::DepthCamera>;
  for (int v = 0; v < height; ++v)
    for (int u = 0; u < width; ++u) {
      const Vec3 ray = model.ray(u, v);
      const double norm = ray.norm();
      const auto hit = caster.cast(Vec3::Zero(), ray / norm, std::numeric_limits<double>::infinity());
      if (!hit) continue;
      const std::size_t i = static_cast<std::size_t>(v) * width + u;
      // A camera stores z-depth: the ray has z = 1, so z = distance / |ray|.
      out.range.value[i] = static_cast<float>(kCamera ? hit->distance / norm : hit->distance);
      out.mesh_id[i] = hit->mesh;
    }
  return out;
}

}  // namespace

Rendering render(const sensor::SensorModel& model, const std::vector<TriangleMesh>& meshes_sensor) {
  Rendering out;
  render(model, meshes_sensor, out);
  return out;
}

void render(const sensor::SensorModel& model, const std::vector<TriangleMesh>& meshes_sensor, Rendering& out) {
  if (const auto* camera = std::get_if<sensor::DepthCamera>(&model)) {
    render_camera(*camera, meshes_sensor, out);
    return;
  }
  const RayCaster caster(meshes_sensor);
  out = render(model, caster);
}

Rendering render(const sensor::SensorModel& model, const RayCaster& caster_sensor) {
  return std::visit([&](const auto& m) { return cast_all(m, caster_sensor); }, model);
}

}  // namespace closerange::render
