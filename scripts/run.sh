#!/usr/bin/env bash
# The main job, from nothing: sets up .venv (fast when already done), then runs the test scene, every model at
# once (ocean, pool with bodies, SPH dam break, caustics), for DURATION simulated seconds (default 20; 0 = until
# Ctrl-C). It writes recordings/test_scene.rrd and serves the recording (gRPC, memory bounded) for a viewer:
# it prints the `rerun ...` command to connect, and keeps serving after the scene until Ctrl-C.
# Usage: scripts/run.sh [DURATION] [more python -m water_sim.scene options]
#   the ROS node instead: .venv/bin/ocean_node --ros-args --params-file config/test_scene.yaml -p rerun.mode:=serve
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
bash scripts/setup_env.sh
DURATION=${1:-20}
shift || true
exec .venv/bin/python -m water_sim.scene --duration "$DURATION" --save recordings/test_scene.rrd --serve "$@"
