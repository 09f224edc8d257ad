"""``ParticleFluid``: a particle-water body built from an ``SPHConfig`` (scenes.py) and advanced in simulated time.

Time: ``advance_to(t)`` runs the solver's own steps (WCSPH, DFSPH: adaptive CFL step; PBF: frame_dt / substeps;
LJ: fixed step) and shortens only the last one to land exactly on t; PBF never takes a step shorter than half its
substep (v = (x* - x) / dt would turn a sliver of a step's position corrections into huge velocities), so it may
stop up to half a substep short of t and says so in behind_s (the next call catches up). It never skips or
stretches time: when a call
would need more than ``max_steps`` steps or ``max_wall_s`` seconds of wall time it stops where it is, and
``behind_s`` says how far the fluid lags the requested time (0 when it got there).
Blow-up guard: after every step the maximum speed is checked; a non-finite value or a speed above MAX_SPEED
(m/s; a 1 m dam break reaches ~5 m/s, impacts ~10 m/s) restores the last good state (taken every
SNAPSHOT_EVERY steps and at every call) and stops the fluid with ``failed`` set to the reason; advance_to then
only reports how far behind it is. No numerical exception escapes advance_to.
"""
from __future__ import annotations

import math
import time

import numpy as np

from water_sim.particles.scenes import SPHConfig, build_scene
from water_sim.particles.solvers import SOLVERS

MAX_SPEED = 50.0
MAX_DISTURB_SPEED = 10.0
"""m/s: a push may not make any particle faster than this (a 1 m dam break reaches ~5 m/s), so pushes cannot add up
to the blow-up speed MAX_SPEED."""
MAX_STEPS_PER_CALL = 200_000
SNAPSHOT_EVERY = 200


