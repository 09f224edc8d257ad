#!/usr/bin/env bash
# The main job, from nothing: sets up .venv (fast when already done), then runs ocean_node with the default ocean
# until stopped (Ctrl-C). Extra arguments go to the node, e.g. scripts/run.sh --ros-args --params-file f.yaml
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
bash scripts/setup_env.sh
export AMENT_PREFIX_PATH="$PWD/.venv${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}"
exec .venv/bin/ocean_node "$@"
