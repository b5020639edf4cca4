"""The `closerange` command: a thin layer over the public Python API.

Heavy imports happen inside the command that needs them, so `closerange --help` is fast.
Every user-facing error is one line on stderr and a non-zero exit, never a traceback.
"""

from __future__ import annotations

import argparse
import os
import sys


def _cmd_run(args: argparse.Namespace) -> int:
    from closerange.run import run

    def warn(message: str) -> None:
        print(f"closerange run: warning: {message}", file=sys.stderr)

    from closerange.memory import parse_size

    max_memory = None if args.max_memory is None else parse_size(args.max_memory)
    summary = run(
        args.setup,
        args.input,
        args.out,
        save=tuple(dict.fromkeys(args.save)),
        warn=warn,
        threads=args.threads,
        max_memory=max_memory,
    )
    print(
        f"closerange run: {summary['frames']} frames, {summary['warnings']} warnings, "
        f"{summary['skipped_messages']} messages skipped; results in {args.out}"
    )
    return 0


def _cmd_demo(args: argparse.Namespace) -> int:
    from closerange.demo import demo

    demo(args.out, progress=not args.no_progress, duration=args.duration)
    return 0


def _cmd_simulate(args: argparse.Namespace) -> int:
    from closerange.sim import simulate

    summary = simulate(args.scene, args.out, progress=True)
    total = sum(summary.messages.values())
    print(
        f"closerange simulate: wrote {summary.out} ({summary.duration:g} s simulated, {total} messages "
        f"on {len(summary.messages)} topics, {summary.seconds:.1f} s)"
    )
    return 0


def _cmd_coverage(args: argparse.Namespace) -> int:
    from closerange.coverage import coverage

    scenes, bag = list(args.scene), args.bag
    if bag is not None and scenes:
        from closerange.errors import CloserangeError

        raise CloserangeError("give scene files or --bag, not both")
    report = coverage(
        args.setup,
        scenes or [None],
        bag=bag,
        candidates=args.candidates,
        k=args.k,
        out=args.out,
        scheduler=args.scheduler,
        workers=args.workers,
        duration=args.duration,
        progress=not args.no_progress,
    )
    for entry in report["sets"]:
        w = entry["weighted"]["observed"]
        print(
            f"closerange coverage: {entry['name']}: observed {_percent(entry['observed'])} "
            f"(weighted {_percent(w)}), by 2+ {_percent(entry['observed_2plus'])}, robot-hidden "
            f"{_percent(entry['robot_hidden'])} over {entry['frames']} frames, {entry['seconds']:.1f} s"
        )
    if "ranking" in report:
        print(f"closerange coverage: ranking: {', '.join(report['ranking'])}")
    for i, pick in enumerate(report.get("choice", [])):
        print(
            f"closerange coverage: choice {i + 1}: {pick['sensor']} (+{100 * pick['marginal_gain']:.2f} % weighted, "
            f"{_percent(pick['weighted_observed'])})"
        )
    print(f"closerange coverage: results in {args.out}/coverage.json")
    return 0


def _percent(value: float | None) -> str:
    return "n/a" if value is None else f"{100 * value:.1f} %"


