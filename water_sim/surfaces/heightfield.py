"""Interactive height-field water: columns u[i, j] with vertical velocity v[i, j] (Mueller-Fischer, "Fast Water
Simulation for Games Using Height Fields", GDC 2008).

Update (the talk's semi-implicit Euler, which is the leapfrog scheme u^{n+1} - 2u^n + u^{n-1} = dt^2 c^2 L u^n):
    v += dt c^2 (u_E + u_W + u_N + u_S - 4 u) / dx^2;  v *= exp(-damping dt);  u += dt v.
The 2D scheme is stable only for c dt / dx <= 1/sqrt(2) (docs/references.md, section Height field; the talk's
c < dx/dt is the 1D bound), so the solver runs fixed internal steps below that bound and sub-steps in
simulation time.

Walls are faces of zero conductance: the Laplacian is a sum of face fluxes w (u_n - u), w = 1 between two water
cells and 0 at a wall or obstacle (the Neumann ghost cell u_ghost = u). Every flux enters one cell and leaves its
neighbour, so sum(u) is conserved to round-off (kept so in float32 by an exact-sum correction, see _steps).
Absorbing edges use the first-order Engquist-Majda condition u_t + c u_n = 0 in Mur's discretisation
u_0^{n+1} = u_1^n + (c dt - dx)/(c dt + dx) (u_1^{n+1} - u_0^n) (Mur 1981, IEEE Trans. EMC 23(4)): exact at
normal incidence for c dt = dx, and at the default Courant number 0.64 a well-resolved normal-incidence pulse
leaves 5e-7 of its energy behind (test_heightfield); oblique waves reflect more (first order in the angle).
Edges can be chosen per side (west, east, south, north).
"""
from __future__ import annotations

import math

import numba as nb
import numpy as np

from water_sim.constants import GRAVITY, WATER_DENSITY
from water_sim.jit import serial_twin
from water_sim.scene_clock import check_not_before, steps_at
from water_sim.surfaces.base import (
    PatchGeometry,
    SurfaceGrid,
    SurfaceSample,
    WaterSurface,
    validate_points,
    validate_time,
)

MAX_CELLS_PER_SIDE = 4096
MAX_STEPS_PER_CALL = 100_000
"""advance_to/step refuse more internal steps than this in one call (a guard against a huge time jump)."""
DEFAULT_CFL = 0.9 / math.sqrt(2.0)
"""c dt / dx of the default time step: 90% of the 2D stability bound 1/sqrt(2)."""
PARALLEL_FROM_CELLS = 1024 * 1024
"""A parallel region costs ~50 us with OMP_WAIT_POLICY=PASSIVE (docs/performance.md, sections Threads and
Reference timings: 2 threads lose at 512^2)."""
FLUSH_BELOW = 1e-30
"""u and v below this (m, m/s) are set to 0: the exponentially small precursors ahead of a wave front otherwise
become float32 subnormals, which run ~100x slower on x86 (measured 0.11 -> 0.25 ms per 512^2 step with a few
thousand such cells). 1e-30 m is 23 orders below any visible wave; the volume it removes is caught by the
exact-sum correction."""


def grid_shape(size_x: float, size_y: float, resolution: float) -> tuple[int, int]:
    """(rows, cols) of a height field of this size and cell (what HeightField builds; also for estimates)."""
    return int(round(size_y / resolution)), int(round(size_x / resolution))


def default_time_step(resolution: float, wave_speed: float) -> float:
    """The step HeightField takes by default: DEFAULT_CFL resolution / c."""
    return DEFAULT_CFL * resolution / wave_speed


