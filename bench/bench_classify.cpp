//! Per-sensor sets: projection vs per-ray traversal (computeRayKeys), side by side on the same frames.
//! Scene: the default box of SPEC §3.1, a Kinect-class camera 640×480 and a 541-beam laser scanner looking
//! at a person-sized box, a pillar and a wall; medians of repeated runs on one core.
#include <closerange/classify/projection.hpp>
#include <closerange/classify/ray_traversal.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <functional>
#include <limits>
#include <optional>
#include <string>
#include <vector>

namespace {

using namespace closerange;

struct Shape {
  Box box;
  filter::RayLabel label;
};

filter::LabelledRays cast(const sensor::Sensor& s, const Isometry3& T, const std::vector<Shape>& scene) {
  const int w = std::visit([](const auto& m) { return m.width_rays(); }, s.model);
  const int h = std::visit([](const auto& m) { return m.height_rays(); }, s.model);
  filter::LabelledRays rays;
  rays.range = {w, h, std::vector<float>(std::size_t(w) * h, std::numeric_limits<float>::quiet_NaN())};
  rays.label.assign(std::size_t(w) * h, filter::RayLabel::none);
  for (int v = 0; v < h; ++v)
    for (int u = 0; u < w; ++u) {
      const Vec3 d = T.linear() * std::visit([&](const auto& m) { return m.ray(u, v); }, s.model);
      const Vec3 o = T.translation();
      double best = std::numeric_limits<double>::infinity();
      filter::RayLabel label = filter::RayLabel::none;
      for (const Shape& sh : scene) {
        double t0 = 0, t1 = best;
        bool ok = true;
        for (int a = 0; a < 3 && ok; ++a) {
          if (d[a] == 0) {
            ok = o[a] >= sh.box.min[a] && o[a] <= sh.box.max[a];
            continue;
          }
          double ta = (sh.box.min[a] - o[a]) / d[a], tb = (sh.box.max[a] - o[a]) / d[a];
          if (ta > tb) std::swap(ta, tb);
          t0 = std::max(t0, ta), t1 = std::min(t1, tb), ok = t0 <= t1;
        }
        if (ok && t0 < best) best = t0, label = sh.label;
      }
      if (best <= sensor::range_max(s.model)) {
        rays.range.value[std::size_t(v) * w + u] = float(best);
        rays.label[std::size_t(v) * w + u] = label;
      }
    }
  return rays;
}

//! CPU time of this thread [ms]: the machine is shared, so wall time would count other processes' turns.
double thread_ms() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) * 1e3 + static_cast<double>(ts.tv_nsec) * 1e-6;
}

struct Stats {
  double median = 0, p95 = 0, max = 0;
};

Stats time_ms(const std::function<void()>& f, int runs) {
  std::vector<double> t;
  for (int i = 0; i < runs; ++i) {
    const double a = thread_ms();
    f();
    t.push_back(thread_ms() - a);
  }
  std::sort(t.begin(), t.end());
  const std::size_t p95 =
      std::min(t.size() - 1, static_cast<std::size_t>(std::ceil(0.95 * static_cast<double>(t.size()))) - 1);
  return {t[t.size() / 2], t[p95], t.back()};
}

double median_ms(const std::function<void()>& f, int runs) { return time_ms(f, runs).median; }

struct Scene {
  Box bounds{Vec3(-2.5, -2.5, 0.0), Vec3(2.5, 2.5, 2.2)};
  std::vector<Shape> shapes = {
      {Box{Vec3(1.2, 0.4, 0.0), Vec3(1.6, 0.9, 1.8)}, filter::RayLabel::obstacle},      // a person
      {Box{Vec3(-1.8, -1.5, 0.0), Vec3(-1.5, -1.2, 2.0)}, filter::RayLabel::obstacle},  // a pillar
      {Box{Vec3(0.2, -0.3, 0.6), Vec3(0.6, 0.1, 1.2)}, filter::RayLabel::robot},        // the arm
      {Box{Vec3(3.0, -10, -1), Vec3(3.5, 10, 5)}, filter::RayLabel::obstacle},          // a wall
      {Box{Vec3(-10, -10, -1), Vec3(10, 10, 0.0)}, filter::RayLabel::floor},            // the floor
  };
  std::vector<std::pair<sensor::Sensor, Isometry3>> sensors;
};

