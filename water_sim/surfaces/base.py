"""The query interface every water body implements, and the results it returns.

Frame: REP-103, x and y horizontal, z up, metres and seconds. A surface covers a rectangular patch whose grid
nodes sit at cell centres, ``origin + (j + 0.5) * resolution`` (the nav_msgs/MapMetaData convention); column j
runs along x, row i along y.

Two questions, same answer:
- ``grid(t)``: the whole patch at time t, one value per grid node (for choppy surfaces the *displaced* surface
  points of the nodes' water particles, so ``x``/``y`` differ from the node positions).
- ``sample(x, y, t)``: the surface above arbitrary horizontal points: height, unit normal and water velocity at
  the surface. For choppy surfaces this inverts the horizontal displacement, so ``sample`` at the cell centres is
  a true height map.
"""
from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass

import numpy as np

MAX_SAMPLE_POINTS = 4096 * 4096
"""Queries above this many points (the largest grid) are refused: a guard against absurd sizes."""
MAX_COORDINATE = 1e9
"""m: horizontal coordinates are refused beyond this. float64 resolves 1e9 m to 1.2e-7 m, so a periodic patch is
still tiled to better than a micrometre there; far beyond it the position of a point within its tile is lost
(and cell indices overflow)."""
MAX_TIME = 1e10
"""s: times beyond this are refused (ROS time is a signed 32-bit count of seconds, up to 2.1e9 s)."""


@dataclass(frozen=True)
class SurfaceSample:
    """The surface above query points (all arrays of the query's length, float64)."""
    z: np.ndarray          # surface height above the point (m)
    normal: np.ndarray     # (n, 3) unit normal, z component > 0
    velocity: np.ndarray   # (n, 3) water velocity at the surface (m/s), linear (Airy) orbital velocity


@dataclass(frozen=True)
class SurfaceGrid:
    """One immutable frame of a whole patch (float32 arrays of shape (rows, cols) = (ny, nx))."""
    t: float
    origin: tuple[float, float]   # minimum corner of the patch (m)
    resolution: float             # cell size (m)
    x: np.ndarray                 # displaced surface point positions (m)
    y: np.ndarray
    z: np.ndarray
    normal_x: np.ndarray
    normal_y: np.ndarray
    normal_z: np.ndarray
    jacobian: np.ndarray          # det of the horizontal displacement map; < 0 where the surface folds (foam)

    @property
    def shape(self) -> tuple[int, int]:
        return self.z.shape


@dataclass(frozen=True)
class PatchGeometry:
    """Where a surface's grid lies: square cells of ``resolution`` metres, ``shape`` = (rows along y, cols along x)."""
    origin: tuple[float, float]
    resolution: float
    shape: tuple[int, int]

    @property
    def size(self) -> tuple[float, float]:
        """(extent along x, extent along y) in metres."""
        return (self.shape[1] * self.resolution, self.shape[0] * self.resolution)

    def cell_centres(self) -> tuple[np.ndarray, np.ndarray]:
        """x (cols,) and y (rows,) coordinates of the cell centres, float64."""
        ny, nx = self.shape
        x = self.origin[0] + (np.arange(nx) + 0.5) * self.resolution
        y = self.origin[1] + (np.arange(ny) + 0.5) * self.resolution
        return x, y


def validate_points(x, y) -> tuple[np.ndarray, np.ndarray]:
    """Query points as flat float64 arrays; raises ValueError on mismatched lengths, non-finite values or too many
    points, so a bad request changes nothing."""
    x = np.asarray(x, dtype=np.float64).ravel()
    y = np.asarray(y, dtype=np.float64).ravel()
    if x.shape != y.shape:
        raise ValueError(f"x and y must have the same length, got {x.size} and {y.size}")
    if x.size > MAX_SAMPLE_POINTS:
        raise ValueError(f"too many points: {x.size} > {MAX_SAMPLE_POINTS}")
    if not (np.isfinite(x).all() and np.isfinite(y).all()):
        raise ValueError("x and y must be finite (no NaN or inf)")
    if x.size and max(np.abs(x).max(), np.abs(y).max()) > MAX_COORDINATE:
        raise ValueError(f"x and y must lie within +-{MAX_COORDINATE:g} m (farther out a point's place in the "
                         f"periodic patch is lost to rounding)")
    return x, y


def validate_time(t) -> float:
    t = float(t)
    if not (math.isfinite(t) and abs(t) <= MAX_TIME):
        raise ValueError(f"time must be finite and within +-{MAX_TIME:g} s, got {t}")
    return t


class WaterSurface(ABC):
    """A body of water that can say where its surface is."""

    @property
    @abstractmethod
    def geometry(self) -> PatchGeometry:
        """The patch that ``grid`` covers."""

    @abstractmethod
    def grid(self, t: float) -> SurfaceGrid:
        """The whole patch at time t (s)."""

    @abstractmethod
    def sample(self, x, y, t: float) -> SurfaceSample:
        """Height, normal and velocity of the surface above the points (x, y) at time t."""

    def height_map(self, t: float) -> np.ndarray:
        """Surface height above every cell centre, (rows, cols) float32: a true height map even when choppy."""
        xc, yc = self.geometry.cell_centres()
        gx, gy = np.meshgrid(xc, yc)
        return self.sample(gx, gy, t).z.reshape(self.geometry.shape).astype(np.float32)