def _steps(u, v, wx, wy, wet, wet_cells, k, dt, damp, mur, absorb, n_steps, first_step, sums, uniform):
    """n_steps leapfrog steps in place. u: (ny+2, nx+2) with a ghost ring (read only through zero-conductance faces,
    kept 0); v: (ny, nx); wx: (ny, nx+1) conductance of the face west of column j; wy: (ny+1, nx) south of row i;
    absorb: (4,) int flags west/east/south/north for Mur edges with coefficient mur = (c dt - dx)/(c dt + dx).
    ``uniform`` (no obstacles): the ghost ring is refilled with the edge values each step (the same Neumann walls)
    and the Laplacian is the plain 5-point stencil, which saves the four conductance loads per cell.
    One output row per inner loop so the loops vectorise; values below FLUSH_BELOW are flushed to 0 (a select,
    which vectorises).

    Volume: every flux cancels in exact arithmetic, but the float32 round-off of sum(v) random-walks and u
    integrates it twice (measured 1.6e-4 relative drift of sum(u) after 5000 steps of a 300^2 pool, as a
    random-walk estimate predicts). With all edges reflecting the exact sums are known: sum(v) only decays by damp
    and sum(u) grows by dt sum(v). ``sums`` = [sum v, sum u] (float64) carries them; each step the measured
    deviation (pure round-off) is taken out of one water cell (``wet_cells``, flat indices, rotating with the step
    count so it stays deterministic). Spread over all cells it would be below half an ulp and vanish. Then sum(u)
    stays within the float32 round-off of one summation of the grid instead of drifting."""
    ny, nx = v.shape
    row_sum = np.zeros(ny, np.float32)
    correct = absorb[0] + absorb[1] + absorb[2] + absorb[3] == 0
    old_w = np.empty((2, ny), np.float32)
    old_e = np.empty((2, ny), np.float32)
    old_s = np.empty((2, nx), np.float32)
    old_n = np.empty((2, nx), np.float32)
    four = np.float32(4.0)
    zero = np.float32(0.0)
    tiny = np.float32(FLUSH_BELOW)
    for step in range(n_steps):
        if uniform:
            for j in range(nx + 2):
                u[0, j] = u[1, j]
                u[ny + 1, j] = u[ny, j]
            for i in range(ny + 2):
                u[i, 0] = u[i, 1]
                u[i, nx + 1] = u[i, nx]
        for i in nb.prange(ny):
            if uniform:
                us = u[i]
                uc = u[i + 1]
                un = u[i + 2]
                vi = v[i]
                for j in range(nx):
                    x = (vi[j] + k * (uc[j + 2] + uc[j] + un[j + 1] + us[j + 1] - four * uc[j + 1])) * damp
                    vi[j] = x if abs(x) >= tiny else zero
                s = np.float32(0.0)
                for j in range(nx):
                    s += vi[j]
                row_sum[i] = s
                continue
            us = u[i]
            uc = u[i + 1]
            un = u[i + 2]
            wxi = wx[i]
            wys = wy[i]
            wyn = wy[i + 1]
            vi = v[i]
            for j in range(nx):
                c = uc[j + 1]
                lap = (wxi[j + 1] * (uc[j + 2] - c) + wxi[j] * (uc[j] - c)
                       + wyn[j] * (un[j + 1] - c) + wys[j] * (us[j + 1] - c))
                x = (vi[j] + k * lap) * damp
                vi[j] = x if abs(x) >= tiny else zero
            s = np.float32(0.0)
            for j in range(nx):
                s += vi[j]
            row_sum[i] = s
        cell = wet_cells[(first_step + step) % wet_cells.size]
        ci = cell // nx
        cj = cell - ci * nx
        sums[0] *= damp
        if correct:
            total = 0.0
            for i in range(ny):
                total += row_sum[i]
            v[ci, cj] -= np.float32(total - sums[0])
        # Mur needs the edge and first-interior values of the old time level.
        for i in range(ny):
            old_w[0, i] = u[i + 1, 1]
            old_w[1, i] = u[i + 1, 2]
            old_e[0, i] = u[i + 1, nx]
            old_e[1, i] = u[i + 1, nx - 1]
        for j in range(nx):
            old_s[0, j] = u[1, j + 1]
            old_s[1, j] = u[2, j + 1]
            old_n[0, j] = u[ny, j + 1]
            old_n[1, j] = u[ny - 1, j + 1]
        for i in nb.prange(ny):
            uc = u[i + 1]
            vi = v[i]
            for j in range(nx):
                x = uc[j + 1] + dt * vi[j]
                uc[j + 1] = x if abs(x) >= tiny else zero
            s = np.float32(0.0)
            for j in range(nx):
                s += uc[j + 1]
            row_sum[i] = s
        sums[1] += dt * sums[0]
        if correct:
            total = 0.0
            for i in range(ny):
                total += row_sum[i]
            u[ci + 1, cj + 1] -= np.float32(total - sums[1])
        # Mur: u0^{n+1} = u1^n + m (u1^{n+1} - u0^n); v follows so that u += dt v stays true at the edge.
        if absorb[0]:
            for i in range(ny):
                new = (old_w[1, i] + mur * (u[i + 1, 2] - old_w[0, i])) * wet[i, 0]
                v[i, 0] = (new - old_w[0, i]) / dt
                u[i + 1, 1] = new
        if absorb[1]:
            for i in range(ny):
                new = (old_e[1, i] + mur * (u[i + 1, nx - 1] - old_e[0, i])) * wet[i, nx - 1]
                v[i, nx - 1] = (new - old_e[0, i]) / dt
                u[i + 1, nx] = new
        if absorb[2]:
            for j in range(nx):
                new = (old_s[1, j] + mur * (u[2, j + 1] - old_s[0, j])) * wet[0, j]
                v[0, j] = (new - old_s[0, j]) / dt
                u[1, j + 1] = new
        if absorb[3]:
            for j in range(nx):
                new = (old_n[1, j] + mur * (u[ny - 1, j + 1] - old_n[0, j])) * wet[ny - 1, j]
                v[ny - 1, j] = (new - old_n[0, j]) / dt
                u[ny, j + 1] = new


