//! Benchmarks of the fuse, map and dist stages on a synthetic frame of the default setup's size
//! (box 5 × 5 × 2.2 m): four sensors, a reachable ball, a person-sized obstacle with its shadow.
#include <closerange/dist/min_distance.hpp>
#include <closerange/dist/separation.hpp>
#include <closerange/fuse/fusion.hpp>
#include <closerange/map/obstacle_octree.hpp>

#include <closerange/pipeline.hpp>

#if __has_include(<valgrind/callgrind.h>)
#include <valgrind/callgrind.h>  // a dump per replayed frame under callgrind (a no-op otherwise)
#define CLOSERANGE_DUMP_FRAME() CALLGRIND_DUMP_STATS
#else
#define CLOSERANGE_DUMP_FRAME()
#endif

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <fstream>
#include <functional>
#include <limits>
#include <memory>
#include <optional>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

namespace {

using namespace closerange;

// Thread CPU time: the machine is shared, so wall time would measure the neighbours.
double cpu_ms() {
  timespec ts;
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) * 1e3 + static_cast<double>(ts.tv_nsec) * 1e-6;
}

double median_ms(int repeats, const std::function<void()>& run) {
  std::vector<double> t;
  for (int k = 0; k < repeats; ++k) {
    const double a = cpu_ms();
    run();
    t.push_back(cpu_ms() - a);
  }
  std::sort(t.begin(), t.end());
  return t[t.size() / 2];
}

struct Frame {
  Lattice lattice;
  VoxelMask C;
  std::vector<VoxelMask> P, O, F;
};

Frame make_frame(double r) {
  Frame f{Lattice(r, Box{Vec3(-2.5, -2.5, 0.0), Vec3(2.5, 2.5, 2.2)}), {}, {}, {}, {}};
  const std::size_t n = f.lattice.size();
  f.C.assign(n, 0);
  const Vec3 person(0.9, 0.6, 0.9);
  const std::array<Vec3, 4> sensors = {Vec3(0.3, 0.3, 1.3), Vec3(0.3, -0.3, 1.3), Vec3(0.6, 0.35, 0.15),
                                       Vec3(-0.6, -0.35, 0.15)};
  for (int s = 0; s < 4; ++s) {
    f.P.emplace_back(n, 0);
    f.O.emplace_back(n, 0);
    f.F.emplace_back(n, 0);
  }
  for (std::size_t k = 0; k < n; ++k) {
    const Vec3 c = f.lattice.centre(f.lattice.cell(k));
    if ((c - Vec3(0, 0, 0.8)).norm() < 1.4) f.C[k] = 1;
    for (int s = 0; s < 4; ++s) {
      const Vec3 ray = c - sensors[s];
      const Vec3 to_person = person - sensors[s];
      const double along = ray.dot(to_person.normalized());
      const double off = (ray - along * to_person.normalized()).norm();
      const bool in_view = along > 0.2 && off < 0.8 * along;
      if (!in_view) continue;
      const bool behind = along >= to_person.norm() - 0.15 && off < 0.25 * along / to_person.norm();
      if (behind) {
        f.O[s][k] = 1;
        if (along < to_person.norm() + 0.1) f.P[s][k] = 1;
      } else {
        f.F[s][k] = 1;
      }
    }
  }
  return f;
}

// A robot of 8 links: spheres of about 300 triangles, 462 sample points in all.
dist::RobotGeometry make_robot() {
  dist::RobotGeometry robot;
  std::mt19937 rng(1);
  std::vector<Vec3> samples;
  for (int l = 0; l < 8; ++l) {
    const Vec3 centre(0.1 * l - 0.3, 0.05 * l, 0.4 + 0.12 * l);
    const double radius = 0.08;
    const int rings = 12, segments = 14;
    TriangleMesh mesh;
    mesh.vertices.resize((rings + 1) * segments, 3);
    for (int i = 0; i <= rings; ++i)
      for (int j = 0; j < segments; ++j) {
        const double th = M_PI * i / rings, ph = 2 * M_PI * j / segments;
        mesh.vertices.row(i * segments + j) =
            (centre + radius * Vec3(std::sin(th) * std::cos(ph), std::sin(th) * std::sin(ph), std::cos(th)))
                .transpose();
      }
    mesh.faces.resize(2 * rings * segments, 3);
    int f = 0;
    for (int i = 0; i < rings; ++i)
      for (int j = 0; j < segments; ++j) {
        const int a = i * segments + j, b = i * segments + (j + 1) % segments, c = a + segments, d = b + segments;
        mesh.faces.row(f++) << a, b, d;
        mesh.faces.row(f++) << a, d, c;
      }
    for (int k = 0; k < (l < 6 ? 58 : 57); ++k) {
      samples.push_back(mesh.vertices.row(static_cast<Eigen::Index>(rng() % mesh.vertices.rows())).transpose());
      robot.link_of_point.push_back(l);
    }
    robot.link_meshes_base.push_back(mesh);
    robot.link_names.push_back("link" + std::to_string(l));
  }
  robot.sample_points_base.resize(static_cast<Eigen::Index>(samples.size()), 3);
  for (std::size_t i = 0; i < samples.size(); ++i)
    robot.sample_points_base.row(static_cast<Eigen::Index>(i)) = samples[i].transpose();
  return robot;
}