Scene make_scene() {
  Scene scene;
  sensor::Sensor camera;
  camera.name = "kinect";
  camera.model = sensor::DepthCamera::from_fov(640, 480, 57.0 * M_PI / 180, 43.0 * M_PI / 180, 0.6, 7.0);
  camera.noise = {0.0, 0.0, 0.0029, 3.0};
  // The setup example's kinect_left: xyz (0.3, 0.3, 1.3), rpy (0, 0.6, 0.5), optical frame in base_link.
  Isometry3 T_cam = Isometry3::Identity();
  T_cam.translation() = Vec3(0.3, 0.3, 1.3);
  Eigen::Matrix3d optical;  // optical z forward = link x, optical x right = −link y, optical y down = −link z
  optical.col(0) = Vec3(0, -1, 0), optical.col(1) = Vec3(0, 0, -1), optical.col(2) = Vec3(1, 0, 0);
  T_cam.linear() =
      (Eigen::AngleAxisd(0.5, Vec3::UnitZ()) * Eigen::AngleAxisd(0.6, Vec3::UnitY())).toRotationMatrix() * optical;
  sensor::Sensor laser;
  laser.name = "laser";
  laser.model = sensor::LaserScanner{-135.0 * M_PI / 180, 0.5 * M_PI / 180, 541, 0.05, 8.0};
  laser.invalid = sensor::InvalidPolicy::free;
  laser.noise = {0.01, 0.0, 0.0, 3.0};
  Isometry3 T_laser = Isometry3::Identity();
  T_laser.translation() = Vec3(0.6, 0.35, 0.15);
  T_laser.linear() = Eigen::AngleAxisd(0.785, Vec3::UnitZ()).toRotationMatrix();
  // A 16-beam 3D lidar (VLP-16 class: 360 azimuth columns of 1°, elevations −15° … 15° by 2°) on the mast.
  sensor::Sensor lidar;
  lidar.name = "lidar";
  lidar.model = sensor::Lidar{-M_PI, M_PI / 180, 360, -15.0 * M_PI / 180, 2.0 * M_PI / 180, 16, 0.2, 10.0};
  lidar.noise = {0.03, 0.0, 0.0, 3.0};
  Isometry3 T_lidar = Isometry3::Identity();
  T_lidar.translation() = Vec3(0.0, 0.0, 1.6);
  // The same lidar pitched 20° forward (a tilted mount: not upright, so no column shares its azimuths in B's z).
  sensor::Sensor tilted = lidar;
  tilted.name = "lidar20";
  Isometry3 T_tilted = T_lidar;
  T_tilted.linear() = Eigen::AngleAxisd(20.0 * M_PI / 180, Vec3::UnitY()).toRotationMatrix();
  scene.sensors = {{camera, T_cam}, {laser, T_laser}, {lidar, T_lidar}, {tilted, T_tilted}};
  return scene;
}

//! The 1.2 m ball about (0, 0, 0.8) m, a C(t)-like restriction.
VoxelMask ball_mask(const Lattice& lattice) {
  VoxelMask ball(lattice.size(), 0);
  for (std::size_t i = 0; i < lattice.size(); ++i) {
    ball[i] = (lattice.centre(lattice.cell(i)) - Vec3(0.0, 0.0, 0.8)).norm() < 1.2;
  }
  return ball;
}

//! Whether CLOSERANGE_BENCH_ONLY (`only`, "sensor@r") leaves out sensor `s` at resolution r.
bool left_out(const char* only, const sensor::Sensor& s, double r) {
  char tag[64];
  std::snprintf(tag, sizeof tag, "%s@%.2f", s.name.c_str(), r);
  return only != nullptr && std::string(only) != tag;
}

}  // namespace