_OPTIONS = dict(cache=True, fastmath=True, error_model="numpy", nogil=True)
_STEPS = (nb.njit(**_OPTIONS)(serial_twin(_steps)), nb.njit(parallel=True, **_OPTIONS)(_steps))


@nb.njit(inline="always", **_OPTIONS)
def _water(wet, i, j):
    return 0 <= i < wet.shape[0] and 0 <= j < wet.shape[1] and wet[i, j] != 0


@nb.njit(inline="always", **_OPTIONS)
def _in_foot(foot, a, b):
    return 0 <= a < foot.shape[0] and 0 <= b < foot.shape[1] and foot[a, b] != 0


@nb.njit(inline="always", **_OPTIONS)
def _next_to_foot(foot, a, b):
    """Whether cell (a, b) of the window touches the footprint (8-neighbourhood)."""
    for da in range(-1, 2):
        for db in range(-1, 2):
            if _in_foot(foot, a + da, b + db):
                return True
    return False


@nb.njit(**_OPTIONS)
def _couple(u, wet, delta, foot, i0, j0):
    """Mueller-Fischer coupling on a window: lower the water columns of the footprint (foot != 0) by delta and
    spread the removed volume evenly over the water cells of the 1-cell (8-neighbour) ring around the footprint.
    u: (ny+2, nx+2) ghost-padded; delta/foot: (h, w) at rows i0.., cols j0... Returns the ring size (0: nothing
    changed, the volume had nowhere to go)."""
    ny, nx = wet.shape
    h, w = delta.shape
    removed = 0.0
    ring = 0
    for a in range(-1, h + 1):          # pass 1: the volume to move and the ring it goes to
        for b in range(-1, w + 1):
            if _water(wet, i0 + a, j0 + b):
                if _in_foot(foot, a, b):
                    removed += delta[a, b]
                elif _next_to_foot(foot, a, b):
                    ring += 1
    if ring == 0:
        return 0
    share = np.float32(removed / ring)
    for a in range(-1, h + 1):          # pass 2: move it
        for b in range(-1, w + 1):
            if _water(wet, i0 + a, j0 + b):
                if _in_foot(foot, a, b):
                    u[i0 + a + 1, j0 + b + 1] -= delta[a, b]
                elif _next_to_foot(foot, a, b):
                    u[i0 + a + 1, j0 + b + 1] += share
    return ring


def _positive(name: str, value, upper: float = math.inf) -> float:
    value = float(value)
    if not (math.isfinite(value) and 0.0 < value <= upper):
        raise ValueError(f"{name} must be finite and in (0, {upper}], got {value}")
    return value


def _parse_boundary(boundary) -> tuple[str, str, str, str]:
    """'reflect' | 'absorb' for all edges, or a 4-sequence per edge (west, east, south, north)."""
    kinds = (boundary,) * 4 if isinstance(boundary, str) else tuple(boundary)
    if len(kinds) != 4 or any(k not in ("reflect", "absorb") for k in kinds):
        raise ValueError(f"boundary must be 'reflect', 'absorb' or 4 of them (west, east, south, north), "
                         f"got {boundary!r}")
    return kinds


