"""Node throughput: ocean_node in its own process publishing ocean/height and ocean/surface; a subscriber here
counts what arrives and how late (arrival wall time minus header stamp, the time of the state, so latency includes
computing the frame, serialising and transport); then sample_surface round trips with 10^4 points.

Rows: node_height / node_surface (n = grid size; median_ms = p50 latency; rate_hz, received_fraction = received /
published, p95_ms), node_sample_surface (n = points; median_ms = round trip).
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

CASES = ((256, 60.0), (512, 30.0), (256, 1.0))   # the last: sample_surface on a node that is nearly idle
MEASURE_SECONDS = 8.0
DOMAIN_ID = 93
SAMPLE_POINTS = 10_000


def _result(bench, n, median, repeats, note="", **extra) -> BenchResult:
    return BenchResult(bench, n, median, None, repeats, note, extra)


def run(repeats: int | None = None, sizes=None):
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from sensor_msgs.msg import Image, PointCloud2

    from water_sim.ros import messages
    from water_sim_interfaces.srv import SampleSurface

    cases = [c for c in CASES if not sizes or c[0] in sizes]
    executable = Path(sys.executable).with_name("ocean_node")
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST", ROS_DOMAIN_ID=str(DOMAIN_ID))
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    for n, rate in cases:
        proc = subprocess.Popen([str(executable), "--ros-args", "-p", f"ocean.grid_size:={n}",
                                 "-p", f"ocean.patch_size:={float(n)}", "-p", f"publish_rate:={rate}"],
                                env=env, stdout=subprocess.DEVNULL, stderr=subprocess.STDOUT)
        context = Context()
        rclpy.init(context=context, domain_id=DOMAIN_ID)
        node = rclpy.create_node("bench_subscriber", context=context)
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(node)
        arrivals = {"height": [], "surface": []}
        published_rates = []

        def keep(kind):
            def callback(msg):
                arrivals[kind].append((time.time(), messages.seconds_from_stamp(msg.header.stamp)))
            return callback

        def on_stats(msg):
            values = {kv.key: kv.value for kv in msg.status[0].values}
            published_rates.append(float(values["publish_rate_hz"]))

        node.create_subscription(Image, "ocean/height", keep("height"), 10)
        node.create_subscription(PointCloud2, "ocean/surface", keep("surface"), 10)
        node.create_subscription(DiagnosticArray, "stats", on_stats, 10)
        try:
            deadline = time.monotonic() + 180.0    # first start may compile the numba kernels
            while (len(arrivals["surface"]) < 10 or len(published_rates) < 1) and time.monotonic() < deadline:
                executor.spin_once(timeout_sec=0.05)
            for kind in arrivals:
                arrivals[kind].clear()
            published_rates.clear()
            start = time.monotonic()
            while time.monotonic() - start < MEASURE_SECONDS:
                executor.spin_once(timeout_sec=0.01)
            node_rate = statistics.median(published_rates) if published_rates else float("nan")
            for kind in (("height", "surface") if rate > 1.0 else ()):
                rows = arrivals[kind]
                latency = np.array([1e3 * (a - s) for a, s in rows])
                received_rate = len(rows) / MEASURE_SECONDS
                yield _result(f"node_{kind}", n, float(np.median(latency)) if rows else float("nan"), len(rows),
                              f"target {rate:g} Hz: received {received_rate:.1f} Hz, node published "
                              f"{node_rate:.1f} Hz, p95 {np.percentile(latency, 95) if rows else float('nan'):.1f} ms",
                              rate_hz=round(received_rate, 2), published_rate_hz=round(node_rate, 2),
                              received_fraction=round(min(1.0, received_rate / node_rate), 4) if rows else 0.0,
                              p95_ms=round(float(np.percentile(latency, 95)), 3) if rows else None)
            if n == 256:
                client = node.create_client(SampleSurface, "sample_surface")
                client.wait_for_service(timeout_sec=30.0)
                rng = np.random.default_rng(0)
                request = SampleSurface.Request(surface="ocean")
                request.x = messages.float64_array(rng.uniform(-n / 2, n / 2, SAMPLE_POINTS))
                request.y = messages.float64_array(rng.uniform(-n / 2, n / 2, SAMPLE_POINTS))
                times = []
                for i in range((repeats or 20) + 2):
                    t0 = time.perf_counter()
                    future = client.call_async(request)
                    executor.spin_until_future_complete(future, timeout_sec=30.0)
                    if not (future.done() and future.result().success):
                        raise RuntimeError("sample_surface failed during the benchmark")
                    if i >= 2:
                        times.append(1e3 * (time.perf_counter() - t0))
                yield _result("node_sample_surface", SAMPLE_POINTS, statistics.median(times), len(times),
                              f"round trip, stamp = now (a new time each call), N = 256 ocean publishing at "
                              f"{rate:g} Hz", publish_rate_hz=rate)
        finally:
            executor.shutdown()
            node.destroy_node()
            rclpy.try_shutdown(context=context)
            proc.send_signal(signal.SIGINT)
            try:
                proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                proc.kill()