class ParticleFluid:
    def __init__(self, config: SPHConfig):
        if not isinstance(config, SPHConfig):
            raise TypeError(f"config must be an SPHConfig, got {type(config).__name__}")
        self.config = config
        self.reset()

    # --- construction --------------------------------------------------------------------------------

    def _make_solver(self):
        geometry = build_scene(self.config)
        self._geometry = geometry
        return SOLVERS[self.config.solver].from_scene(geometry, self.config)

    def reset(self) -> None:
        """Back to the scene's initial state at t = 0."""
        self.solver = self._make_solver()
        self._t = 0.0
        self.behind_s = 0.0
        self.failed: str | None = None
        self.steps = 0
        self._snapshot = (self._t, self.solver.state())

    # --- time ------------------------------------------------------------------------------------------

    @property
    def t(self) -> float:
        return self._t

    def advance_to(self, t: float, max_steps: int = MAX_STEPS_PER_CALL, max_wall_s: float | None = None) -> int:
        """Advance to simulated time t (>= self.t); returns the number of steps taken (see module doc)."""
        t = float(t)
        if not math.isfinite(t) or t < self._t - 1e-12:
            raise ValueError(f"t must be finite and >= current time {self._t}, got {t}")
        if max_wall_s is not None and not (max_wall_s > 0):
            raise ValueError("max_wall_s must be > 0")
        if self.failed:
            self.behind_s = t - self._t
            return 0
        start = time.perf_counter()
        self._snapshot = (self._t, self.solver.state())
        n = 0
        while t - self._t > 1e-12:
            if t - self._t < self.solver.min_step:
                break          # PBF: a sliver of a step would turn position corrections into huge velocities
            if n >= max_steps or (max_wall_s is not None and time.perf_counter() - start > max_wall_s):
                break
            try:
                dt = self.solver.step(t - self._t)
                speed = self.solver.max_speed()
            except (FloatingPointError, ZeroDivisionError, OverflowError, ValueError) as exc:   # defensive
                speed, dt = math.nan, 0.0
                reason = f"solver error {exc!r}"
            else:
                reason = None
            if reason or not math.isfinite(speed) or speed > MAX_SPEED:
                self._t, state = self._snapshot
                self.solver.restore(state)
                self.failed = reason or (f"blow-up at t = {self._t + dt:.4f} s: max speed {speed} m/s "
                                         f"(limit {MAX_SPEED}); state restored to t = {self._t:.4f} s")
                break
            self._t = self._t + dt if t - (self._t + dt) > 1e-12 else t
            n += 1
            self.steps += 1
            if n % SNAPSHOT_EVERY == 0:
                self._snapshot = (self._t, self.solver.state())
        self.behind_s = max(0.0, t - self._t)
        return n

    # --- state (particle order = the scene's initial order) --------------------------------------------

    @property
    def n_particles(self) -> int:
        return self.solver.n

    def _unsort(self, arr):
        out = np.empty_like(arr)
        out[..., self.solver.ids] = arr
        return out

    def _world(self, internal3):
        """(3, n) internal -> (n, 3) world float32, z up."""
        o = np.asarray(self.config.origin, np.float32)
        n = internal3.shape[1]
        out = np.empty((n, 3), np.float32)
        if self.config.dimensions == 2:
            out[:, 0] = internal3[0] + o[0]
            out[:, 1] = o[1]
            out[:, 2] = internal3[1] + o[2]
        else:
            out[:] = internal3.T + o
        return out

    @property
    def positions(self) -> np.ndarray:
        return self._world(self._unsort(self.solver.x))

    @property
    def velocities(self) -> np.ndarray:
        v = self._unsort(self.solver.v)
        if self.config.dimensions == 2:
            return np.stack([v[0], np.zeros_like(v[0]), v[1]], axis=1)
        return np.ascontiguousarray(v.T)

    @property
    def boundary_positions(self) -> np.ndarray:
        return self._world(self.solver.boundary.pos)

    @property
    def density(self) -> np.ndarray:
        return self._unsort(self.solver.rho)

    @property
    def pressure(self) -> np.ndarray | None:
        """Pa, or None for a solver without a pressure (PBF, Lennard-Jones: ParticleSolver.has_pressure)."""
        return self._unsort(self.solver.p) if self.solver.has_pressure else None

    @property
    def rest_density(self) -> float:
        return self.solver.rho0

    def density_error(self, kind: str = "compression") -> tuple[float, float]:
        """(mean, max) density error of the fluid particles from the last density evaluation.

        kind="compression" (default): max(rho/rho0 - 1, 0). Only compression counts: a free-surface particle's
        density deficit is the truncated kernel (missing neighbours), not solver error; this is the measure of
        Becker & Teschner 2007 / Ihmsen et al. 2014. kind="absolute": |rho/rho0 - 1| over all fluid particles,
        which the free surface dominates (its max is ~0.5 for any solver)."""
        if kind not in ("compression", "absolute"):
            raise ValueError(f"kind must be 'compression' or 'absolute', got {kind!r}")
        e = self.solver.rho.astype(np.float64) / self.solver.rho0 - 1.0
        e = np.maximum(e, 0.0) if kind == "compression" else np.abs(e)
        return (float(e.mean()), float(e.max())) if e.size else (0.0, 0.0)

    # --- interaction -------------------------------------------------------------------------------------

    def disturb(self, x: float, y: float, radius: float, strength: float) -> int:
        """Radial horizontal velocity impulse: particles within horizontal distance ``radius`` of (x, y) gain
        strength (1 - d/radius) m/s away from the point (toward it if strength < 0). Returns how many."""
        x, y, radius, strength = (float(a) for a in (x, y, radius, strength))
        if not all(math.isfinite(a) for a in (x, y, radius, strength)):
            raise ValueError("disturb arguments must be finite")
        cfg = self.config
        o = cfg.origin
        if not (o[0] <= x <= o[0] + cfg.tank_length) or (
                cfg.dimensions == 3 and not (o[1] <= y <= o[1] + cfg.tank_width)):
            raise ValueError(f"disturbance point ({x}, {y}) lies outside the tank")
        if not (0.0 < radius <= max(cfg.tank_length, cfg.tank_width)):
            raise ValueError(f"radius must be in (0, tank size] m, got {radius}")
        if abs(strength) > MAX_DISTURB_SPEED:
            raise ValueError(f"|strength| must be <= {MAX_DISTURB_SPEED:g} m/s, got {strength}")
        if self.failed:
            raise ValueError(f"the particle fluid has stopped ({self.failed}); reset it first")
        s = self.solver
        dx = s.x[0] + np.float32(o[0]) - np.float32(x)
        if cfg.dimensions == 3:
            dy = s.x[1] + np.float32(o[1]) - np.float32(y)
        else:
            dy = np.full_like(dx, np.float32(o[1] - y))
        d = np.sqrt(dx * dx + dy * dy)
        hit = d < radius
        if not np.any(hit):
            return 0
        w = strength * (1.0 - d[hit] / radius) / np.maximum(d[hit], 1e-6)
        pushed = s.v[:, hit].copy()
        pushed[0] += (w * dx[hit]).astype(np.float32)
        if cfg.dimensions == 3:
            pushed[1] += (w * dy[hit]).astype(np.float32)
        fastest = float(np.sqrt((pushed.astype(np.float64) ** 2).sum(axis=0)).max())
        if fastest > MAX_DISTURB_SPEED:
            raise ValueError(f"the push would move particles at {fastest:.3g} m/s > {MAX_DISTURB_SPEED:g} m/s (the "
                             f"fluid is already moving there; wait or push less)")
        s.v[:, hit] = pushed
        return int(hit.sum())
