"""Soak: the full test scene (config/test_scene.yaml: FFT ocean with ripples, pool, particle fluid, scripted bodies
and disturbances) in its own ocean_node process for ``--minutes``, with a subscriber of every surface topic and a
client that samples and disturbs once a second. Every ``SAMPLE_EVERY`` seconds it records the node's resident memory
(/proc), the rate each topic arrives at, the node's step time and particle lag (from ``stats``) and the service round
trips; at the end it reports the memory growth per minute (least-squares slope after the first minute, when the
caches are warm), rates, step times, round trips and whether the node stayed up.

Rows: soak_rss (n = minutes; median_ms = growth in MB/min, extra: start/end MB), soak_rate_<topic> (median_ms =
median received rate in Hz, extra: minimum over the windows), soak_step (median_ms = node step ms),
soak_service (median_ms = p50 round trip, extra p95/max/unanswered), soak_alive (median_ms = 1 if it stayed up).
"""
from __future__ import annotations

import os
import signal
import statistics
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from water_sim.bench import BenchResult

DOMAIN_ID = 94
SAMPLE_EVERY = 10.0   # s between records
WARM_UP_S = 60.0      # growth is fitted after this (numba, FFT plans, DDS buffers settle)
TOPICS = ("ocean/height", "pool/height", "sph/particles")


def rss_mb(pid: int) -> float:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024.0
    return float("nan")


def growth_per_minute(times_s, values) -> float:
    """Least-squares slope (per minute) of ``values`` over ``times_s`` after WARM_UP_S (all of it if shorter)."""
    t, v = np.asarray(times_s, float), np.asarray(values, float)
    keep = t >= min(WARM_UP_S, 0.5 * t.max()) if t.size else t
    if keep.sum() < 2:
        return float("nan")
    return float(np.polyfit(t[keep] / 60.0, v[keep], 1)[0])


def run(repeats: int | None = None, sizes=None, minutes: float = 1.0, record: str | None = None):
    """``record``: also save the scene to this Rerun file (rerun.mode save, bounded by rerun.max_mb)."""
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from sensor_msgs.msg import Image, PointCloud2

    from water_sim.ros import messages
    from water_sim_interfaces.srv import Disturb, SampleSurface

    root = Path(__file__).resolve().parents[2]
    executable = Path(sys.executable).with_name("ocean_node")
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST", ROS_DOMAIN_ID=str(DOMAIN_ID))
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    command = [str(executable), "--ros-args", "--params-file", str(root / "config" / "test_scene.yaml")]
    if record:
        command += ["-p", "rerun.mode:=save", "-p", f"rerun.path:={record}"]
    proc = subprocess.Popen(command, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.STDOUT)
    context = Context()
    rclpy.init(context=context, domain_id=DOMAIN_ID)
    node = rclpy.create_node("soak_client", context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    counts = dict.fromkeys(TOPICS, 0)
    stats = {}

    def counter(topic):
        def callback(_msg):
            counts[topic] += 1
        return callback

    def on_stats(msg):
        stats.update({kv.key: kv.value for kv in msg.status[0].values})

    node.create_subscription(Image, "ocean/height", counter("ocean/height"), 10)
    node.create_subscription(Image, "pool/height", counter("pool/height"), 10)
    node.create_subscription(PointCloud2, "sph/particles", counter("sph/particles"), 10)
    node.create_subscription(DiagnosticArray, "stats", on_stats, 10)
    sample = node.create_client(SampleSurface, "sample_surface")
    disturb = node.create_client(Disturb, "disturb")
    request = SampleSurface.Request(surface="pool")
    request.x, request.y = messages.float64_array([152.0]), messages.float64_array([0.0])
    records, round_trips, unanswered = [], [], 0
    try:
        deadline = time.monotonic() + 180.0   # a first start may compile the numba kernels
        while counts["ocean/height"] < 5 and time.monotonic() < deadline and proc.poll() is None:
            executor.spin_once(timeout_sec=0.05)
        start = time.monotonic()
        window_start, window_counts = start, dict(counts)
        next_call = start
        while time.monotonic() - start < 60.0 * minutes and proc.poll() is None:
            executor.spin_once(timeout_sec=0.02)
            now = time.monotonic()
            if now >= next_call:
                next_call += 1.0
                for client, req in ((sample, request), (disturb, Disturb.Request(
                        target="pool", x=152.0, y=0.0, radius=0.3, strength=0.002))):
                    t0 = time.perf_counter()
                    future = client.call_async(req)
                    executor.spin_until_future_complete(future, timeout_sec=5.0)
                    if future.done():
                        round_trips.append(1e3 * (time.perf_counter() - t0))
                    else:
                        unanswered += 1
            if now - window_start >= SAMPLE_EVERY:
                rates = {t: (counts[t] - window_counts[t]) / (now - window_start) for t in TOPICS}
                records.append(dict(t=now - start, rss=rss_mb(proc.pid), step=float(stats.get("step_ms_median", "nan")),
                                    lag=float(stats.get("sph_behind_s", "nan")), **rates))
                window_start, window_counts = now, dict(counts)
        alive = proc.poll() is None
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown(context=context)
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT)
            try:
                proc.wait(timeout=20)
            except subprocess.TimeoutExpired:
                proc.kill()
    exit_code = proc.returncode
    times = [r["t"] for r in records]
    rss = [r["rss"] for r in records]
    growth = growth_per_minute(times, rss) if records else float("nan")
    yield BenchResult("soak_rss", minutes, growth, None, len(records),
                      f"MB/min after the first minute; RSS {rss[0] if rss else float('nan'):.0f} -> "
                      f"{rss[-1] if rss else float('nan'):.0f} MB", {"start_mb": rss[0] if rss else None,
                                                                     "end_mb": rss[-1] if rss else None,
                                                                     "rss_mb": [round(v) for v in rss]}, "MB/min")
    for topic in TOPICS:
        rates = [r[topic] for r in records]
        yield BenchResult(f"soak_rate_{topic.replace('/', '_')}", minutes,
                          statistics.median(rates) if rates else float("nan"), None, len(rates),
                          f"Hz received, min {min(rates) if rates else float('nan'):.1f}",
                          {"min_hz": min(rates) if rates else None}, "Hz")
    steps = [r["step"] for r in records]
    lags = [r["lag"] for r in records]
    yield BenchResult("soak_step", minutes, statistics.median(steps) if steps else float("nan"), None, len(steps),
                      f"node step ms (stats); particle lag max {max(lags) if lags else float('nan'):.3f} s",
                      {"sph_lag_max_s": max(lags) if lags else None}, "ms")
    yield BenchResult("soak_service", minutes, statistics.median(round_trips) if round_trips else float("nan"), None,
                      len(round_trips), f"round trip ms, p95 {np.percentile(round_trips, 95) if round_trips else 0:.1f}"
                      f", max {max(round_trips) if round_trips else 0:.0f}, unanswered {unanswered}",
                      {"p95_ms": float(np.percentile(round_trips, 95)) if round_trips else None,
                       "unanswered": unanswered})
    yield BenchResult("soak_alive", minutes, 1.0 if alive else 0.0, None, 1,
                      f"stayed up: {alive}; exit code after SIGINT {exit_code}", {"exit_code": exit_code}, "")
