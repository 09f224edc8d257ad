"""The composed simulation: which bodies of water exist, and one immutable snapshot per step.

No ROS, no rerun: the node and the viewer adapters translate what this returns. Times are simulation seconds
(the ROS node passes its clock, so with use_sim_time the model follows /clock). The procedural ocean is a function
of time, so any past or future time can be asked for; stepping only decides which time is published.
"""
from __future__ import annotations

import math
import threading
import time
from dataclasses import dataclass

import numpy as np

from water_sim.surfaces.base import SurfaceGrid, SurfaceSample, validate_points, validate_time
from water_sim.surfaces.ocean import OceanConfig, build_ocean
from water_sim.surfaces.procedural import ProceduralSurface

OCEAN = "ocean"


@dataclass(frozen=True)
class OceanSnapshot:
    """The ocean at one time: the displaced surface (grid) and the height map above the cell centres."""
    t: float
    grid: SurfaceGrid
    height_map: np.ndarray   # float32 (rows, cols)
    compute_ms: float        # wall time it took to make this snapshot


class World:
    """The water bodies of a scene.

    Stepping (``step``) and queries (``sample``) may run in two threads at once: each has its own instance of the
    ocean model (same config, so the same surface; the models reuse frame buffers and are not thread-safe) and its
    own lock, so a query does not wait for a frame being made. ``configure_ocean`` swaps both under both locks.
    """

    def __init__(self, ocean_config: OceanConfig | None = None):
        self._ocean_config = OceanConfig() if ocean_config is None else ocean_config
        self._ocean: ProceduralSurface = build_ocean(self._ocean_config)
        self._query_ocean: ProceduralSurface = build_ocean(self._ocean_config)
        self._step_lock = threading.Lock()
        self._query_lock = threading.Lock()
        self._paused_at: float | None = None
        self._latest: OceanSnapshot | None = None

    # --- configuration --------------------------------------------------------------------------------

    @property
    def ocean_config(self) -> OceanConfig:
        return self._ocean_config

    @property
    def ocean(self) -> ProceduralSurface:
        return self._ocean

    def configure_ocean(self, config: OceanConfig) -> None:
        """Replace the ocean model. Builds the new one first: on any error the running ocean stays untouched."""
        if config == self._ocean_config:
            return
        ocean, query_ocean = build_ocean(config), build_ocean(config)
        with self._step_lock, self._query_lock:
            self._ocean, self._query_ocean, self._ocean_config = ocean, query_ocean, config
            self._latest = None

    @property
    def surfaces(self) -> tuple[str, ...]:
        return (OCEAN,)

    # --- time -----------------------------------------------------------------------------------------

    @property
    def paused(self) -> bool:
        return self._paused_at is not None

    def set_paused(self, paused: bool, now: float) -> None:
        """Pause: the published state stays at the time of pausing; resume: it follows the clock again."""
        if paused and self._paused_at is None:
            self._paused_at = validate_time(now)
        elif not paused:
            self._paused_at = None

    def reset(self) -> str:
        """Back to the initial state. The procedural ocean has no state besides its parameters."""
        with self._step_lock:
            self._latest = None
        return "ocean is a closed-form function of time: nothing to reset"

    def step(self, now: float) -> OceanSnapshot:
        """The snapshot to publish at clock time ``now`` (the paused time while paused). The procedural ocean may
        be stepped to any time, also ahead of the clock."""
        t = validate_time(now if self._paused_at is None else self._paused_at)
        with self._step_lock:
            if self._latest is not None and self._latest.t == t:
                return self._latest
            start = time.perf_counter()
            grid = self._ocean.grid(t)
            height = self._ocean.height_map(t)
            height.flags.writeable = False
            self._latest = OceanSnapshot(t=t, grid=grid, height_map=height,
                                         compute_ms=1e3 * (time.perf_counter() - start))
            return self._latest

    # --- queries and interaction ----------------------------------------------------------------------

    def sample(self, surface: str, x, y, t: float) -> SurfaceSample:
        """Height, normal, velocity of ``surface`` above (x, y) at time t. Raises ValueError with the reason."""
        if surface != OCEAN:
            raise ValueError(f"unknown surface {surface!r}; known surfaces: {', '.join(self.surfaces)}")
        x, y = validate_points(x, y)
        t = validate_time(t)
        with self._query_lock:
            return self._query_ocean.sample(x, y, t)

    def disturb(self, target: str, x: float, y: float, radius: float, strength: float) -> str:
        """Disturb a water body; raises ValueError when it cannot be (the ocean is procedural)."""
        for name, value in (("x", x), ("y", y), ("radius", radius), ("strength", strength)):
            if not math.isfinite(value):
                raise ValueError(f"{name} must be finite, got {value}")
        if radius <= 0.0:
            raise ValueError(f"radius must be > 0 m, got {radius}")
        if target == OCEAN:
            raise ValueError("the ocean is procedural (a function of time) and cannot be disturbed; "
                             "disturb an interactive water body instead")
        raise ValueError(f"unknown target {target!r}; known targets: {', '.join(self.surfaces)}")