void bench_classify() {
  using namespace closerange;
  const Scene scene = make_scene();
  std::printf(
      "classify: per-sensor sets (projection) vs OctoMap's insertPointCloud of the same frame's points in the "
      "box (fresh tree) vs per-ray traversal (computeRayKeys); thread CPU time [ms], one core\n");
  std::printf("%-7s %5s | %8s %8s %8s | %9s %9s | %9s %7s | %9s %7s %s\n", "sensor", "r [m]", "proj med", "p95", "max",
              "prepare", "classify", "octomap", "ratio", "traversal", "ratio", "containment");
  for (const auto& [s, T] : scene.sensors) {
    const auto rays = cast(s, T, scene.shapes);
    const bool laser = std::holds_alternative<sensor::LaserScanner>(s.model);
    for (double r : {0.10, 0.05, 0.02}) {
      const Lattice lattice(r, scene.bounds);
      classify::SensorSets proj, trav;
      const Stats tp = time_ms([&] { proj = classify::classify_projection(lattice, s, T, rays); }, 15);
      std::optional<classify::PreparedRays> prepared;
      const double t_prep = median_ms([&] { prepared = classify::prepare_rays(lattice, s, T, rays); }, 15);
      const double t_cls = median_ms([&] { proj = classify::compute_sensor_sets(*prepared); }, 15);
      classify::OctomapInsertion octo;
      const double to = median_ms([&] { octo = classify::octomap_insert_point_cloud(lattice, s, T, rays); },
                                  laser ? 15 : (r < 0.03 ? 3 : 5));
      const double tt =
          median_ms([&] { trav = classify::classify_traversal(lattice, s, T, rays); }, laser ? 15 : (r < 0.03 ? 1 : 3));
      std::size_t missing = 0;
      for (std::size_t i = 0; i < proj.O.size(); ++i) missing += (trav.O[i] && !proj.O[i]) || (proj.F[i] && !trav.F[i]);
      std::printf(
          "%-7s %5.2f | %8.3f %8.3f %8.3f | %9.3f %9.3f | %9.3f %6.1fx | %9.3f %6.1fx %s (|O| %zu ours, %zu "
          "traversal; %zu points)\n",
          s.name.c_str(), r, tp.median, tp.p95, tp.max, t_prep, t_cls, to, to / tp.median, tt, tt / tp.median,
          missing ? "VIOLATED" : "ok", count(proj.O), count(trav.O), octo.points);
    }
  }

  // Per fused frame without new sensor data only the classification within C(t) is redone (the pipeline caches
  // prepare_rays per sensor frame). C(t) stand-in: the ball of radius 1.2 m around (0, 0, 0.8).
  std::printf(
      "classify: split path, one-shot vs prepare_rays + compute_sensor_sets(prepared), within a 1.2 m ball, "
      "medians of thread CPU time [ms]\n");
  std::printf("%-8s %6s %12s %12s %12s %10s\n", "sensor", "r [m]", "one-shot", "prepare", "classify", "equal");
  for (const auto& [s, T] : scene.sensors) {
    const auto rays = cast(s, T, scene.shapes);
    for (double r : {0.10, 0.05, 0.02}) {
      const Lattice lattice(r, scene.bounds);
      const VoxelMask ball = ball_mask(lattice);
      classify::Config config;
      config.restrict_to = ball;
      classify::SensorSets one, split;
      const double t_one = median_ms([&] { one = classify::compute_sensor_sets(lattice, s, T, rays, config); }, 7);
      std::optional<classify::PreparedRays> prepared;
      const double t_prep = median_ms([&] { prepared = classify::prepare_rays(lattice, s, T, rays, config); }, 7);
      const double t_cls = median_ms([&] { split = classify::compute_sensor_sets(*prepared, config); }, 7);
      const bool equal = one.P == split.P && one.O == split.O && one.R == split.R && one.U == split.U &&
                         one.F == split.F && one.V == split.V;
      std::printf("%-8s %6.2f %12.3f %12.3f %12.3f %10s\n", s.name.c_str(), r, t_one, t_prep, t_cls,
                  equal ? "yes" : "NO");
    }
  }
}

//! The projection alone, at every resolution, on the same frames (for profilers: no traversal).
//! CLOSERANGE_BENCH_ONLY=name@r (e.g. kinect@0.02) runs one sensor at one resolution.
void bench_sets() {
  using namespace closerange;
  const Scene scene = make_scene();
  const char* only = std::getenv("CLOSERANGE_BENCH_ONLY");
  for (const auto& [s, T] : scene.sensors) {
    const auto rays = cast(s, T, scene.shapes);
    for (double r : {0.10, 0.05, 0.02}) {
      if (left_out(only, s, r)) continue;
      const Lattice lattice(r, scene.bounds);
      classify::SensorSets proj;
      const Stats tp = time_ms([&] { proj = classify::classify_projection(lattice, s, T, rays); }, 5);
      // A digest of all six sets, whole box and within the 1.2 m ball, to compare builds bit for bit.
      const VoxelMask ball = ball_mask(lattice);
      classify::Config in_ball;
      in_ball.restrict_to = ball;
      const classify::SensorSets restricted = classify::compute_sensor_sets(lattice, s, T, rays, in_ball);
      uint64_t digest = 1469598103934665603ULL;
      for (const classify::SensorSets* sets : {static_cast<const classify::SensorSets*>(&proj), &restricted})
        for (const VoxelMask* m : {&sets->P, &sets->O, &sets->R, &sets->U, &sets->F, &sets->V})
          for (const uint8_t b : *m) digest = (digest ^ (b != 0)) * 1099511628211ULL;
      // As the pipeline classifies a new frame: prepare_rays, then P, O, F straight into bits (recycled storage).
      classify::Config few;
      few.outputs = classify::Outputs::fusion_only;
      classify::SensorBits bits;
      const Stats tb = time_ms(
          [&] { classify::compute_sensor_bits_into(classify::prepare_rays(lattice, s, T, rays), few, bits); }, 21);
      const bool bits_equal =
          bits.P == fuse::pack(proj.P) && bits.O == fuse::pack(proj.O) && bits.F == fuse::pack(proj.F);
      std::printf(
          "sets: %-7s %5.2f m: projection median %.3f ms, max %.3f ms | bits (prepare + P, O, F) median %.3f, p95 "
          "%.3f, max %.3f ms, %s | |O| %zu, |F| %zu, digest %016llx\n",
          s.name.c_str(), r, tp.median, tp.max, tb.median, tb.p95, tb.max, bits_equal ? "equal" : "DIFFER",
          count(proj.O), count(proj.F), static_cast<unsigned long long>(digest));
    }
  }
}

