"""2D WCSPH dam break, n^2 = 2 (column a wide, 2a high, against the x = 0 wall), in Martin & Moyce's (1952)
dimensionless variables Z = x_front / a and T = t sqrt(2 g / a).

Experimental points: Martin & Moyce 1952, "Part IV. An experimental study of the collapse of liquid columns on a
rigid horizontal plane", Phil. Trans. R. Soc. A 244, 312-324, Fig. 3, n^2 = 2, a = 2.25 in, as digitised in
PySPH's examples/db_exp_data.py (pypr/pysph, ``mm_data_2``); the five points up to T = 3.35 are used.
Ritter's (1892) dry-bed front is x = a + 2 sqrt(g h0) t with the initial depth h0 = 2a, i.e. Z = 1 + 2 T; the bound
asserted here, x = a + 2 sqrt(g a) t (Z = 1 + sqrt(2) T, h0 = a), is the slower, stricter one. DFSPH: test_dfsph.py.
The plot of all three solvers: ``python -m water_sim.bench.dam_break_plot --out docs/dam_break_front.svg``.

Measured (a = 0.25 m; front = max particle x + spacing/2; relative deviation from Martin & Moyce at the five
points): spacing a/20: +46 %, +47 %, +29 %, +14 %, -1 %; a/40: +39 %, +39 %, +20 %, +9 %, +4 %. The early lead is
the usual one of simulations against these data (the experiment's gate took a finite time to open, so its
time origin lags); from T ~ 2.5 on the front follows the experiment, and it stays 18-28 % behind Ritter.
PBF (default 1/60 s frames, 8 substeps, 3 iterations), a/20: +13 %, +16 %, +12 %, +9 %, +7 %; 22-37 % behind
Ritter. The Lennard-Jones baseline (lennard_jones.py) does not surge at all at this resolution: its attraction
holds the column together (Z = 1.04 -> 1.16 over the same times, -15 % to -72 %); it is not asserted here.
"""
import math

import numpy as np
import pytest

from water_sim.bench.dam_break_plot import MARTIN_MOYCE_N2_2, A, G  # T = t sqrt(2 g / a), Z = x_front / a
from water_sim.particles import ParticleFluid, SPHConfig

pytestmark = pytest.mark.validation


def front_history(solver: str, divisions: int = 20, **extra):
    dx = A / divisions
    f = ParticleFluid(SPHConfig(scene="dam_break", solver=solver, particle_spacing=dx, column_width=A,
                                column_height=2 * A, tank_length=1.25, tank_height=0.6, **extra))
    scale = math.sqrt(2 * G / A)
    rows = []
    for T, Z in MARTIN_MOYCE_N2_2:
        f.advance_to(T / scale)
        # WCSPH lands on T exactly; PBF stops within half a 1/480 s substep short of it (fluid.py)
        assert f.failed is None and f.behind_s < 0.5 / 480
        front = (float(f.positions[:, 0].max()) + 0.5 * dx) / A
        ritter = 1.0 + 2.0 * math.sqrt(G * A) * f.t / A
        rows.append((T, Z, front, ritter, f.density_error()[1]))
    return rows


def test_wcsph_dam_break_front_against_martin_moyce_and_ritter():
    rows = front_history("wcsph")
    for T, Z, front, ritter, worst_density in rows:
        assert front < 0.9 * ritter, (T, front, ritter)          # clearly slower than the dry-bed front
        dev = (front - Z) / Z
        assert -0.15 < dev < (0.55 if T < 1.5 else 0.35 if T < 2.2 else 0.2), (T, front, Z)
        assert worst_density < 0.03
    fronts = [r[2] for r in rows]
    assert np.all(np.diff(fronts) > 0)                            # the surge advances monotonically


def test_pbf_dam_break_front():
    rows = front_history("pbf")
    for T, Z, front, ritter, _ in rows:
        assert front < 0.85 * ritter, (T, front, ritter)
        assert abs(front - Z) / Z < 0.25, (T, front, Z)
    assert np.all(np.diff([r[2] for r in rows]) > 0)


def test_3d_wcsph_dam_break_surges():
    """Coarse 3D check (a/10, 2000 particles): the front leaves the wall and stays behind Ritter."""
    dx = A / 10
    f = ParticleFluid(SPHConfig(scene="dam_break", dimensions=3, particle_spacing=dx, column_width=A,
                                column_height=2 * A, tank_length=1.0, tank_height=0.6, tank_width=0.25))
    T = 2.0
    t = T / math.sqrt(2 * G / A)
    f.advance_to(t)
    front = (float(f.positions[:, 0].max()) + 0.5 * dx) / A
    assert f.failed is None
    assert 1.5 < front < 1.0 + 2.0 * math.sqrt(G * A) * t / A
