// Per-frame helpers of `closerange coverage` (closerange/coverage.hpp).
#include "bindings.hpp"
#include "convert.hpp"

#include <nanobind/ndarray.h>
#include <nanobind/stl/optional.h>
#include <nanobind/stl/tuple.h>
#include <nanobind/stl/vector.h>
#include <closerange/coverage.hpp>
#include <closerange/pipeline.hpp>

#include <array>
#include <optional>
#include <span>

namespace closerange::python {

void bind_coverage(nb::module_& m) {
  using Cells = nb::ndarray<nb::numpy, const int64_t, nb::ndim<1>, nb::c_contig, nb::device::cpu>;
  m.def(
      "coverage_reach_cells",
      [](const FrameResult& r) {
        std::vector<int64_t> cells;  // C(t)'s members (bits) in increasing order
        cells.reserve(r.reachable.count());
        r.reachable.for_each([&](std::size_t k) { cells.push_back(static_cast<int64_t>(k)); });
        const std::size_t n = cells.size();
        return to_numpy(std::move(cells), {n});
      },
      nb::arg("result"), "(n,) int64: the cells of C(t) of a frame, flat Lattice indices in increasing order");
  m.def(
      "coverage_reach_words",
      [](const FrameResult& r) {
        std::vector<uint64_t> words(r.reachable.words(), r.reachable.words() + r.reachable.word_count());
        const std::size_t n = words.size();
        return to_numpy(std::move(words), {n});
      },
      nb::arg("result"),
      "(ceil(cells / 64),) uint64: C(t) of a frame as bits, cell k at bit k % 64 of word k / 64 (the cells beyond "
      "the lattice 0): a 64 times shorter key of C(t) than its cells");
  using Values = nb::ndarray<nb::numpy, const double, nb::ndim<1>, nb::c_contig, nb::device::cpu>;
  m.def(
      "coverage_account",
      [](const FrameResult& r, Values d, double weight_length, double near) {
        coverage::FrameAccount a;
        {
          nb::gil_scoped_release release;
          a = coverage::account(r, std::span<const double>(d.data(), d.shape(0)), weight_length, near);
        }
        const std::size_t s = a.present.size(), u = a.unknown.size(), v = a.near_unknown.size();
        const auto unknown_d = to_numpy(std::move(a.unknown_d), {u});
        const auto near_d = to_numpy(std::move(a.near_unknown_d), {v});
        std::vector<int64_t> counts{a.reachable, a.observed, a.observed_2plus, a.robot_hidden};
        std::vector<double> sums{a.w_reachable, a.w_observed, a.w_observed_2plus, a.w_robot_hidden};
        std::vector<int64_t> per_sensor;
        std::vector<double> per_sensor_w;
        for (std::size_t i = 0; i < s; ++i) {
          per_sensor.insert(per_sensor.end(), {a.sensor_observed[i], a.sensor_unique[i]});
          per_sensor_w.insert(per_sensor_w.end(), {a.sensor_w_observed[i], a.sensor_w_unique[i]});
        }
        std::vector<bool> present(a.present.begin(), a.present.end());
        return std::make_tuple(to_numpy(std::move(counts), {4}), to_numpy(std::move(sums), {4}), std::move(present),
                               to_numpy(std::move(per_sensor), {s, 2}), to_numpy(std::move(per_sensor_w), {s, 2}),
                               to_numpy(std::move(a.unknown), {u}), to_numpy(std::move(a.near_unknown), {v}), unknown_d,
                               near_d);
      },
      nb::arg("result"), nb::arg("d"), nb::arg("weight_length"), nb::arg("near"),
      "One frame's classes on C(t) in one pass (coverage::account; needs a Monitor(coverage_sets=True) frame): "
      "((4,) int64 |C(t)|, observed, observed_2plus, robot_hidden; (4,) float64 the same weighted by "
      "1 / (1 + d / weight_length), summed as numpy sums them; [S] bool sensor has sets; (S, 2) int64 per sensor "
      "observed, unique; (S, 2) float64 the same weighted; (u,) int64 the unknown cells; (v,) int64 those with "
      "d <= near; (u,) and (v,) float64 their d). `d`: (|C(t)|,) float64 the cells' distances to the robot [m], in "
      "increasing cell order");
  m.def(
      "coverage_components",
      [](Cells cells, int64_t nx, int64_t ny, int64_t nz) {
        coverage::Components c;
        {
          nb::gil_scoped_release release;
          c = coverage::components(std::span<const int64_t>(cells.data(), cells.shape(0)), nx, ny, nz);
        }
        const std::size_t n = c.label.size(), k = c.size.size();
        return std::make_tuple(to_numpy(std::move(c.label), {n}), to_numpy(std::move(c.size), {k}));
      },
      nb::arg("cells"), nb::arg("nx"), nb::arg("ny"), nb::arg("nz"),
      "((n,) int32 component of each cell, (k,) int64 cells per component): the 6-connected components of "
      "`cells` (flat lattice indices, strictly increasing, x fastest), numbered by their first cell (scipy."
      "ndimage.label's order, its labels minus 1)");
  m.def(
      "coverage_blind_spots",
      [](Cells cells, const Lattice& lattice, std::size_t count) {
        const Vec3i dims = lattice.dims();
        const Vec3i lo = lattice.min_cell();
        const std::array<int64_t, 3> min_cell{lo.x(), lo.y(), lo.z()};
        const std::span<const int64_t> span(cells.data(), cells.shape(0));
        coverage::Components c;
        std::vector<coverage::Spot> spots;
        {
          nb::gil_scoped_release release;
          c = coverage::components(span, dims.x(), dims.y(), dims.z());
          spots = coverage::largest(c, span, dims.x(), dims.y(), min_cell, lattice.resolution(), count);
        }
        std::vector<int32_t> labels;
        std::vector<int64_t> sizes;
        std::vector<double> centroids;
        for (const coverage::Spot& s : spots) {
          labels.push_back(s.label);
          sizes.push_back(s.size);
          centroids.insert(centroids.end(), s.centroid.begin(), s.centroid.end());
        }
        const std::size_t n = c.label.size(), k = spots.size();
        return std::make_tuple(to_numpy(std::move(c.label), {n}), to_numpy(std::move(labels), {k}),
                               to_numpy(std::move(sizes), {k}), to_numpy(std::move(centroids), {k, 3}));
      },
      nb::arg("cells"), nb::arg("lattice"), nb::arg("count"),
      "((n,) int32 component of each cell, (k,) int32 components, (k,) int64 their sizes, (k, 3) float64 their "
      "centroids [m] in B): the `count` largest 6-connected components of `cells` (flat lattice indices, strictly "
      "increasing), largest first, ties by number (coverage_components)");
  nb::class_<coverage::RobotDistance>(m, "CoverageRobotDistance",
                                      "Each lattice cell's distance to the robot's collision surface, frame after "
                                      "frame (coverage::RobotDistance; docs/coverage.md)")
      .def(
          "__init__",
          [](coverage::RobotDistance* self, const Pipeline& pipeline, double tolerance, double weight_length) {
            std::vector<TriangleMesh> links;
            for (std::size_t j = 0; j < pipeline.robot().link_names().size(); ++j)
              links.push_back(pipeline.robot().collision_mesh(static_cast<int>(j)));
            new (self) coverage::RobotDistance(links, pipeline.lattice(), tolerance, weight_length);
          },
          nb::arg("pipeline"), nb::arg("tolerance"), nb::arg("weight_length"),
          "the pipeline's robot (its links' collision meshes) and lattice; a moving link's distance is reused while "
          "it moved ≤ tolerance · (weight_length + d)")
      .def(
          "distances",
          [](coverage::RobotDistance& self, const FrameResult& r, Cells cells) {
            std::vector<double> d;
            {
              nb::gil_scoped_release release;
              d = self.distances(r.robot_state.T_base_link, std::span<const int64_t>(cells.data(), cells.shape(0)));
            }
            const std::size_t n = d.size();
            return to_numpy(std::move(d), {n});
          },
          nb::arg("result"), nb::arg("cells"),
          "(n,) float64 d [m] of `cells` (flat lattice indices) at the frame's link poses; call it frame after frame")
      .def(
          "distances_at",
          [](coverage::RobotDistance& self, nb::ndarray<const double, nb::shape<-1, 4, 4>, nb::c_contig> poses,
             Cells cells) {
            std::vector<Isometry3> T;
            for (std::size_t j = 0; j < poses.shape(0); ++j) {
              Eigen::Matrix4d M;
              for (int r = 0; r < 4; ++r)
                for (int c = 0; c < 4; ++c) M(r, c) = poses(j, r, c);
              T.push_back(to_isometry(M, "poses"));
            }
            std::vector<double> d;
            {
              nb::gil_scoped_release release;
              d = self.distances(T, std::span<const int64_t>(cells.data(), cells.shape(0)));
            }
            const std::size_t n = d.size();
            return to_numpy(std::move(d), {n});
          },
          nb::arg("poses"), nb::arg("cells"),
          "distances with the links at `poses` ((L, 4, 4) T_base_link, link order), as `distances` at such a frame")
      .def_ro("static_searches", &coverage::RobotDistance::static_searches, "cells searched for the static links")
      .def_ro("moving_searches", &coverage::RobotDistance::moving_searches, "cells searched for the moving links");
  m.def(
      "coverage_sensor_poses",
      [](const FrameResult& r) {
        std::vector<std::optional<Matrix4>> out;
        for (const SensorView& s : r.sensors)
          out.push_back(s.rays ? std::optional<Matrix4>(to_matrix(s.T_base_sensor)) : std::nullopt);
        return out;
      },
      nb::arg("result"),
      "per sensor (config order): T_base_sensor (4, 4) of the frame it contributed (sensor_rays' third), or None");
}

}  // namespace closerange::python