// ---------------------------------------------------------------- recorded frames (bench/dist_frames.py)
// The file: int32 frames, float64 resolution, box min[3], max[3]; per frame float64 stamp, then O(t), F(t),
// C(t) each as int64 bytes + bytes (bit k of byte k/8 = cell k, Lattice::index order), int32 N sample
// points, float64 (N, 3), int32 (N,) link of each, int32 L meshes, per mesh int32 V, F, float64 (V, 3),
// int32 (F, 3) — little-endian.
struct RecordedFrame {
  double stamp = 0.0;
  fuse::CellBits obstacle, free, reachable;
  dist::RobotGeometry robot;
};

template <class T>
T read_value(std::ifstream& in) {
  T value;
  in.read(reinterpret_cast<char*>(&value), sizeof(T));
  if (!in) throw std::runtime_error("dist frames: the file ends early");
  return value;
}

fuse::CellBits read_bits(std::ifstream& in, std::size_t cells) {
  fuse::CellBits bits(cells);
  const auto bytes = read_value<int64_t>(in);
  if (static_cast<std::size_t>(bytes) != (cells + 7) / 8) throw std::runtime_error("dist frames: wrong set size");
  in.read(reinterpret_cast<char*>(bits.words()), bytes);  // little-endian words: byte order = cell order
  return bits;
}

std::vector<RecordedFrame> read_frames(const char* path, std::optional<Lattice>& lattice) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error(std::string("dist frames: cannot open ") + path);
  const auto count = read_value<int32_t>(in);
  const auto r = read_value<double>(in);
  Vec3 lo, hi;
  for (int a = 0; a < 3; ++a) lo[a] = read_value<double>(in);
  for (int a = 0; a < 3; ++a) hi[a] = read_value<double>(in);
  lattice.emplace(r, Box{lo, hi});
  std::vector<RecordedFrame> frames(static_cast<std::size_t>(count));
  for (RecordedFrame& f : frames) {
    f.stamp = read_value<double>(in);
    f.obstacle = read_bits(in, lattice->size());
    f.free = read_bits(in, lattice->size());
    f.reachable = read_bits(in, lattice->size());
    const auto n = read_value<int32_t>(in);
    f.robot.sample_points_base.resize(n, 3);
    in.read(reinterpret_cast<char*>(f.robot.sample_points_base.data()), static_cast<std::streamsize>(n) * 24);
    f.robot.link_of_point.resize(static_cast<std::size_t>(n));
    in.read(reinterpret_cast<char*>(f.robot.link_of_point.data()), static_cast<std::streamsize>(n) * 4);
    const auto links = read_value<int32_t>(in);
    for (int l = 0; l < links; ++l) {
      TriangleMesh mesh;
      const auto v = read_value<int32_t>(in), nf = read_value<int32_t>(in);
      mesh.vertices.resize(v, 3);
      mesh.faces.resize(nf, 3);
      in.read(reinterpret_cast<char*>(mesh.vertices.data()), static_cast<std::streamsize>(v) * 24);
      in.read(reinterpret_cast<char*>(mesh.faces.data()), static_cast<std::streamsize>(nf) * 12);
      f.robot.link_meshes_base.push_back(std::move(mesh));
    }
    if (!in) throw std::runtime_error("dist frames: the file ends early");
  }
  return frames;
}

struct ReplayOut {
  dist::DistanceResult distance;
  std::optional<double> unseen;
  std::size_t octree_nodes = 0;
};

