"""The memory cap of `closerange run --max-memory SIZE` (`run(max_memory=...)`).

Two guards, both ending in a one-line `CloserangeError`, never an out-of-memory kill:

1. Before the pipeline is built, a checked estimate: the address space in use now plus what the
   setup will need — BYTES_PER_CELL per cell of the close-range box, BYTES_PER_RAY per sensor ray,
   BASE_BYTES for the robot model and the rest, THREAD_BYTES per worker thread. A setup whose
   estimate exceeds the cap is refused then, naming the estimate and its parts.
2. While the run lasts, the cap is the process's address-space limit (RLIMIT_AS, soft limit;
   restored afterwards). An allocation beyond it fails — in C++ as std::bad_alloc, in Python as
   MemoryError — and the run stops with "memory cap reached": the frames fused before are
   written (whole lines, their octrees), summary.json records the error, the exit status is 1.

RLIMIT_AS counts address space (VmSize), not resident memory: it is larger than RSS (thread
stacks, malloc arenas, mapped libraries), so a cap is best set with room above the peak RSS.
The per-cell figure is measured (2026-12-18, default setup, Monitor + 0.3 s of the default stream,
one thread: address space +71 MB at 0.05 m / 440 000 cells, +376 MB at 0.02 m / 6.9 M cells: 47 B
per cell and 50 MB fixed) and rounded up.
"""

from __future__ import annotations

import contextlib
import math
import re
import resource
from collections.abc import Iterator
from pathlib import Path
from typing import TYPE_CHECKING

from closerange.errors import CloserangeError

if TYPE_CHECKING:
    from closerange.setup import Setup

BYTES_PER_CELL = 64  #: per lattice cell (measured 47: masks, the kept sweep, per-sensor sets, fusion)
BYTES_PER_RAY = 32  #: per sensor ray (range image, labels, the message, its conversion)
BASE_BYTES = 96 << 20  #: robot model, self-filter distance fields, octree writer (measured ~50 MB)
THREAD_BYTES = 72 << 20  #: per worker thread beyond the first: an 8 MB stack and a 64 MB malloc arena
SWEEP_THREADS = 1  #: the pipeline's thread for the next sweep of C(t) (PipelineConfig.background_sweep)

_SIZE = re.compile(r"^\s*(\d+(?:\.\d+)?)\s*([kKmMgGtT]?)i?[bB]?\s*$")
_UNITS = {"": 1, "k": 1 << 10, "m": 1 << 20, "g": 1 << 30, "t": 1 << 40}


def parse_size(text: str) -> int:
    """Bytes of "512M", "2G", "1.5g", "300MB", "1048576" (binary units); CloserangeError otherwise."""
    match = _SIZE.match(str(text))
    if not match:
        raise CloserangeError(f"--max-memory {text!r}: expected a size such as 512M, 2G or a number of bytes")
    value = float(match.group(1)) * _UNITS[match.group(2).lower()]
    if not value >= 1 << 20:
        raise CloserangeError(f"--max-memory {text!r}: must be at least 1M")
    return int(value)


def address_space_in_use() -> int:
    """This process's address space now [bytes] (VmSize), 0 where /proc is not there."""
    try:
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("VmSize:"):
                return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    return 0


def estimate(setup: Setup, threads: int = 1) -> tuple[int, str]:
    """(bytes, what they are for) that a Monitor on `setup` will add to the address space."""
    c = setup.close_range
    cells = 1
    for lo, hi in zip(c.bounds_min, c.bounds_max):
        cells *= math.floor(hi / c.resolution) - math.floor(lo / c.resolution) + 1
    rays = 0
    from closerange.setup import DepthCameraSetup, LaserScannerSetup

    for sensor in setup.sensors:
        if isinstance(sensor, DepthCameraSetup):  # sensor.kind == "depth_camera"
            rays += sensor.width * sensor.height
        elif isinstance(sensor, LaserScannerSetup):
            rays += sensor.count
        else:
            rays += sensor.azimuth_count * sensor.elevation_count
    extra_threads = max(0, threads - 1) + SWEEP_THREADS
    total = cells * BYTES_PER_CELL + rays * BYTES_PER_RAY + BASE_BYTES + extra_threads * THREAD_BYTES
    parts = (
        f"{cells} cells of {c.resolution:g} m × {BYTES_PER_CELL} B, {rays} sensor rays × {BYTES_PER_RAY} B, "
        f"{BASE_BYTES >> 20} MB fixed"
        + (f", {extra_threads} threads × {THREAD_BYTES >> 20} MB (one the sweep's)" if extra_threads else "")
    )
    return total, parts


def _mb(value: int) -> str:
    return f"{value / (1 << 20):.0f} MB"


def cap_reached(max_bytes: int | None, frames: int | None = None) -> str:
    """The one-line error of an allocation that failed under the cap."""
    cap = "" if max_bytes is None else f" --max-memory {_mb(max_bytes)}"
    after = "" if frames is None else f" after {frames} frames (they are written)"
    return f"memory cap{cap} reached: an allocation failed{after}"


@contextlib.contextmanager
def memory_cap(max_bytes: int | None, setup: Setup, threads: int = 1) -> Iterator[None]:
    """Checks the estimate against `max_bytes`, then holds RLIMIT_AS at `max_bytes` while the block
    runs; a MemoryError inside becomes CloserangeError("memory cap ... reached"). None: no cap."""
    if max_bytes is None:
        yield
        return
    in_use = address_space_in_use()
    need, parts = estimate(setup, threads)
    if in_use + need > max_bytes:
        raise CloserangeError(
            f"--max-memory {_mb(max_bytes)}: the pipeline of {setup.path or 'the setup'} needs about "
            f"{_mb(need)} ({parts}) besides the {_mb(in_use)} in use; refused before building it "
            f"(raise the cap, or coarsen close_range.resolution or shrink its bounds)"
        )
    soft, hard = resource.getrlimit(resource.RLIMIT_AS)
    cap = max_bytes if hard == resource.RLIM_INFINITY else min(max_bytes, hard)
    resource.setrlimit(resource.RLIMIT_AS, (cap, hard))
    try:
        yield
    except MemoryError:
        raise CloserangeError(cap_reached(max_bytes)) from None
    finally:
        resource.setrlimit(resource.RLIMIT_AS, (soft, hard))
