"""One configuration object for the procedural ocean, and the registry of ocean models built from it.

Adding a model: a module with its ``ProceduralSurface`` subclass and a builder ``f(OceanConfig)``, plus one
``OCEAN_MODELS.register`` line below."""
from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Callable

from water_sim.config.schema import check_settings, nested, setting
from water_sim.registry import Registry
from water_sim.surfaces.base import PatchGeometry
from water_sim.surfaces.fft_ocean import MAX_CHOPPINESS, FFTOcean
from water_sim.surfaces.lattice import AMPLITUDES, check_patch, check_patch_holds_peak, draw_components
from water_sim.surfaces.procedural import ProceduralSurface
from water_sim.surfaces.sea_state import SeaState
from water_sim.surfaces.wave_sum import GerstnerWaves, SinusoidSum


@dataclass(frozen=True)
class OceanModel:
    """A registered ocean model: how to build it and the largest choppiness it takes."""
    build: Callable[["OceanConfig"], ProceduralSurface]
    max_choppiness: float


OCEAN_MODELS = Registry("ocean model")


@dataclass(frozen=True)
class OceanConfig:
    """What the ocean is: model, sea state, patch. ``choppiness`` is Tessendorf's lambda for fft and the Gerstner
    steepness Q (<= 1) for gerstner; ``wave_count`` and ``sharpness`` apply to gerstner/sinusoid. The patch is
    centred on ``centre`` and tiles periodically, and must hold the spectrum's peak (``check_patch_holds_peak``:
    >= 2 peak wavelengths, lattice Hs of the peak band within 5%). ``amplitudes`` applies to every model: the same
    seed gives the same lattice waves in each (lattice.py)."""
    model: str = setting("fft", "Ocean surface model", choices=OCEAN_MODELS)
    sea_state: SeaState = nested(SeaState)
    grid_size: int = setting(256, "Grid nodes N per side of the patch (even)", low=16, high=2048, step=2)
    patch_size: float = setting(256.0, "Side length L of the periodic patch", unit="m", low=1.0, high=100_000.0)
    choppiness: float = setting(1.0, "Horizontal displacement scale: Tessendorf lambda (fft, <= 10) or Gerstner "
                                "steepness Q (<= 1)", low=0.0, high=MAX_CHOPPINESS)
    seed: int = setting(0, "Seed of the random wave amplitudes and phases", low=0, high=2 ** 31 - 1)
    amplitudes: str = setting("rayleigh", "Wave amplitudes: rayleigh (Tessendorf: random, so is each point's Hs) or "
                              "deterministic (each lattice wave sqrt(2 S dk), seeded phase, jittered frequency: each "
                              "point's long-run Hs is the spectrum's)", choices=AMPLITUDES)
    wave_count: int = setting(32, "Number of waves W (gerstner, sinusoid)", low=1, high=1024)
    sharpness: int = setting(1, "Crest sharpening exponent k (sinusoid; 1 = plain)", low=1, high=16)
    centre: tuple = setting((0.0, 0.0), "Centre of the patch in frame_id", unit="m", low=-1e7, high=1e7,
                            components=("x", "y"))

    def __post_init__(self):
        check_settings(self)
        check_patch(self.grid_size, self.patch_size)
        check_patch_holds_peak(self.sea_state, self.patch_size)
        limit = OCEAN_MODELS[self.model].max_choppiness
        if not (0.0 <= self.choppiness <= limit):
            raise ValueError(f"choppiness must be in [0, {limit}] for the {self.model} model, got {self.choppiness}")

    def with_changes(self, **changes) -> "OceanConfig":
        return replace(self, **changes)

    @property
    def origin(self) -> tuple[float, float]:
        """The patch's minimum corner."""
        return (self.centre[0] - 0.5 * self.patch_size, self.centre[1] - 0.5 * self.patch_size)

    @property
    def geometry(self) -> PatchGeometry:
        """The patch the built ocean will cover."""
        return PatchGeometry(self.origin, self.patch_size / self.grid_size, (self.grid_size, self.grid_size))


def build_ocean(config: OceanConfig) -> ProceduralSurface:
    """The surface model of ``config`` (raises ValueError on invalid combinations)."""
    return OCEAN_MODELS[config.model].build(config)


def _fft(config: OceanConfig) -> ProceduralSurface:
    return FFTOcean(config.sea_state, config.grid_size, config.patch_size, config.choppiness, config.seed,
                    config.origin, amplitudes=config.amplitudes)


def _waves(config: OceanConfig):
    return draw_components(config.sea_state, config.wave_count, config.grid_size, config.patch_size, config.seed,
                           amplitudes=config.amplitudes)


def _gerstner(config: OceanConfig) -> ProceduralSurface:
    waves = _waves(config)
    return GerstnerWaves(waves, config.grid_size, config.patch_size, config.choppiness, config.sea_state.depth,
                         origin=config.origin)


def _sinusoid(config: OceanConfig) -> ProceduralSurface:
    waves = _waves(config)
    return SinusoidSum(waves, config.grid_size, config.patch_size, config.sharpness, config.sea_state.depth,
                       config.origin)


OCEAN_MODELS.register("fft", OceanModel(_fft, MAX_CHOPPINESS))
OCEAN_MODELS.register("gerstner", OceanModel(_gerstner, 1.0))
OCEAN_MODELS.register("sinusoid", OceanModel(_sinusoid, 1.0))