// Each stage not inlined, so that callgrind shows it apart (one dump per frame: --dump-after=replay_frame).
[[gnu::noinline]] std::size_t replay_octree(const Lattice& lattice, const RecordedFrame& f,
                                            const fuse::CellWindow& window) {
  const map::ObstacleOctree tree(lattice, map::OctreeBits{&f.obstacle, &f.free, &window});
  return tree.num_nodes();
}

[[gnu::noinline]] void replay_distance(const Lattice& lattice, const RecordedFrame& f, const fuse::CellWindow& window,
                                       fuse::CellBits& scratch, ReplayOut& out) {
  const dist::ObstacleIndex index(lattice, f.obstacle, window);
  out.distance = dist::min_distance(f.robot, index);
  out.unseen = Pipeline::unseen_bound(lattice, f.robot, f.reachable, f.free, window, scratch);
}

[[gnu::noinline]] void replay_frame(const Lattice& lattice, const RecordedFrame& f, fuse::CellBits& scratch,
                                    ReplayOut& out, double& octree_ms, double& distance_ms) {
  const fuse::CellWindow window = fuse::bits_window(lattice, f.reachable, nullptr, fuse::CellWindow::all(lattice));
  double t = cpu_ms();
  out.octree_nodes = replay_octree(lattice, f, window);
  octree_ms = cpu_ms() - t;
  t = cpu_ms();
  replay_distance(lattice, f, window, scratch, out);
  distance_ms = cpu_ms() - t;
}

std::string opt(const std::optional<double>& v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.17g", v.value_or(-1.0));
  return buf;
}
std::string opt(const std::optional<Vec3>& v) {
  if (!v) return "-";
  char buf[96];
  std::snprintf(buf, sizeof buf, "%.17g,%.17g,%.17g", v->x(), v->y(), v->z());
  return buf;
}

// Replays the recorded frames: per frame the octree's and the distance stage's thread CPU time, and every
// result in full precision (to compare two builds line by line); then medians and maxima.
void replay_dist_frames(const char* path) {
  std::optional<Lattice> lattice;
  const std::vector<RecordedFrame> frames = read_frames(path, lattice);
  const char* rounds_env = std::getenv("CLOSERANGE_DIST_ROUNDS");
  const int rounds = rounds_env ? std::max(1, std::atoi(rounds_env)) : 1;
  std::printf("recorded frames %s: %zu frames at r = %.3f m, %d round(s)\n", path, frames.size(), lattice->resolution(),
              rounds);
  fuse::CellBits scratch;
  std::vector<double> octree_ms, distance_ms;
  for (int round = 0; round < rounds; ++round) {
    for (std::size_t k = 0; k < frames.size(); ++k) {
      ReplayOut out;
      double o = 0.0, d = 0.0;
      replay_frame(*lattice, frames[k], scratch, out, o, d);
      CLOSERANGE_DUMP_FRAME();
      octree_ms.push_back(o);
      distance_ms.push_back(d);
      if (round > 0) continue;
      const dist::DistanceResult& r = out.distance;
      std::printf(
          "  frame %zu t=%.3f octree %.3f ms (%zu nodes) distance %.3f ms | d %s %s %s link %d | bound %s %s %s "
          "link %d | unseen %s\n",
          k, frames[k].stamp, o, out.octree_nodes, d, opt(r.min_distance).c_str(), opt(r.robot_point).c_str(),
          opt(r.obstacle_point).c_str(), r.link.value_or(-1), opt(r.min_distance_bound).c_str(),
          opt(r.bound_robot_point).c_str(), opt(r.bound_obstacle_point).c_str(), r.bound_link.value_or(-1),
          opt(out.unseen).c_str());
    }
  }
  auto stats = [](std::vector<double> v) {
    std::sort(v.begin(), v.end());
    return std::make_pair(v[v.size() / 2], v.back());
  };
  const auto [o50, omax] = stats(octree_ms);
  const auto [d50, dmax] = stats(distance_ms);
  std::printf("  octree p50 %.3f max %.3f ms | distance p50 %.3f max %.3f ms (thread CPU)\n", o50, omax, d50, dmax);
}

}  // namespace