class HeightField(WaterSurface):
    """Interactive pool of ``size_x`` x ``size_y`` metres of water ``depth`` deep, square cells of ``resolution``.

    ``height`` (ny, nx) float32 is the surface elevation above the rest level z = 0, ``velocity`` its vertical
    velocity; cell centres at origin + (j + 0.5) resolution (PatchGeometry). Wave speed c = sqrt(g depth) (the
    shallow-water limit, docs/references.md, section Dispersion) unless ``wave_speed`` is given; ``damping`` is a
    rate (1/s): v *= exp(-damping dt) each step. ``obstacles`` (ny, nx) bool marks dry cells (reflecting walls,
    kept at u = 0).
    Simulation time only moves forward; the state after advancing to t depends only on floor(t / dt).
    """

    def __init__(self, size_x: float, size_y: float, resolution: float, depth: float,
                 origin: tuple[float, float] = (0.0, 0.0), damping: float = 0.0, boundary="reflect",
                 wave_speed: float | None = None, time_step: float | None = None, obstacles=None):
        resolution = _positive("resolution", resolution)
        size_x = _positive("size_x", size_x)
        size_y = _positive("size_y", size_y)
        ny, nx = grid_shape(size_x, size_y, resolution)
        if not (3 <= nx <= MAX_CELLS_PER_SIDE and 3 <= ny <= MAX_CELLS_PER_SIDE):
            raise ValueError(f"grid must have 3..{MAX_CELLS_PER_SIDE} cells per side, got {ny} x {nx}")
        self.depth = _positive("depth", depth)
        origin = tuple(float(o) for o in origin)
        if len(origin) != 2 or not all(math.isfinite(o) for o in origin):
            raise ValueError(f"origin must be 2 finite numbers, got {origin}")
        damping = float(damping)
        if not (math.isfinite(damping) and damping >= 0.0):
            raise ValueError(f"damping must be a finite rate >= 0 (1/s), got {damping}")
        self.boundary = _parse_boundary(boundary)
        c = math.sqrt(GRAVITY * self.depth) if wave_speed is None else _positive("wave_speed", wave_speed)
        bound = resolution / (c * math.sqrt(2.0))
        if time_step is None:
            dt = default_time_step(resolution, c)
        else:
            dt = _positive("time_step", time_step)
            if dt > bound:
                raise ValueError(f"time_step {dt} s exceeds the 2D stability bound dx / (c sqrt 2) = {bound:.6g} s "
                                 f"(c = {c:.4g} m/s, dx = {resolution} m)")
        wet = np.ones((ny, nx), dtype=bool)
        if obstacles is not None:
            obstacles = np.asarray(obstacles)
            if obstacles.shape != (ny, nx) or obstacles.dtype != bool:
                raise ValueError(f"obstacles must be a bool array of shape {(ny, nx)}, got {obstacles.dtype} "
                                 f"{obstacles.shape}")
            if obstacles.all():
                raise ValueError("obstacles cover the whole pool")
            wet = ~obstacles
        self._geometry = PatchGeometry(origin, resolution, (ny, nx))
        self.wave_speed = c
        self.time_step = dt
        self.damping = damping
        self.wet = wet
        self.wet.flags.writeable = False
        self._wet32 = wet.astype(np.float32)
        self._free32 = self._wet32   # water not held by a body (hold): what a disturbance moves
        # Face conductances: 1 between two water cells, 0 at walls and obstacles (Neumann).
        wx = np.zeros((ny, nx + 1), np.float32)
        wx[:, 1:nx] = wet[:, 1:] & wet[:, :-1]
        wy = np.zeros((ny + 1, nx), np.float32)
        wy[1:ny, :] = wet[1:, :] & wet[:-1, :]
        self._wx, self._wy = wx, wy
        self._u = np.zeros((ny + 2, nx + 2), np.float32)
        self._v = np.zeros((ny, nx), np.float32)
        self._k = np.float32(dt * c * c / (resolution * resolution))
        self._dt32 = np.float32(dt)
        self._damp = np.float32(math.exp(-damping * dt))
        self._mur = np.float32((c * dt - resolution) / (c * dt + resolution))
        self._absorb = np.array([kind == "absorb" for kind in self.boundary], dtype=np.int64)
        self._uniform = bool(wet.all())
        self._kernel = _STEPS[int(nx * ny >= PARALLEL_FROM_CELLS)]
        self._sums = np.zeros(2, np.float64)   # the exact sum(v), sum(u) (see _steps)
        self._wet_cells = np.flatnonzero(wet).astype(np.int64)
        self._steps = 0
        self._t = 0.0
        self._shown = None        # the surface reported over held cells (hold), None: u itself
        self._shown_mask = None

    def _surface(self) -> np.ndarray:
        """The water surface to report: u, with the held cells' ``shown`` surface (a copy)."""
        z = self._u[1:-1, 1:-1].copy()
        if self._shown is not None:
            z[self._shown_mask] = self._shown[self._shown_mask]
        return z

    # --- state ------------------------------------------------------------------------------------------

    @property
    def geometry(self) -> PatchGeometry:
        return self._geometry

    @property
    def height(self) -> np.ndarray:
        """Surface elevation u (ny, nx) float32 (a read-only view of the live state)."""
        view = self._u[1:-1, 1:-1]
        view.flags.writeable = False
        return view

    @property
    def velocity(self) -> np.ndarray:
        """Vertical surface velocity v (ny, nx) float32 (read-only view)."""
        view = self._v.view()
        view.flags.writeable = False
        return view

    @property
    def t(self) -> float:
        """Simulation time (s): the latest time advanced to (the state is at steps * dt <= t)."""
        return self._t

    @property
    def steps_taken(self) -> int:
        return self._steps

    @property
    def mean_level(self) -> float:
        """Mean surface elevation over the water cells (m): total_volume / wet area."""
        if not self._absorb.any():   # the exact running sum (see _steps), no pass over the grid
            return float(self._sums[1]) / self._wet_cells.size
        return float(self._u[1:-1, 1:-1].sum(dtype=np.float64)) / self._wet_cells.size

    @property
    def cfl(self) -> float:
        """Courant number c dt / dx (stable up to 1/sqrt(2) = 0.7071)."""
        return self.wave_speed * self.time_step / self.geometry.resolution

    def set_state(self, height, velocity=None) -> None:
        """Replace u (and v, default 0) with finite (ny, nx) arrays; obstacle cells are forced to 0."""
        shape = self.geometry.shape
        height = np.asarray(height, dtype=np.float32)
        velocity = np.zeros(shape, np.float32) if velocity is None else np.asarray(velocity, dtype=np.float32)
        if height.shape != shape or velocity.shape != shape:
            raise ValueError(f"height and velocity must have shape {shape}, got {height.shape}, {velocity.shape}")
        if not (np.isfinite(height).all() and np.isfinite(velocity).all()):
            raise ValueError("height and velocity must be finite")
        self._u[1:-1, 1:-1] = height * self._wet32
        self._v[...] = velocity * self._wet32
        self._resync_sums()

    def _resync_sums(self) -> None:
        """The exact sums restart from the state after an outside change (set_state, disturb, coupling)."""
        self._sums[0] = self._v.sum(dtype=np.float64)
        self._sums[1] = self._u[1:-1, 1:-1].sum(dtype=np.float64)

    # --- time -------------------------------------------------------------------------------------------

    def step(self, n: int = 1) -> None:
        """Run n internal steps of ``time_step``."""
        if isinstance(n, bool) or int(n) != n or not (0 <= n <= MAX_STEPS_PER_CALL):
            raise ValueError(f"n must be an integer in [0, {MAX_STEPS_PER_CALL}], got {n}")
        n = int(n)
        if n:
            self._kernel(self._u, self._v, self._wx, self._wy, self._wet32, self._wet_cells, self._k, self._dt32,
                         self._damp, self._mur, self._absorb, n, self._steps, self._sums, self._uniform)
            self._steps += n
            self._t = max(self._t, self._steps * self.time_step)

    def steps_until(self, t: float) -> int:
        """How many internal steps advance_to(t) would run (validates t)."""
        t = validate_time(t)
        check_not_before(t, self._t)
        # From the absolute target, not the increment: any call pattern reaches the same step count.
        return max(0, steps_at(t, self.time_step) - self._steps)

    def advance_to(self, t: float) -> None:
        """Run the fixed internal steps up to time t (>= current t); at most MAX_STEPS_PER_CALL per call."""
        n = self.steps_until(t)
        if n > MAX_STEPS_PER_CALL:
            raise ValueError(f"advancing to t = {t} needs {n} steps > {MAX_STEPS_PER_CALL} per call; advance in "
                             f"smaller increments")
        self.step(n)
        self._t = max(self._t, float(t))

    # --- interaction ------------------------------------------------------------------------------------

    def contains(self, x, y) -> np.ndarray:
        """Whether the points lie in the closed patch rectangle."""
        (x0, y0), (sx, sy) = self.geometry.origin, self.geometry.size
        return (x >= x0) & (x <= x0 + sx) & (y >= y0) & (y <= y0 + sy)

    @property
    def max_excursion(self) -> float:
        """m: how far a disturbance may raise or lower the surface (half the still depth, see disturb)."""
        return 0.5 * self.depth

    def disturb(self, x: float, y: float, radius: float, strength: float) -> None:
        """Add the Gaussian bump strength exp(-r^2 / (2 radius^2)) (m, may be negative) to the free water cells
        (those no body holds: a held cell's level is its body's, set again at the next hold)."""
        x, y, radius, strength = (float(a) for a in (x, y, radius, strength))
        if not all(math.isfinite(a) for a in (x, y, radius, strength)):
            raise ValueError("disturb arguments must be finite")
        if not self.contains(x, y):
            raise ValueError(f"disturbance point ({x}, {y}) lies outside the pool")
        if not (0.0 < radius <= max(self.geometry.size)):
            raise ValueError(f"radius must be in (0, {max(self.geometry.size)}] m, got {radius}")
        if abs(strength) > self.max_excursion:
            raise ValueError(f"|strength| must be <= {self.max_excursion:g} m (half the depth), got {strength}")
        # Only the window within 6 radii: exp(-18) = 1.5e-8 relative is below float32 resolution.
        res = self.geometry.resolution
        ox, oy = self.geometry.origin
        ny, nx = self.geometry.shape
        reach = 6.0 * radius / res
        fx, fy = (x - ox) / res - 0.5, (y - oy) / res - 0.5
        j0, j1 = max(0, int(math.floor(fx - reach))), min(nx, int(math.ceil(fx + reach)) + 1)
        i0, i1 = max(0, int(math.floor(fy - reach))), min(ny, int(math.ceil(fy + reach)) + 1)
        dx = (np.arange(j0, j1) - fx) * res
        dy = (np.arange(i0, i1) - fy) * res
        bump = strength * np.exp(-(dy[:, None] ** 2 + dx[None, :] ** 2) / (2.0 * radius * radius))
        window = self._u[i0 + 1:i1 + 1, j0 + 1:j1 + 1]
        free = self._free32[i0:i1, j0:j1]
        after = window + (bump * free).astype(np.float32)
        # What the basin can hold: the surface within half the depth of the still level where it is disturbed, so
        # that the waves it sends out (doubling where they reflect at a wall) leave no column dry (a water depth
        # < 0 has no meaning for the wave equation). Refused, not clipped, so the volume added stays the bump's.
        moved = after[free > 0]
        if moved.size == 0:
            raise ValueError(f"a body covers the water around ({x}, {y}); disturb the free water beside it")
        low, high = float(moved.min()), float(moved.max())
        if low < -self.max_excursion or high > self.max_excursion:
            raise ValueError(f"the disturbance would take the surface to {low:+.3g} .. {high:+.3g} m; it must stay "
                             f"within +-{self.max_excursion:g} m (half the depth) of the still level")
        before = window.sum(dtype=np.float64)
        window[...] = after
        self._sums[1] += window.sum(dtype=np.float64) - before   # the volume added is real, not round-off

    def apply_volume_change(self, delta, offset: tuple[int, int] = (0, 0), footprint=None) -> int:
        """Body coupling (Mueller-Fischer): lower u by ``delta`` (change of the submerged body height per column
        this step, m) on the footprint and add the same volume, spread evenly, to the water cells of the 1-cell
        ring around it. ``delta`` is the whole grid or a window whose first cell is (row, col) = ``offset``;
        ``footprint`` (bool, delta's shape, default delta != 0) marks the columns under the body. Total volume is
        conserved. Returns the ring size (0: no water around the footprint, nothing changed)."""
        delta = np.asarray(delta, dtype=np.float32)
        if delta.ndim != 2 or not np.isfinite(delta).all():
            raise ValueError("delta must be a finite 2D array")
        i0, j0 = (int(o) for o in offset)
        ny, nx = self.geometry.shape
        if not (0 <= i0 and 0 <= j0 and i0 + delta.shape[0] <= ny and j0 + delta.shape[1] <= nx):
            raise ValueError(f"delta window {delta.shape} at {offset} does not fit the grid {(ny, nx)}")
        foot = (delta != 0) if footprint is None else np.asarray(footprint, dtype=bool)
        if foot.shape != delta.shape:
            raise ValueError(f"footprint must have delta's shape {delta.shape}, got {foot.shape}")
        return int(_couple(self._u, self._wet32, np.ascontiguousarray(delta),
                           np.ascontiguousarray(foot, dtype=np.uint8), i0, j0))

    def hold(self, lids: np.ndarray, level: np.ndarray, groups=None, shown: np.ndarray | None = None) -> None:
        """Floating bodies hold water down (BodySystem, docs/references.md, section Floating bodies): the cells
        ``lids`` (bool, the grid's shape) are set to ``level`` (their own water column under a body) and the
        volume the held cells of each group gain or lose together comes from (goes to) that group's free cells,
        evenly: ``groups`` a list of (held rows, held cols, free rows, free cols) index arrays (None: all held
        cells spill evenly over all free water, which makes no waves); volume conserved. ``shown`` (optional,
        the grid's shape): the water surface there, what grid/height_map/sample report over a held cell (over a
        submerged body the water's surface lies above the body, not at its own column's level). Until the next
        call the held cells are walls: no flux crosses their faces and their velocity is 0 (it goes with the
        volume). Call with an all-False ``lids`` to release all."""
        lids = np.asarray(lids, dtype=bool)
        if lids.shape != self.geometry.shape:
            raise ValueError(f"lids must have the grid's shape {self.geometry.shape}, got {lids.shape}")
        lids = lids & self.wet
        u = self._u[1:-1, 1:-1]
        rows, cols = np.nonzero(lids)
        if rows.size:
            target = np.asarray(level, dtype=np.float64)[rows, cols]
            if not np.isfinite(target).all():
                raise ValueError("held levels must be finite")
            gained = u[rows, cols].astype(np.float64) - target
            u[rows, cols] = target.astype(np.float32)
            # A held cell's water stops; its rate of volume change goes where its volume goes, so that sum(v),
            # the rate of change of the total volume, stays 0 (zeroing it alone drains or fills the pool).
            stopped = self._v[rows, cols].astype(np.float64)
            self._v[rows, cols] = 0.0
            free = self.wet & ~lids
            if groups is None:
                u[free] += np.float32(gained.sum() / max(int(free.sum()), 1))
                self._v[free] += np.float32(stopped.sum() / max(int(free.sum()), 1))
            else:
                index = np.full(lids.shape, -1, np.int64)
                index[rows, cols] = np.arange(rows.size)
                for hr, hc, fr, fc in groups:
                    k = index[hr, hc]
                    k = k[k >= 0]
                    if k.size == 0 or len(fr) == 0:
                        continue
                    np.add.at(u, (fr, fc), np.float32(gained[k].sum() / len(fr)))
                    np.add.at(self._v, (fr, fc), np.float32(stopped[k].sum() / len(fr)))
        self._shown = None if shown is None or not rows.size else np.where(
            lids, np.asarray(shown, dtype=np.float32), 0.0).astype(np.float32)
        self._shown_mask = lids if self._shown is not None else None
        free = self.wet & ~lids
        self._free32 = free.astype(np.float32)
        self._wx[:, 1:-1] = free[:, 1:] & free[:, :-1]
        self._wy[1:-1, :] = free[1:, :] & free[:-1, :]
        self._uniform = bool(self.wet.all()) and not rows.size
        self._resync_sums()

    def fill(self, cells: np.ndarray, level: float, keep: np.ndarray | None = None) -> None:
        """Set the water of ``cells`` (bool, the grid's shape) to ``level`` at rest, taking the volume evenly from
        the other water cells outside ``keep`` (volume conserved, no waves): a body removed from the pool leaves
        no hole behind."""
        cells = np.asarray(cells, dtype=bool) & self.wet
        if not cells.any():
            return
        others = self.wet & ~cells & (True if keep is None else ~np.asarray(keep, dtype=bool))
        if not others.any():
            return
        u = self._u[1:-1, 1:-1]
        needed = float((level - u[cells].astype(np.float64)).sum())
        u[cells] = np.float32(level)
        self._v[cells] = 0.0
        u[others] -= np.float32(needed / int(others.sum()))
        self._resync_sums()

    # --- queries ----------------------------------------------------------------------------------------

    def total_volume(self) -> float:
        """Displaced water volume above the rest level, sum(u) dx^2 (m^3), accumulated in float64."""
        return float(self._u[1:-1, 1:-1].sum(dtype=np.float64)) * self.geometry.resolution ** 2

    def energy(self) -> float:
        """Discrete wave energy (J): E = (rho g / 2) [sum v^2 dx^2 / c^2 + sum over water-water faces du^2], the
        energy (rho g / 2) integral (u_t^2 / c^2 + |grad u|^2) of u_tt = c^2 lap u on the grid (du = difference
        across a face; (du / dx)^2 times the cell area dx^2). For a linear shallow-water wave it equals, averaged
        over a period, the potential + kinetic energy (both rho g A^2 / 2 per unit area). The scheme conserves it
        up to O(dt^2) oscillation (v lives half a step after u) when undamped; 0 for still water at any level."""
        u = self._u[1:-1, 1:-1].astype(np.float64)
        v = self._v.astype(np.float64)
        gx = np.diff(u, axis=1) * self._wx[:, 1:-1]
        gy = np.diff(u, axis=0) * self._wy[1:-1, :]
        res = self.geometry.resolution
        kinetic = float((v * v).sum()) * res * res / self.wave_speed ** 2
        return 0.5 * WATER_DENSITY * GRAVITY * (kinetic + float((gx * gx).sum() + (gy * gy).sum()))

    def _advance_for_query(self, t) -> float:
        t = validate_time(t)
        self.advance_to(t)
        return t

    def grid(self, t: float) -> SurfaceGrid:
        """Advance to t, then the frame: x/y cell centres, z = u, normals from central-difference slopes."""
        t = self._advance_for_query(t)
        res = self.geometry.resolution
        z = self._surface()
        zy, zx = np.gradient(z, res)
        inv = 1.0 / np.sqrt(1.0 + zx * zx + zy * zy)
        xc, yc = self.geometry.cell_centres()
        gx, gy = np.meshgrid(xc.astype(np.float32), yc.astype(np.float32))
        fields = [gx, gy, z, (-zx * inv).astype(np.float32), (-zy * inv).astype(np.float32),
                  inv.astype(np.float32), np.ones_like(z)]
        for f in fields:
            f.flags.writeable = False
        return SurfaceGrid(t=t, origin=self.geometry.origin, resolution=res, x=fields[0], y=fields[1],
                           z=fields[2], normal_x=fields[3], normal_y=fields[4], normal_z=fields[5],
                           jacobian=fields[6])

    def height_map(self, t: float) -> np.ndarray:
        self._advance_for_query(t)
        return self._surface()

    def sample(self, x, y, t: float) -> SurfaceSample:
        """Advance to t; bilinear height and vertical velocity, normal from the bilinear gradient. Between the
        edge and the first cell centre the values are held constant (clamped)."""
        x, y = validate_points(x, y)
        outside = ~self.contains(x, y)
        if outside.any():
            raise ValueError(f"{int(outside.sum())} of {x.size} points lie outside the pool")
        self._advance_for_query(t)
        z, zx, zy, w = self.bilinear(x, y)
        inv = 1.0 / np.sqrt(1.0 + zx * zx + zy * zy)
        normal = np.stack([-zx * inv, -zy * inv, inv], axis=-1)
        velocity = np.zeros((x.size, 3))
        velocity[:, 2] = w
        return SurfaceSample(z=z, normal=normal, velocity=velocity)

    def bilinear(self, x: np.ndarray, y: np.ndarray):
        """(z, dz/dx, dz/dy, v) at points inside the patch (float64 arrays), no time change, no validation."""
        res = self.geometry.resolution
        ny, nx = self.geometry.shape
        fx = np.clip((x - self.geometry.origin[0]) / res - 0.5, 0.0, nx - 1)
        fy = np.clip((y - self.geometry.origin[1]) / res - 0.5, 0.0, ny - 1)
        j = np.minimum(fx.astype(np.int64), nx - 2)
        i = np.minimum(fy.astype(np.int64), ny - 2)
        tx, ty = fx - j, fy - i
        u = self._u[1:-1, 1:-1] if self._shown is None else self._surface()
        out = []
        for f in (u, self._v):
            f00, f01 = f[i, j].astype(np.float64), f[i, j + 1].astype(np.float64)
            f10, f11 = f[i + 1, j].astype(np.float64), f[i + 1, j + 1].astype(np.float64)
            out.append((f00, f01, f10, f11))
        (u00, u01, u10, u11), (v00, v01, v10, v11) = out
        z = (1 - ty) * ((1 - tx) * u00 + tx * u01) + ty * ((1 - tx) * u10 + tx * u11)
        zx = ((1 - ty) * (u01 - u00) + ty * (u11 - u10)) / res
        zy = ((1 - tx) * (u10 - u00) + tx * (u11 - u01)) / res
        w = (1 - ty) * ((1 - tx) * v00 + tx * v01) + ty * ((1 - tx) * v10 + tx * v11)
        return z, zx, zy, w
