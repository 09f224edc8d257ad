#!/usr/bin/env bash
# Software Vulkan for the headless Rerun viewer (screenshots, the render test): Debian/Ubuntu's
# mesa-vulkan-drivers (llvmpipe). Idempotent: returns at once when the driver is there.
# Needs root or sudo the first time (apt-get); says so and fails otherwise.
set -euo pipefail
if compgen -G "/usr/share/vulkan/icd.d/lvp_icd*.json" >/dev/null; then
  echo "[setup] software Vulkan (mesa llvmpipe) present"
  exit 0
fi
if [[ $(id -u) == 0 ]]; then SUDO=(); elif command -v sudo >/dev/null; then SUDO=(sudo -n); else
  echo "[setup] ERROR: the headless viewer needs mesa-vulkan-drivers: run 'apt-get install mesa-vulkan-drivers' as root" >&2
  exit 1
fi
echo "[setup] installing mesa-vulkan-drivers (software Vulkan for the headless Rerun viewer)"
export DEBIAN_FRONTEND=noninteractive
"${SUDO[@]}" apt-get install -y --no-install-recommends mesa-vulkan-drivers >/dev/null 2>&1 || {
  "${SUDO[@]}" apt-get update >/dev/null 2>&1
  "${SUDO[@]}" apt-get install -y --no-install-recommends mesa-vulkan-drivers >/dev/null
}
compgen -G "/usr/share/vulkan/icd.d/lvp_icd*.json" >/dev/null \
  || { echo "[setup] ERROR: mesa-vulkan-drivers installed but no llvmpipe ICD found" >&2; exit 1; }
