"""``python -m water_sim.warmup`` fills numba's cache so that a fresh process compiles nothing on the node's paths.

Both processes use a temporary NUMBA_CACHE_DIR (the working tree's cache stays untouched). Compilation is detected
without timing: numba broadcasts a "numba:compile" event for every compilation (a cache miss, never for a cache
load), and every dispatcher counts its cache loads and misses (``Dispatcher.stats``)."""
import json
import os
import subprocess
import sys

import pytest

pytestmark = pytest.mark.validation

FRESH_PROCESS = r"""
import gc, json
import numba
import numpy as np
from numba.core import event
from numba.core.dispatcher import Dispatcher

compiled = []
class Recorder(event.Listener):
    def on_start(self, e):
        f = e.data["dispatcher"].py_func
        compiled.append(f"{f.__module__}.{f.__qualname__}{tuple(map(str, e.data['args']))}")
    def on_end(self, e):
        pass
event.register("numba:compile", Recorder())

from water_sim.particles.fluid import ParticleFluid
from water_sim.particles.scenes import SPHConfig
from water_sim.particles.solvers import SOLVERS
from water_sim.surfaces.ocean import OceanConfig, build_ocean

ocean = build_ocean(OceanConfig(model="fft"))   # the node's default ocean: 256^2
ocean.grid(1.0)
ocean.height_map(1.0)
x = np.frombuffer(np.linspace(-50.0, 50.0, 100).tobytes())   # what the node's sample service passes
ocean.sample(x, x[::-1].copy(), 1.0)
after = {"ocean": list(compiled)}
for solver in SOLVERS:
    ParticleFluid(SPHConfig(solver=solver)).advance_to(1.0 / 60.0, max_steps=1)
    after[solver] = compiled[len(sum(after.values(), [])):]

ours = [o for o in gc.get_objects() if isinstance(o, Dispatcher) and o.py_func.__module__.startswith("water_sim.")]
result = {"compiled": after,
          "cache_hits": sum(sum(d.stats.cache_hits.values()) for d in ours),
          "cache_misses": sorted(f"{d.py_func.__qualname__}{sig}" for d in ours for sig in d.stats.cache_misses)}
numba.njit(lambda a: a + 1)(1)                  # the detector itself: this must be seen
result["probe_seen"] = len(compiled) == len(sum(after.values(), [])) + 1
print(json.dumps(result))
"""


def _run(args, cache_dir, timeout):
    env = dict(os.environ, NUMBA_CACHE_DIR=str(cache_dir))
    proc = subprocess.run([sys.executable, *args], env=env, capture_output=True, text=True, timeout=timeout)
    assert proc.returncode == 0, f"{args} exited {proc.returncode}:\n{proc.stdout[-3000:]}\n{proc.stderr[-3000:]}"
    return proc


def test_warmup_leaves_nothing_to_compile(tmp_path):
    warm = _run(["-m", "water_sim.warmup"], tmp_path, timeout=600)
    assert "warm-up done" in warm.stderr
    assert any(tmp_path.rglob("*.nbc")), "the warm-up wrote no numba cache files"

    result = json.loads(_run(["-c", FRESH_PROCESS], tmp_path, timeout=300).stdout.strip().splitlines()[-1])
    assert result["probe_seen"], "the numba:compile event recorder did not see a deliberate compilation"
    assert result["cache_hits"] > 0, "no kernel was loaded from the cache: the paths ran no numba code?"
    assert result["compiled"] == {k: [] for k in result["compiled"]}, "compiled in a fresh process after warm-up"
    assert result["cache_misses"] == []
