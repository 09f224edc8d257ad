"""One configuration object for the procedural ocean and the factory that builds the chosen model from it."""
from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

from water_sim.surfaces.base import PatchGeometry
from water_sim.surfaces.fft_ocean import MAX_CHOPPINESS, FFTOcean
from water_sim.surfaces.lattice import check_patch, draw_components
from water_sim.surfaces.procedural import ProceduralSurface
from water_sim.surfaces.sea_state import SeaState
from water_sim.surfaces.wave_sum import GerstnerWaves, SinusoidSum

OCEAN_MODELS = ("fft", "gerstner", "sinusoid")


@dataclass(frozen=True)
class OceanConfig:
    """What the ocean is: model, sea state, patch. ``choppiness`` is Tessendorf's lambda for fft and the Gerstner
    steepness Q (<= 1) for gerstner; ``wave_count`` and ``sharpness`` apply to gerstner/sinusoid."""
    model: str = "fft"
    sea_state: SeaState = field(default_factory=SeaState)
    grid_size: int = 256
    patch_size: float = 256.0
    choppiness: float = 1.0
    seed: int = 0
    wave_count: int = 32
    sharpness: int = 1
    origin: tuple[float, float] | None = None

    def __post_init__(self):
        if self.model not in OCEAN_MODELS:
            raise ValueError(f"unknown ocean model {self.model!r}; expected one of {', '.join(OCEAN_MODELS)}")
        check_patch(self.grid_size, self.patch_size)
        limit = MAX_CHOPPINESS if self.model == "fft" else 1.0
        if not (0.0 <= self.choppiness <= limit):
            raise ValueError(f"choppiness must be in [0, {limit}] for the {self.model} model, got {self.choppiness}")
        if self.origin is not None and not all(math.isfinite(o) for o in self.origin):
            raise ValueError(f"origin must be finite, got {self.origin}")

    def with_changes(self, **changes) -> "OceanConfig":
        return replace(self, **changes)

    @property
    def geometry(self) -> PatchGeometry:
        """The patch the built ocean will cover (centred on the frame origin unless ``origin`` is given)."""
        origin = (-0.5 * self.patch_size, -0.5 * self.patch_size) if self.origin is None else self.origin
        return PatchGeometry((float(origin[0]), float(origin[1])), self.patch_size / self.grid_size,
                             (self.grid_size, self.grid_size))


def build_ocean(config: OceanConfig) -> ProceduralSurface:
    """The surface model of ``config`` (raises ValueError on invalid combinations)."""
    if config.model == "fft":
        return FFTOcean(config.sea_state, config.grid_size, config.patch_size, config.choppiness, config.seed,
                        config.origin)
    waves = draw_components(config.sea_state, config.wave_count, config.grid_size, config.patch_size, config.seed)
    if config.model == "gerstner":
        return GerstnerWaves(waves, config.grid_size, config.patch_size, config.choppiness, config.sea_state.depth,
                             origin=config.origin)
    return SinusoidSum(waves, config.grid_size, config.patch_size, config.sharpness, config.sea_state.depth,
                       config.origin)