void bench_dist() {
  if (const char* frames = std::getenv("CLOSERANGE_DIST_FRAMES")) {  // recorded frames instead of the synthetic one
    replay_dist_frames(frames);
    return;
  }
  std::printf("fuse / map / dist (medians of thread CPU time)\n");
  const dist::RobotGeometry robot = make_robot();
  for (double r : {0.10, 0.05, 0.02}) {
    const Frame f = make_frame(r);
    std::vector<fuse::SensorSetsView> views;
    for (int s = 0; s < 4; ++s) views.push_back({"s" + std::to_string(s), &f.P[s], &f.O[s], &f.F[s], false});
    fuse::FusionResult fused;
    const int reps = r < 0.03 ? 5 : 21;
    const double t_fuse = median_ms(reps, [&] { fuse::fuse_into(f.lattice, f.C, views, {}, fused); });
    const double t_octree = median_ms(reps, [&] {
      map::ObstacleOctree tree(f.lattice, {&fused.obstacle, &fused.free});
    });
    const map::ObstacleOctree tree(f.lattice, {&fused.obstacle, &fused.free});
    const double t_octree_ref = median_ms(r < 0.03 ? 1 : 3, [&] {
      map::build_octree_reference(f.lattice, {&fused.obstacle, &fused.free});
    });
    std::unique_ptr<dist::ObstacleIndex> index;
    const double t_index =
        median_ms(reps, [&] { index = std::make_unique<dist::ObstacleIndex>(f.lattice, fused.obstacle); });
    dist::DistanceResult res;
    const double t_centres = median_ms(reps, [&] { res = dist::min_distance(robot, *index, {false}); });
    const double t_bound = median_ms(reps, [&] { res = dist::min_distance(robot, *index, {true}); });
    std::printf(
        "  r=%.2f m: %zu cells, C %zu, O %zu (measured %zu), F %zu | fuse %.3f ms | octree %.3f ms (%zu nodes; "
        "OctoMap setNodeValue+prune %.1f ms) | index %.3f ms (%zu boundary) | distance %zu pts: centres %.3f ms, "
        "+bound %.3f ms (d=%.3f, bound=%.3f)\n",
        r, f.lattice.size(), fused.reachable_voxels, fused.obstacle_voxels, fused.measured_voxels, fused.free_voxels,
        t_fuse, t_octree, tree.num_nodes(), t_octree_ref, t_index, index->boundary_voxels(),
        static_cast<std::size_t>(robot.sample_points_base.rows()), t_centres, t_bound, res.min_distance.value_or(-1),
        res.min_distance_bound.value_or(-1));
    // The pipeline's per-frame path side by side with the whole-box one: the kept fusion restricted to
    // C(t), the octree and the index, each visiting only C's bounding window (a joint-only frame).
    const fuse::CellWindow window = fuse::bounding_window(f.lattice, f.C);
    fuse::PackedFusion packed;
    const double t_packed = median_ms(reps, [&] { fuse::fuse_packed_into(f.lattice, f.C, views, {}, packed); });
    fuse::FusionResult narrowed;
    const double t_restricted_box = median_ms(reps, [&] { narrowed = fuse::restricted(fused, f.C); });
    const double t_restricted = median_ms(reps, [&] { narrowed = fuse::restricted(f.lattice, packed, f.C, window); });
    const double t_octree_window = median_ms(reps, [&] {
      map::ObstacleOctree windowed(f.lattice, {&narrowed.obstacle, &narrowed.free, &window});
    });
    const double t_index_window =
        median_ms(reps, [&] { index = std::make_unique<dist::ObstacleIndex>(f.lattice, narrowed.obstacle, window); });
    // The pipeline's own path: bit sets (FusedBits) into the tree and the index, within C's window.
    const fuse::CellBits obstacle_bits = fuse::pack(narrowed.obstacle), free_bits = fuse::pack(narrowed.free);
    const double t_octree_bits = median_ms(reps, [&] {
      map::ObstacleOctree from_bits(f.lattice, map::OctreeBits{&obstacle_bits, &free_bits, &window});
    });
    std::shared_ptr<const dist::ObstacleIndex> bits_index;
    const double t_index_bits =
        median_ms(reps, [&] { bits_index = std::make_shared<dist::ObstacleIndex>(f.lattice, obstacle_bits, window); });
    std::printf(
        "           C's window %zu cells: fuse packed %.3f ms | restricted %.3f ms (whole box %.3f ms) | octree "
        "%.3f ms | index %.3f ms | from bits: octree %.3f ms, index %.3f ms\n",
        window.size(), t_packed, t_restricted, t_restricted_box, t_octree_window, t_index_window, t_octree_bits,
        t_index_bits);
  }
}
