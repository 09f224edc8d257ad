#!/usr/bin/env bash
# The whole test suite, from nothing: sets up .venv (fast when already done), lints, then runs pytest.
# Usage: scripts/test.sh [pytest args...]
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
bash scripts/setup_env.sh
.venv/bin/ruff check .        # lint first (ruff.toml); a finding fails the script before any test runs
bash scripts/setup_viewer.sh   # software Vulkan for the headless render test
# ROS traffic of the tests stays on this machine (each ROS test also picks its own ROS_DOMAIN_ID).
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
export AMENT_PREFIX_PATH="$PWD/.venv${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}"
exec .venv/bin/python -m pytest test/ -q "$@"
