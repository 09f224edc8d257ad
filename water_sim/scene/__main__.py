"""``python -m water_sim.scene --duration SECONDS (--save FILE.rrd | --serve | --connect URL)``: the scripted test
scene without ROS, logged to Rerun.

Runs SECONDS of simulated time (0: until Ctrl-C) in frames of 1/--fps s, as fast as the models allow (the log's
``sim_time`` timeline is the simulated time, so the recording plays back at the right speed whatever the wall
time was). ``--save`` writes a recording file; ``--serve`` hosts a gRPC server with a bounded memory
(``--memory-limit``, oldest data dropped) and prints the viewer URL (both may be given; with --serve the process
keeps serving after the scene until Ctrl-C); ``--connect`` streams to a viewer already running at URL. The
parameters come from a ROS 2 parameter file (default: the shipped config/test_scene.yaml), read without ROS.
"""
from __future__ import annotations

import argparse
import logging
import signal
import sys
import time
from pathlib import Path

LOG = logging.getLogger("water_sim.scene")
PROGRESS_EVERY_SIM_S = 1.0
"""Progress (simulated time, frame rate, logging cost) is reported once per this much simulated time."""


def default_config() -> Path:
    """The shipped config/test_scene.yaml: the source tree, else the installed share/water_sim/config."""
    candidates = [Path(__file__).resolve().parents[2] / "config" / "test_scene.yaml",
                  Path(sys.prefix) / "share" / "water_sim" / "config" / "test_scene.yaml"]
    return next((c for c in candidates if c.is_file()), candidates[0])


def build_scene(config_file: Path):
    from water_sim.config import groups
    from water_sim.scene import CAUSTICS_BINS, TestScene
    values = groups.load_parameter_file(config_file)
    caustics = groups.CAUSTICS.build(values)
    return TestScene(groups.world_from(values), groups.SCENE.build(values), groups.LIGHT.build(values),
                     groups.CAMERA.build(values), caustics.resolution if caustics is not None else CAUSTICS_BINS)


def write_png(path: Path, rgb) -> None:
    """An 8-bit RGB PNG of a uint8 (rows, cols, 3) array (zlib only: no imaging library needed)."""
    import struct
    import zlib

    import numpy as np
    rgb = np.ascontiguousarray(rgb, dtype=np.uint8)
    rows, cols, _ = rgb.shape
    raw = b"".join(b"\x00" + rgb[r].tobytes() for r in range(rows))   # filter type 0 per row

    def chunk(kind: bytes, data: bytes) -> bytes:
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF)

    header = struct.pack(">IIBBBBB", cols, rows, 8, 2, 0, 0, 0)
    Path(path).write_bytes(b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", header) + chunk(b"IDAT", zlib.compress(raw, 9))
                           + chunk(b"IEND", b""))


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m water_sim.scene", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--duration", type=float, default=20.0, help="simulated seconds (0: until Ctrl-C)")
    parser.add_argument("--fps", type=float, default=10.0, help="logged frames per simulated second")
    parser.add_argument("--save", type=Path, default=None, help="write the recording to this .rrd file")
    parser.add_argument("--serve", action="store_true", help="serve the recording over gRPC (bounded memory)")
    parser.add_argument("--memory-limit", default="512MiB", help="memory bound of --serve (e.g. 512MiB, 2GiB)")
    parser.add_argument("--port", type=int, default=9876, help="gRPC port of --serve")
    parser.add_argument("--connect", default=None, help="stream to a running viewer at this URL instead")
    parser.add_argument("--config", type=Path, default=None, help="ROS 2 parameter YAML (default: test_scene)")
    parser.add_argument("--camera-png", type=Path, default=None, help="also write the camera's last image (PNG)")
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(name)s: %(message)s")
    if not (args.save or args.serve or args.connect):
        parser.error("give a sink: --save FILE.rrd, --serve or --connect URL")
    if not (args.duration >= 0.0 and 0.5 <= args.fps <= 120.0):
        parser.error("--duration must be >= 0 and --fps in [0.5, 120]")
    if args.duration == 0.0 and args.save and not args.serve:
        LOG.warning("--duration 0 with --save: the file grows until Ctrl-C")
    config = args.config or default_config()
    try:
        scene = build_scene(config)
    except (OSError, ValueError) as error:
        LOG.error("cannot build the scene from %s: %s", config, error)
        return 2

    from water_sim.viz.rerun_scene import RerunScene
    try:
        logger, url = RerunScene.open(save=args.save, serve=args.serve, memory_limit=args.memory_limit,
                                      connect=args.connect, grpc_port=args.port)
    except (OSError, ValueError, RuntimeError) as error:
        LOG.error("cannot open the Rerun sink: %s", error)
        return 2
    if args.serve:
        LOG.info("serving at %s  (view it: rerun --connect %s)", url, url)
    if args.save:
        LOG.info("recording to %s  (view it: rerun %s)", args.save, args.save)

    stop = {"now": False}
    signal.signal(signal.SIGTERM, lambda *_: stop.update(now=True))
    frames = int(round(args.duration * args.fps)) if args.duration > 0 else None
    start = time.perf_counter()
    report_every = max(1, int(round(PROGRESS_EVERY_SIM_S * args.fps)))
    k = 0
    last_image = None
    try:
        while not stop["now"] and (frames is None or k <= frames):
            t = k / args.fps
            frame = scene.frame(t)
            last_image = frame.camera if frame.camera is not None else last_image
            logger.log_frame(frame, progress={"frame_rate_hz": k / max(time.perf_counter() - start, 1e-9)})
            k += 1
            if k % report_every == 1 and k > 1:
                now = time.perf_counter()
                LOG.info("sim_time %.2f s, %.1f frames/s (%.2fx real time), logging %.2f ms/frame",
                         t, k / (now - start), t / (now - start), logger.log_ms[-1])
        for line in scene.log:
            LOG.info("script: %s", line)
        if args.camera_png and last_image is not None:
            write_png(args.camera_png, last_image.image)
            LOG.info("camera image written to %s", args.camera_png)
        wall = time.perf_counter() - start
        LOG.info("done: %d frames, %.2f s simulated in %.1f s wall", k, (k - 1) / args.fps, wall)
        if args.serve:
            LOG.info("still serving at %s; Ctrl-C to stop", url)
            while not stop["now"]:
                time.sleep(0.2)
    except KeyboardInterrupt:
        pass
    finally:
        logger.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