//! The preparation of a sensor frame and what a platform motion costs: prepare_rays (min tables and obstacle
//! cells) per new frame; place_prepared (the obstacle cells binned anew, the table kept) plus the classification
//! per moved frame, whole box and within the 1.2 m ball; the moved frame checked against a fresh preparation.
void bench_prepare() {
  using namespace closerange;
  const Scene scene = make_scene();
  const char* only = std::getenv("CLOSERANGE_BENCH_ONLY");  // name@r, as for `sets`
  std::printf("prepare: thread CPU time [ms], median / p95 / max of 21 runs, one core\n");
  std::printf("%-7s %5s | %22s | %22s | %9s %9s | %15s | %15s | %s\n", "sensor", "r [m]", "prepare_rays",
              "place_prepared", "+box", "+ball", "ball fresh med/max", "ball into med/max", "moved == fresh");
  for (const auto& [s, T] : scene.sensors) {
    const auto rays = cast(s, T, scene.shapes);
    // The platform moved 3 cm and turned 0.02 rad since the frame was prepared.
    Isometry3 moved = Isometry3::Identity();
    moved.translation() = Vec3(0.03, -0.01, 0.0);
    moved.linear() = Eigen::AngleAxisd(0.02, Vec3::UnitZ()).toRotationMatrix();
    const Isometry3 T2 = moved * T;
    for (double r : {0.10, 0.05, 0.02}) {
      if (left_out(only, s, r)) continue;
      const Lattice lattice(r, scene.bounds);
      const VoxelMask ball = ball_mask(lattice);
      classify::Config in_ball;
      in_ball.restrict_to = ball;
      std::optional<classify::PreparedRays> prepared, placed;
      const int runs = only != nullptr ? 201 : 21;
      if (only != nullptr) {
        // A sensor's first frame as a pipeline makes it: its table reserved at construction, then prepared into it
        // (run alone, CLOSERANGE_BENCH_ONLY, this is the process's first table: fresh pages).
        std::shared_ptr<const classify::PreparedTable> spare;
        const Stats reserve = time_ms([&] { spare = classify::reserve_table(lattice, s, T); }, 1);
        const Stats first =
            time_ms([&] { prepared = classify::prepare_rays(lattice, s, T, rays, {}, std::move(spare)); }, 1);
        std::printf("%-7s %5.2f | first frame: reserve_table %.3f ms (at construction), prepare_rays into it %.3f ms\n",
                    s.name.c_str(), r, reserve.median, first.median);
        prepared.reset();
      }
      const Stats tp = time_ms([&] { prepared = classify::prepare_rays(lattice, s, T, rays); }, runs);
      const Stats tm = time_ms([&] { placed = classify::place_prepared(*prepared, T2); }, runs);
      classify::SensorSets box_sets, ball_sets;
      const double t_box = median_ms([&] { box_sets = classify::compute_sensor_sets(*placed); }, 7);
      // Into recycled storage (the pipeline reuses a retired frame's sets) against fresh sets, alternating.
      std::vector<double> fresh_ms, into_ms;
      classify::SensorSets recycled = classify::compute_sensor_sets(*placed, in_ball);
      for (int k = 0; k < 11; ++k) {
        const Stats a = time_ms([&] { classify::SensorSets f = classify::compute_sensor_sets(*placed, in_ball); }, 1);
        const Stats b = time_ms([&] { classify::compute_sensor_sets_into(*placed, in_ball, recycled); }, 1);
        fresh_ms.push_back(a.median), into_ms.push_back(b.median);
      }
      std::sort(fresh_ms.begin(), fresh_ms.end()), std::sort(into_ms.begin(), into_ms.end());
      const double t_ball = median_ms([&] { ball_sets = classify::compute_sensor_sets(*placed, in_ball); }, 7);
      const classify::PreparedRays fresh = classify::prepare_rays(lattice, s, T2, rays);
      const classify::SensorSets a = classify::compute_sensor_sets(fresh),
                                 b = classify::compute_sensor_sets(fresh, in_ball);
      const bool equal = a.P == box_sets.P && a.O == box_sets.O && a.R == box_sets.R && a.U == box_sets.U &&
                         a.F == box_sets.F && a.V == box_sets.V && b.P == ball_sets.P && b.O == ball_sets.O &&
                         b.F == ball_sets.F && fresh.obstacle_cells == placed->obstacle_cells && b.P == recycled.P &&
                         b.O == recycled.O && b.R == recycled.R && b.U == recycled.U && b.F == recycled.F &&
                         b.V == recycled.V;
      std::printf(
          "%-7s %5.2f | %6.3f %6.3f %8.3f | %6.3f %6.3f %8.3f | %9.3f %9.3f | %7.3f %7.3f | %7.3f %7.3f | %s (%zu "
          "obstacle points, table %.2f MB from level %d)\n",
          s.name.c_str(), r, tp.median, tp.p95, tp.max, tm.median, tm.p95, tm.max, t_box, t_ball, fresh_ms[5],
          fresh_ms.back(), into_ms[5], into_ms.back(), equal ? "yes" : "NO", prepared->rays->obstacle_values.size(),
          static_cast<double>(prepared->rays->table_size * sizeof(int16_t)) * 1e-6, prepared->rays->min_level);
    }
  }
}

