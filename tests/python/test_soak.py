"""`closerange bench --soak` (bench.run_soak) on a short stream and short "minutes": one line per
minute with RSS and frame p50 / p99 / max, the stream looped with increasing stamps, and the RSS
growth after the first minute."""

from __future__ import annotations

from closerange import bench


def test_soak_prints_a_line_per_minute_and_loops_the_stream():
    lines: list[str] = []
    report = bench.run_soak(2, stream_seconds=0.2, print_line=lines.append, minute_s=4.0)
    rows = report["minutes"]
    assert [r["minute"] for r in rows] == [1, 2]
    assert len(lines) == 1 + 2 + 1 and lines[1].startswith("minute   1:") and "RSS" in lines[1]
    steps = report["stream_stamps"]
    assert rows[-1]["frames_total"] > steps  # looped: more frames than the stream has stamps
    for row in rows:
        assert row["frames"] > 0 and row["rss_mb"] > 0
        assert 0 < row["p50_ms"] <= row["p99_ms"] <= row["max_ms"]
    assert rows[1]["stale_frames"] == 0  # the loop's seam leaves no sensor stale
    assert report["rss_growth_mb_per_10k_frames"] is not None
