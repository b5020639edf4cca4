//! The general sampled sweep of a shape about or along any joint (docs/reachability.md (b)–(d)).
#include "sweep.hpp"

namespace closerange::reach::detail {

//! Sweeps a shape through the joint's interval into the output grid (SPEC §1.2; see docs/reachability.md (b)).
void sweep_shape(WorkGrid& grid, const Sweep& j, const Shape& shape, float time, double step, double time_step) {
  // Times are floored to whole time steps (still lower bounds): equal neighbours need no sweep.
  auto level = [time_step](double t) { return time_step > 0.0 ? std::floor(t / time_step) * time_step : t; };
  const double len = j.upper - j.lower;
  const double half = grid.half();
  Vec3i fixed(-1, -1, -1);
  if (j.prismatic) {
    if (shape.cube && j.aligned >= 0) {
      for (int a = 0; a < 3; ++a) {
        if (a != j.aligned) fixed[a] = shape.cell[a];
      }
    }
    const int n = std::max(1, static_cast<int>(std::ceil(len / step)));
    const double piece = len / n;
    const Vec3 abs_axis = j.axis.cwiseAbs();
    const Vec3 e = (shape.cube ? Vec3::Constant(half) : Vec3::Constant(shape.radius)) + abs_axis * (0.5 * piece);
    const double radius = shape.radius + 0.5 * piece;
    for (int k = 0; k < n; ++k) {
      const double lo = j.lower + k * piece, hi = lo + piece;
      const double t = std::max(static_cast<double>(time), piece_time(lo, hi, j.inv_velocity));
      grid.mark(shape.centre + (0.5 * (lo + hi)) * j.axis, e, radius, fixed, time_down(level(t)));
    }
    return;
  }
  // Revolute.
  if (shape.cube && j.aligned >= 0) fixed[j.aligned] = shape.cell[j.aligned];
  const Vec3 w = shape.centre - j.origin;
  const double along = w.dot(j.axis);
  const Vec3 radial = w - along * j.axis;
  const Vec3 perp = j.axis.cross(radial);
  const Vec3 foot = j.origin + along * j.axis;
  const double rho = radial.norm();
  // A point of the shape is at most this far from the axis.
  const double rho_shape = rho + (shape.cube ? shape.radius : 0.0);
  const int n = std::max(1, static_cast<int>(std::ceil(len * rho_shape / step)));
  const double piece = len / n;
  const double disp = 0.5 * piece * rho_shape;  // largest displacement of a shape point within a piece
  const Vec3 disp_axis = (Vec3::Ones() - j.axis.cwiseAbs2()).cwiseMax(0.0).cwiseSqrt() * disp;
  const double radius = shape.radius + 0.5 * piece * rho;
  const double cp = std::cos(piece), sp = std::sin(piece);
  double c = std::cos(j.lower + 0.5 * piece), s = std::sin(j.lower + 0.5 * piece);
  const Vec3& u = j.axis;
  for (int k = 0; k < n; ++k) {
    const double lo = j.lower + k * piece, hi = lo + piece;
    const double t = std::max(static_cast<double>(time), piece_time(lo, hi, j.inv_velocity));
    const Vec3 centre = foot + c * radial + s * perp;
    Vec3 e;
    if (shape.cube) {
      // Bounding box of the cube turned by the piece's midpoint angle: R = c·I + s·[u]× + (1 − c)·u·uᵀ.
      // Row sums of |R| in scalars (the same sums in the same order as R.cwiseAbs().rowwise().sum()).
      const double oc = 1.0 - c;
      const double ux = u.x(), uy = u.y(), uz = u.z();
      e.x() = (std::abs(c + oc * ux * ux) + std::abs(oc * ux * uy - s * uz) + std::abs(oc * ux * uz + s * uy)) * half;
      e.y() = (std::abs(oc * uy * ux + s * uz) + std::abs(c + oc * uy * uy) + std::abs(oc * uy * uz - s * ux)) * half;
      e.z() = (std::abs(oc * uz * ux - s * uy) + std::abs(oc * uz * uy + s * ux) + std::abs(c + oc * uz * uz)) * half;
      e += disp_axis;
    } else {
      e = Vec3::Constant(shape.radius) + disp_axis;
    }
    grid.mark(centre, e, radius, fixed, time_down(level(t)));
    const double c2 = c * cp - s * sp;
    s = s * cp + c * sp;
    c = c2;
  }
}

}  // namespace closerange::reach::detail