//! What the pipeline does per frame and sweep after prepare_rays: compute_sensor_bits_into with P, O, F
//! (fusion_only) and with all six sets, whole box and within the 1.2 m ball (as a mask and as bits); thread CPU time
//! [ms], p50 / p95 / max of CLOSERANGE_BENCH_RUNS runs (21 unless given; callgrind: 1), and a digest of every set to
//! compare builds bit for bit. CLOSERANGE_BENCH_ONLY as for `sets`; CLOSERANGE_BENCH_WHERE=box (ball, bits): one only.
void bench_bits() {
  using namespace closerange;
  const Scene scene = make_scene();
  const char* only = std::getenv("CLOSERANGE_BENCH_ONLY");
  const char* runs_env = std::getenv("CLOSERANGE_BENCH_RUNS");
  const int runs = runs_env != nullptr ? std::max(1, std::atoi(runs_env)) : 21;
  const char* where_only = std::getenv("CLOSERANGE_BENCH_WHERE");  // box, ball or bits: that one only
  std::printf("bits: compute_sensor_bits_into of a prepared frame, thread CPU time [ms], p50 / p95 / max\n");
  std::printf("%-7s %5s %5s | %26s | %26s | %s\n", "sensor", "r [m]", "where", "P, O, F", "all six", "digest");
  for (const auto& [s, T] : scene.sensors) {
    const auto rays = cast(s, T, scene.shapes);
    for (double r : {0.10, 0.05, 0.02}) {
      if (left_out(only, s, r)) continue;
      const Lattice lattice(r, scene.bounds);
      const VoxelMask ball = ball_mask(lattice);
      const classify::PreparedRays prepared = classify::prepare_rays(lattice, s, T, rays);
      const fuse::CellBits ball_bits = fuse::pack(ball);
      for (const char* where : {"box", "ball", "bits"}) {  // bits: the ball as Config::restrict_bits (the pipeline's)
        if (where_only != nullptr && std::string(where_only) != where) continue;
        classify::Config few, all;
        few.outputs = classify::Outputs::fusion_only;
        if (where[1] == 'a') few.restrict_to = ball, all.restrict_to = ball;
        if (where[1] == 'i') few.restrict_bits = &ball_bits, all.restrict_bits = &ball_bits;
        classify::SensorBits a, b;
        const Stats ta = time_ms([&] { classify::compute_sensor_bits_into(prepared, few, a); }, runs);
        const Stats tb = time_ms([&] { classify::compute_sensor_bits_into(prepared, all, b); }, runs);
        uint64_t digest = 1469598103934665603ULL;
        for (const fuse::CellBits* set : {&a.P, &a.O, &a.F, &b.P, &b.O, &b.R, &b.U, &b.F, &b.V})
          for (std::size_t w = 0; w < set->word_count(); ++w) digest = (digest ^ set->words()[w]) * 1099511628211ULL;
        std::printf("%-7s %5.2f %5s | %8.3f %8.3f %8.3f | %8.3f %8.3f %8.3f | %016llx\n", s.name.c_str(), r, where,
                    ta.median, ta.p95, ta.max, tb.median, tb.p95, tb.max, static_cast<unsigned long long>(digest));
      }
    }
  }
}

