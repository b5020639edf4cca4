"""Mutation check of the per-sensor classifier: does the C++ suite catch plausible bugs?

Each mutant replaces one snippet of the projection classifier (cpp/src/classify/projection*.cpp and
projection_parts.hpp: the first file holding it, its first occurrence there), rebuilds the C++
test binary, runs the suite (the reachability suites aside: they never call the classifier), records the tests
that failed and restores the file, also when interrupted. A mutant that no test catches is a test gap (or, like
M3b, a defence-in-depth check no result depends on). Nothing is committed; run it on a clean tree:

    python tools/mutate_classify.py [--build build] [MUTANT ...]   # all mutants: ≈ 1–2 min each

Prints one line per mutant and writes the catch matrix as JSON (--out). The 2026-12-25 matrix (24 mutants,
23 caught) is in README "Safety and failure behaviour".
"""

from __future__ import annotations

import argparse
import json
import re
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CLASSIFY = ROOT / "cpp" / "src" / "classify"
SOURCES = [
    CLASSIFY / name
    for name in ("projection.cpp", "projection_parts.hpp", "projection_nodes.cpp", "projection_lidar.cpp")
]

# name -> (snippet, replacement). W1: the "surely crossed" check before settling free space weakened;
# W2: the hidden/free threshold 5 cm looser; M3: range limits off; M4: min for max; M5: invalid pixels.
MUTANTS: dict[str, tuple[str, str]] = {
    "W1a_surely_any_distance": (
        "&& fp.near >= frame.range_min &&\n         detail::max_corner_distance(frame.origin_base, box) < frame.cross_distance;",
        "&& fp.near >= frame.range_min;",
    ),
    "W1b_cross_distance_x2": (
        "const double ball = 0.5 * resolution - 2.0 * kCrossShrink;",
        "const double ball = 1.0 * resolution - 2.0 * kCrossShrink;",
    ),
    "W1c_settle_no_surely": (
        "          if (!surely_crossed(frame, fp, box)) return false;\n",
        "",
    ),
    "W1d_giveup_true": (
        "if (++checks >= kMaxCrossingChecks) return false;",
        "if (++checks >= kMaxCrossingChecks) return true;",
    ),
    "W1e_cross_ignores_rmin": (
        "return t1 > t0 && t1 > frame.range_min + kCrossShrink;",
        "return t1 > t0;",
    ),
    "W1f_grazing_counts": (
        "constexpr double kCrossShrink = 1e-5;",
        "constexpr double kCrossShrink = -1e-5;",
    ),
    "W1g_walk_marks_all": (
        "if (c1 > c0 && c1 > past_min) {",
        "if (true) {",
    ),
    "W1h_columns_surely": (
        "inside_grid && frame.cross_distance > 0.0 && near >= frame.range_min && far < frame.cross_distance;",
        "inside_grid && near >= frame.range_min;",
    ),
    "W1i_voxel_no_crossing": (
        "if (frame.crossed ? crossed_bit(frame.crossed, index) : some_ray_crosses(frame, fp, frame.lattice.cell_box(cell)))",
        "if (frame.crossed ? true : some_ray_crosses(frame, fp, frame.lattice.cell_box(cell)))",
    ),
    "W1j_surely_no_inside": (
        "return fp.inside_grid && frame.cross_distance > 0.0",
        "return frame.cross_distance > 0.0",
    ),
    "W1k_columns_grazing": (
        "crossed = leave > enter && leave > past;",
        "crossed = leave >= enter;",
    ),
    "W2a_voxel_far_5cm": (
        "const double far_mm = (fp.far + kFarPad) * 1000.0;",
        "const double far_mm = (fp.far + kFarPad - 0.05) * 1000.0;",
    ),
    "W2b_settle_far_5cm": (
        "if (q.min_all() > (fp.far + kFarPad) * 1000.0) {",
        "if (q.min_all() > (fp.far + kFarPad - 0.05) * 1000.0) {",
    ),
    "W2c_columns_far_5cm": (
        "const double far_entry = (far + kFarPad) * 1000.0 - 32768.0;",
        "const double far_entry = (far + kFarPad - 0.05) * 1000.0 - 32768.0;",
    ),
    "W2d_free_end_5cm": (
        "const double fe = m - nk * (s0 + s1 * m + s2 * m * m);",
        "const double fe = m - nk * (s0 + s1 * m + s2 * m * m) + 0.05;",
    ),
    "M3a_strict_rmin_5cm": (
        "if (!fp.inside_grid || fp.near < frame.range_min || fp.far > frame.range_max) return;",
        "if (!fp.inside_grid || fp.near + 0.05 < frame.range_min || fp.far > frame.range_max) return;",
    ),
    "M3b_strict_rmax_cell": (
        "if (!fp.inside_grid || fp.near < frame.range_min || fp.far > frame.range_max) return;",
        "if (!fp.inside_grid || fp.near < frame.range_min || fp.far > frame.range_max + 0.1) return;",
    ),
    "M3c_inside_one_pixel": (
        "inside = inside && a >= 0 && b <= n - 1;",
        "inside = inside && a >= -1 && b <= n;",
    ),
    "M3d_bracket_round": (
        "const int a = static_cast<int>(std::floor(lo_c)), b = static_cast<int>(std::ceil(hi_c));",
        "const int a = static_cast<int>(std::floor(lo_c + 0.5 + kUvPad)), b = static_cast<int>(std::ceil(hi_c - 0.5 - kUvPad));",
    ),
    "M4a_camera_far_min": (
        "zmin = std::min(zmin, k(i).p.z()), zmax = std::max(zmax, k(i).p.z());",
        "zmin = std::min(zmin, k(i).p.z()), zmax = std::min(zmax, k(i).p.z());",
    ),
    "M4b_lanes_min_all_max": (
        "uint16_t min_all() const { return std::min({v[0], v[1], v[2]}); }",
        "uint16_t min_all() const { return std::max({v[0], v[1], v[2]}); }",
    ),
    "M4c_columns_far_z_min": (
        "far_z2[sk] = std::max(zs[sk] * zs[sk], zs[sk + 1] * zs[sk + 1]);",
        "far_z2[sk] = std::min(zs[sk] * zs[sk], zs[sk + 1] * zs[sk + 1]);",
    ),
    "M5a_no_return_free": (
        "f[i] = measured ? static_cast<int32_t>(mm) : no_return_f;",
        "f[i] = measured ? static_cast<int32_t>(mm) : int32_t{quantize(rmax)};",
    ),
    "M5b_no_return_kind_unknown": (
        "kind[i] = measured ? lab - 1 : no_return_kind;",
        "kind[i] = measured ? lab - 1 : 2;",
    ),
}


