"""Screenshots of a recording with the headless native viewer (software Vulkan: Debian/Ubuntu package
``mesa-vulkan-drivers``; no display needed).

    python -m water_sim.viz.screenshot scene.rrd --time 8 --out docs/test_scene.png [--view Pool]

The viewer is spawned on a free port of its own (``ViewerClient.spawn`` silently attaches to any viewer already
listening on its port), opens the file, goes to ``sim_time`` = --time (paused) and captures the whole window or one
view (by name).
"""
from __future__ import annotations

import argparse
import shutil
import socket
import sys
import time
from pathlib import Path

LOAD_TIMEOUT_S = 60.0


def viewer_executable() -> str | None:
    """The ``rerun`` viewer of this environment (rerun-sdk installs it beside the interpreter), also when the
    venv is not activated (PATH lacks it); None: look it up on PATH."""
    candidate = Path(sys.executable).with_name("rerun")
    return str(candidate) if candidate.is_file() else shutil.which("rerun")


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def screenshot(rrd: str | Path, sim_time: float, view: str | None = None, settle_s: float = 2.0) -> bytes:
    """PNG bytes of the viewer showing ``rrd`` at ``sim_time`` (s): the whole window, or the view named ``view``.
    Raises RuntimeError when the viewer cannot start, load the file or find the view."""
    from rerun.experimental import ViewerClient
    viewer = ViewerClient.spawn(headless=True, port=free_port(), hide_welcome_screen=True,
                                executable_path=viewer_executable())
    try:
        viewer.open(str(Path(rrd).resolve()))
        deadline = time.monotonic() + LOAD_TIMEOUT_S
        state = viewer.get_state()
        while not (state.recordings and state.views):
            if time.monotonic() > deadline:
                raise RuntimeError(f"the viewer did not load {rrd} within {LOAD_TIMEOUT_S} s")
            time.sleep(0.2)
            state = viewer.get_state()
        view_id = None
        if view is not None:
            ids = {v.name: v.view_id for v in state.views}
            if view not in ids:
                raise RuntimeError(f"no view named {view!r}; views: {', '.join(sorted(ids))}")
            view_id = ids[view]
        viewer.set_time("sim_time", duration=sim_time, play_state="paused")
        time.sleep(settle_s)   # let the software renderer draw the new time
        return viewer.take_screenshot(view_id=view_id)
    finally:
        viewer.quit()


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m water_sim.viz.screenshot", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("rrd", type=Path)
    parser.add_argument("--time", type=float, default=0.0, help="sim_time to show (s)")
    parser.add_argument("--out", type=Path, required=True, help="PNG file to write")
    parser.add_argument("--view", default=None, help="capture only this view (e.g. Ocean, Pool, 'SPH tank')")
    args = parser.parse_args(argv)
    png = screenshot(args.rrd, args.time, args.view)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_bytes(png)
    print(f"{args.out}: {len(png)} bytes")
    return 0


if __name__ == "__main__":
    sys.exit(main())
