"""Test-scene benchmark: what Rerun logging adds per frame to the scene at its default sizes (config/test_scene.yaml:
ocean 128^2, pool 200 x 120, 1250 SPH particles, caustics on two floors and a block), against the frame itself.

Frames are made first (the scripted scene stepped at 10 frames per simulated second), then each is logged to a
file sink in a temporary directory: ``median_ms`` is one ``RerunScene.log_frame`` (shading, packing, the rr.log
calls; compression and disk writes run on rerun's own threads), ``reference_median_ms`` is making the frame
(stepping the models and the caustics), so the speed-up column reads "frame cost / logging cost". ``--sizes``
sets the number of frames (default 40; the first 5 are warm-up)."""
from __future__ import annotations

import statistics
import tempfile
import time
from pathlib import Path

from water_sim.bench import BenchResult

FRAMES = 40
WARMUP = 5
FPS = 10.0


def run(repeats: int | None = None, sizes=None):
    from water_sim.scene.__main__ import build_scene, default_config
    from water_sim.viz.rerun_scene import RerunScene
    frames_n = int(sizes[0]) if sizes else FRAMES
    scene = build_scene(default_config())
    frames, frame_ms = [], []
    for k in range(frames_n + WARMUP):
        start = time.perf_counter()
        frames.append(scene.frame(k / FPS))
        frame_ms.append(1e3 * (time.perf_counter() - start))
    with tempfile.TemporaryDirectory() as tmp:
        logger, _ = RerunScene.open(save=Path(tmp) / "bench.rrd")
        for frame in frames:
            logger.log_frame(frame)
        start = time.perf_counter()
        logger.close()
        close_ms = 1e3 * (time.perf_counter() - start)
        size_mb = (Path(tmp) / "bench.rrd").stat().st_size / 1e6
    log_ms = logger.log_ms[WARMUP:]
    optics = statistics.median(f.timings_ms["optics"] for f in frames[WARMUP:])
    yield BenchResult("scene_log_frame", len(log_ms), statistics.median(log_ms),
                      statistics.median(frame_ms[WARMUP:]), len(log_ms),
                      f"[logging per frame: median {statistics.median(log_ms):.2f} ms, max {max(log_ms):.2f} ms; "
                      f"frame incl. caustics {optics:.2f} ms; file {size_mb / len(frames):.2f} MB/frame; "
                      f"final flush {close_ms:.0f} ms]",
                      extra={"log_ms_max": round(max(log_ms), 3), "caustics_ms": round(optics, 3),
                             "mb_per_frame": round(size_mb / len(frames), 3)})