def _cmd_bench(args: argparse.Namespace) -> int:
    import json
    from pathlib import Path

    from closerange import bench
    from closerange.errors import CloserangeError

    resolutions = tuple(args.only) if args.only else ((bench.RESOLUTIONS[0],) if args.quick else bench.RESOLUTIONS)
    for r in resolutions:
        if not r > 0:
            raise CloserangeError(f"--only: resolution must be > 0 m (got {r:g})")
    budget = args.budget if args.budget is not None else bench.DEFAULT_BUDGET
    if args.soak is not None:
        report = bench.run_soak(args.soak, resolution=resolutions[0], print_line=lambda line: print(line, flush=True))
        if args.json:
            try:
                Path(args.json).write_text(json.dumps(report, indent=2) + "\n")
            except OSError as err:
                raise CloserangeError(f"--json {args.json}: {err.strerror}") from None
        return 0
    if args.internal_run:  # one resolution in a fresh process, for run_bench
        print(json.dumps(bench.internal_run(Path(args.internal_run), resolutions[0], not args.no_traversal, budget)))
        return 0
    frames = args.frames if args.frames is not None else (bench.QUICK_FRAMES if args.quick else bench.DEFAULT_FRAMES)
    stream_seconds = bench.QUICK_STREAM_SECONDS if args.quick else bench.DEFAULT_STREAM_SECONDS
    moving_seconds = bench.QUICK_MOVING_SECONDS if args.quick else bench.DEFAULT_MOVING_SECONDS
    report = bench.run_bench(
        resolutions,
        frames=frames,
        traversal=not args.no_traversal,
        budget=budget,
        progress=sys.stderr.isatty() or args.progress,
        stream_seconds=stream_seconds,
        moving_seconds=moving_seconds,
    )
    print(bench.format_report(report))
    if args.json:
        try:
            Path(args.json).write_text(json.dumps(report, indent=2) + "\n")
        except OSError as err:
            raise CloserangeError(f"--json {args.json}: {err.strerror}") from None
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="closerange",
        description="Occlusion-aware obstacle octree of a robot's reachable space, and the minimum distance to it.",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)

    run = sub.add_parser("run", help="run the pipeline on a ROS bag")
    run.add_argument("setup", metavar="SETUP.yaml")
    run.add_argument("input", metavar="INPUT", help="ROS 2 bag folder or ROS 1 .bag")
    run.add_argument("--out", required=True, metavar="DIR")
    run.add_argument("--save", action="append", default=[], choices=["reach"], help="also write reach octrees")
    run.add_argument(
        "--threads",
        type=int,
        default=min(4, os.cpu_count() or 1),
        metavar="N",
        help="sensors processed in parallel (default: the cores, at most 4)",
    )
    run.add_argument(
        "--max-memory",
        metavar="SIZE",
        help="cap on the address space, e.g. 2G: a setup estimated above it is refused up front; "
        "reached mid-run, the run stops with an error after the frames before (see README)",
    )
    run.set_defaults(func=_cmd_run)

    demo = sub.add_parser("demo", help="simulate the paper's scenario, run it, print timings, draw figures")
    demo.add_argument("--out", default="out/demo", metavar="DIR")
    demo.add_argument("--duration", type=float, default=None, metavar="S", help="shorten the scene (default: 10 s)")
    demo.add_argument("--no-progress", action="store_true", help="no progress bars")
    demo.set_defaults(func=_cmd_demo)

    sim = sub.add_parser("simulate", help="write a scene's sensor data as a ROS 2 bag")
    sim.add_argument("scene", nargs="?", metavar="SCENE.yaml", help="default: the built-in scene")
    sim.add_argument("--out", required=True, metavar="BAG")
    sim.set_defaults(func=_cmd_simulate)

    cov = sub.add_parser("coverage", help="sensor placement: how much of the close range a sensor set observes")
    cov.add_argument("setup", metavar="SETUP.yaml")
    cov.add_argument(
        "scene",
        nargs="*",
        metavar="SCENE.yaml",
        help="scenes to simulate, each a variation (default: the built-in scene)",
    )
    cov.add_argument("--bag", metavar="INPUT", help="a recorded bag instead, read as `closerange run` reads it")
    cov.add_argument("--candidates", metavar="FILE", help="candidate sensors and sets (docs/coverage.md)")
    cov.add_argument("-k", type=int, metavar="K", help="choose K sensors greedily from the candidates")
    cov.add_argument(
        "--scheduler",
        metavar="ADDRESS|local",
        help="run on Dask distributed: a scheduler address, or `local` for a LocalCluster",
    )
    cov.add_argument("--workers", type=int, metavar="N", help="parallel processes (default: the cores)")
    cov.add_argument("--duration", type=float, metavar="S", help="simulate only the first S seconds of each scene")
    cov.add_argument("--no-progress", action="store_true", help="no progress bar")
    cov.add_argument("--out", required=True, metavar="DIR")
    cov.set_defaults(func=_cmd_coverage)

    bench = sub.add_parser("bench", help="the performance table of SPEC §4 on this machine")
    bench.add_argument("--json", metavar="FILE", help="also write all figures as JSON")
    bench.add_argument("--frames", type=int, metavar="N", help="fused frames per resolution (default 10; --quick 2)")
    bench.add_argument("--quick", action="store_true", help="2 frames and 0.2 s streams at 0.10 m only (for tests)")
    bench.add_argument("--only", type=float, action="append", metavar="R", help="only resolution R [m] (repeatable)")
    bench.add_argument("--no-traversal", action="store_true", help="skip the per-ray traversal comparison")
    bench.add_argument(
        "--budget",
        type=float,
        metavar="S",
        help="wall time per resolution after which no further frame is started (default 40 s)",
    )
    bench.add_argument("--progress", action="store_true", help="progress bar even when stderr is not a terminal")
    bench.add_argument(
        "--soak",
        type=float,
        metavar="MINUTES",
        help="fuse the default stream looped for MINUTES; RSS and frame p50/p99/max every minute",
    )
    bench.add_argument("--internal-run", metavar="FRAMES.npz", help=argparse.SUPPRESS)
    bench.set_defaults(func=_cmd_bench)
    return parser


def main(argv: list[str] | None = None) -> int:
    from closerange.errors import CloserangeError

    args = build_parser().parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except CloserangeError as err:
        print(f"closerange {args.command}: error: {err}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print(f"closerange {args.command}: interrupted", file=sys.stderr)
        return 130
