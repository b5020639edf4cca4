"""The examples run as documented: examples/python/live_monitor.py plays synthetic callbacks."""

import re
import subprocess
import sys
from pathlib import Path

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"
LINE = re.compile(
    r"t = +([\d.]+) s  wall at x = ([\d.]+) m  min_distance_bound +(none|[\d.]+ m)  speed factor ([\d.]+)"
)


def test_live_monitor_sees_the_wall_come_closer():
    result = subprocess.run(
        [sys.executable, str(EXAMPLES / "python" / "live_monitor.py"), "--duration", "1.6"],
        capture_output=True,
        text=True,
        timeout=600,
        stdin=subprocess.DEVNULL,
    )
    assert result.returncode == 0, result.stderr
    assert "Traceback" not in result.stderr and "warning" not in result.stderr
    rows = [LINE.fullmatch(line) for line in result.stdout.splitlines()]
    assert rows and all(rows), result.stdout
    assert len(rows) == 33  # 1.6 s at 20 Hz, one fused frame per timer tick
    seen = [(float(m[2]), float(m[3].split()[0]), float(m[4])) for m in rows if m[3] != "none"]
    assert rows[0][3] == "none"  # the wall starts outside the close range
    assert len(seen) >= 5  # and walks into it
    for wall_x, distance, _ in seen:
        assert distance <= wall_x - 0.6 + 1e-9  # the platform's front face is at x = 0.6 m: a lower bound
    assert all(b[1] <= a[1] + 1e-9 for a, b in zip(seen, seen[1:]))  # closer and closer
    assert seen[-1][2] <= seen[0][2]  # the speed factor does not rise as the wall comes closer