def source_of(snippet: str, texts: dict[Path, str]) -> Path | None:
    """The first of SOURCES that holds `snippet`."""
    return next((path for path in SOURCES if snippet in texts[path]), None)


def run(names: list[str], build: Path) -> dict[str, dict[str, object]]:
    originals = {path: path.read_text() for path in SOURCES}
    missing = [n for n in names if source_of(MUTANTS[n][0], originals) is None]
    if missing:
        sys.exit(f"mutate_classify: {CLASSIFY}: snippet of {', '.join(missing)} not found (the code changed)")
    results: dict[str, dict[str, object]] = {}
    try:
        for name in names:
            old, new = MUTANTS[name]
            source = source_of(old, originals)
            assert source is not None
            source.write_text(originals[source].replace(old, new, 1))
            start = time.monotonic()
            made = subprocess.run(["ninja", "-C", str(build), "closerange_tests"], capture_output=True, text=True)
            source.write_text(originals[source])  # restored at once: the next mutant starts from the original
            if made.returncode != 0:
                results[name] = {"build": "failed"}
                print(f"{name}: build failed", flush=True)
                continue
            tests = subprocess.run(
                [str(build / "closerange_tests"), "--gtest_filter=-Reach*", "--gtest_brief=1"],
                capture_output=True,
                text=True,
                timeout=1800,
            )
            failed = sorted(set(re.findall(r"^\[  FAILED  \] ([\w/.]+)", tests.stdout, re.M)))
            results[name] = {"failed": failed, "seconds": round(time.monotonic() - start)}
            print(f"{name}: {len(failed)} failing {failed if failed else '(NOT CAUGHT)'}", flush=True)
    finally:
        for path, text in originals.items():
            path.write_text(text)
        subprocess.run(["ninja", "-C", str(build), "closerange_tests"], capture_output=True)
    return results


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("mutants", nargs="*", help="names (default: all)")
    parser.add_argument("--build", type=Path, default=ROOT / "build", help="a configured CMake build (default: build)")
    parser.add_argument("--out", type=Path, default=Path("mutants.json"), help="the catch matrix as JSON")
    args = parser.parse_args()
    unknown = [n for n in args.mutants if n not in MUTANTS]
    if unknown:
        sys.exit(f"mutate_classify: unknown mutant {', '.join(unknown)}; known: {', '.join(MUTANTS)}")
    results = run(args.mutants or list(MUTANTS), args.build)
    args.out.write_text(json.dumps(results, indent=1) + "\n")
    caught = sum(1 for r in results.values() if r.get("failed"))
    print(f"mutate_classify: {caught} of {len(results)} mutants caught; matrix in {args.out}")


if __name__ == "__main__":
    main()