//! One camera frame as the pipeline classifies it (issue 10's per-sensor sets): prepare_rays into the frame's
//! recycled table, then P, O, F straight into recycled bits (fusion_only), whole box and within the 1.2 m ball
//! (as Config::restrict_bits); thread CPU time [ms], p50 / max of CLOSERANGE_BENCH_RUNS runs (21 unless given;
//! callgrind: 1), the two parts apart, the table's size and a digest of the bits to compare builds bit for bit.
//! CLOSERANGE_BENCH_ONLY as for `sets` (kinect@r).
void bench_camera() {
  using namespace closerange;
  const Scene scene = make_scene();
  const char* only = std::getenv("CLOSERANGE_BENCH_ONLY");
  const char* runs_env = std::getenv("CLOSERANGE_BENCH_RUNS");
  const int runs = runs_env != nullptr ? std::max(1, std::atoi(runs_env)) : 21;
  std::printf("camera: prepare_rays (recycled table) + compute_sensor_bits_into (P, O, F), thread CPU time [ms]\n");
  std::printf("%-7s %5s %5s | %17s | %17s | %17s | %8s | %s\n", "sensor", "r [m]", "where", "frame p50 / max",
              "prepare p50 / max", "bits p50 / max", "table MB", "digest");
  for (const auto& [s, T] : scene.sensors) {
    if (!std::holds_alternative<sensor::DepthCamera>(s.model)) continue;
    const auto rays = cast(s, T, scene.shapes);
    for (double r : {0.10, 0.05, 0.02}) {
      if (left_out(only, s, r)) continue;
      const Lattice lattice(r, scene.bounds);
      const fuse::CellBits ball = fuse::pack(ball_mask(lattice));
      for (const char* where : {"box", "ball"}) {
        classify::Config few;
        few.outputs = classify::Outputs::fusion_only;
        if (where[1] == 'a') few.restrict_bits = &ball;
        std::shared_ptr<const classify::PreparedTable> spare = classify::reserve_table(lattice, s, T);
        classify::SensorBits bits;
        std::vector<double> frame_ms, prepare_ms, bits_ms;
        std::size_t table_bytes = 0;
        for (int k = 0; k < runs; ++k) {
          const double t0 = thread_ms();
          classify::PreparedRays prepared = classify::prepare_rays(lattice, s, T, rays, {}, std::move(spare));
          const double t1 = thread_ms();
          classify::compute_sensor_bits_into(prepared, few, bits);
          const double t2 = thread_ms();
          frame_ms.push_back(t2 - t0), prepare_ms.push_back(t1 - t0), bits_ms.push_back(t2 - t1);
          table_bytes = prepared.rays->table_capacity * sizeof(int16_t);
          spare = std::move(prepared.rays);
        }
        for (auto* t : {&frame_ms, &prepare_ms, &bits_ms}) std::sort(t->begin(), t->end());
        uint64_t digest = 1469598103934665603ULL;
        for (const fuse::CellBits* set : {&bits.P, &bits.O, &bits.F})
          for (std::size_t w = 0; w < set->word_count(); ++w) digest = (digest ^ set->words()[w]) * 1099511628211ULL;
        const auto mid = static_cast<std::size_t>(runs / 2);
        std::printf("%-7s %5.2f %5s | %8.3f %8.3f | %8.3f %8.3f | %8.3f %8.3f | %8.2f | %016llx\n", s.name.c_str(), r,
                    where, frame_ms[mid], frame_ms.back(), prepare_ms[mid], prepare_ms.back(), bits_ms[mid],
                    bits_ms.back(), static_cast<double>(table_bytes) * 1e-6, static_cast<unsigned long long>(digest));
      }
    }
  }
}
