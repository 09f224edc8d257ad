"""ROS parameters of ocean_node: declarations (descriptors with ranges and descriptions) and their translation to
the core's config objects. Validation beyond ranges happens in the core (OceanConfig / SeaState raise ValueError
with the reason), so a parameter set that the model cannot take is rejected as a whole."""
from __future__ import annotations

import math
from dataclasses import dataclass

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, ParameterType

from water_sim.particles.scenes import SCENES, SOLVERS, SPHConfig
from water_sim.surfaces.ocean import OCEAN_MODELS, OceanConfig
from water_sim.surfaces.sea_state import SPECTRUM_NAMES, SeaState
from water_sim.surfaces.spreading import SPREADING_NAMES
from water_sim.world import POOL_BOUNDARIES, PoolConfig, RippleConfig


@dataclass(frozen=True)
class Spec:
    name: str
    default: object
    description: str
    low: float | None = None
    high: float | None = None
    choices: tuple[str, ...] = ()
    step: int = 0

    def descriptor(self) -> ParameterDescriptor:
        d = ParameterDescriptor(name=self.name, description=self.description)
        if isinstance(self.default, bool):
            d.type = ParameterType.PARAMETER_BOOL
        elif isinstance(self.default, int):
            d.type = ParameterType.PARAMETER_INTEGER
            d.integer_range = [IntegerRange(from_value=int(self.low), to_value=int(self.high), step=self.step)]
        elif isinstance(self.default, float):
            d.type = ParameterType.PARAMETER_DOUBLE
            d.floating_point_range = [FloatingPointRange(from_value=float(self.low), to_value=float(self.high),
                                                         step=0.0)]
        else:
            d.type = ParameterType.PARAMETER_STRING
            if self.choices:
                d.additional_constraints = "one of: " + ", ".join(self.choices)
        return d


_SEA = SeaState()
_OCEAN = OceanConfig()
_POOL = PoolConfig()
_RIPPLES = RippleConfig()
_SPH = SPHConfig()

SPECS = (
    Spec("ocean.model", _OCEAN.model, "Ocean surface model", choices=OCEAN_MODELS),
    Spec("ocean.spectrum", _SEA.spectrum, "Wave spectrum", choices=SPECTRUM_NAMES),
    Spec("ocean.wind_speed", _SEA.wind_speed, "Wind speed U10 at 10 m (m/s)", 0.1, 60.0),
    Spec("ocean.wind_direction", _SEA.wind_direction,
         "Direction the wind blows towards (rad, counter-clockwise from +x)", -2 * math.pi, 2 * math.pi),
    Spec("ocean.fetch", _SEA.fetch, "Fetch for the fetch-limited JONSWAP spectrum (m)", 100.0, 1e7),
    Spec("ocean.hs", _SEA.hs, "Significant wave height for jonswap_dnv (m)", 0.001, 30.0),
    Spec("ocean.tp", _SEA.tp, "Peak period for jonswap_dnv (s)", 0.5, 30.0),
    Spec("ocean.gamma", 0.0, "JONSWAP peak enhancement; 0 = 3.3 (jonswap) or the DNV rule (jonswap_dnv)", 0.0, 10.0),
    Spec("ocean.spreading", _SEA.spreading, "Directional spreading function", choices=SPREADING_NAMES),
    Spec("ocean.spreading_s", _SEA.spreading_s, "Exponent s of the cos2s spreading", 0.0, 1000.0),
    Spec("ocean.depth", 0.0, "Water depth (m) for finite-depth dispersion and TMA; 0 = deep water", 0.0, 11000.0),
    Spec("ocean.choppiness", _OCEAN.choppiness,
         "Horizontal displacement scale: Tessendorf lambda (fft, <= 10) or Gerstner steepness Q (<= 1)", 0.0, 10.0),
    Spec("ocean.seed", _OCEAN.seed, "Seed of the random wave amplitudes and phases", 0, 2 ** 31 - 1, step=1),
    Spec("ocean.grid_size", _OCEAN.grid_size, "Grid nodes N per side of the patch (even)", 16, 2048, step=2),
    Spec("ocean.patch_size", _OCEAN.patch_size, "Side length L of the periodic patch (m)", 1.0, 100_000.0),
    Spec("ocean.wave_count", _OCEAN.wave_count, "Number of waves W (gerstner, sinusoid)", 1, 1024, step=1),
    Spec("ocean.sharpness", _OCEAN.sharpness, "Crest sharpening exponent k (sinusoid; 1 = plain)", 1, 16, step=1),
    Spec("ocean.ripples.enabled", False, "Simulate a ripple layer on the ocean (disturb target 'ocean')"),
    Spec("ocean.ripples.extent", _RIPPLES.extent, "Side of the square ripple region around the patch centre (m)",
         0.1, 100_000.0),
    Spec("ocean.ripples.depth", _RIPPLES.depth, "Depth setting the ripples' wave speed sqrt(g depth) (m)", 0.01,
         100.0),
    Spec("pool.enabled", False, "Simulate the interactive height-field pool (topics pool/*)"),
    Spec("pool.size_x", _POOL.size_x, "Pool length along x (m)", 0.1, 1000.0),
    Spec("pool.size_y", _POOL.size_y, "Pool width along y (m)", 0.1, 1000.0),
    Spec("pool.resolution", _POOL.resolution, "Pool cell size (m)", 0.001, 10.0),
    Spec("pool.depth", _POOL.depth, "Still-water depth of the pool (m); wave speed sqrt(g depth)", 0.01, 100.0),
    Spec("pool.damping", _POOL.damping, "Damping rate of the pool's vertical velocity (1/s)", 0.0, 100.0),
    Spec("pool.boundary", _POOL.boundary, "Pool walls: reflect (volume conserved) or absorb (Mur)",
         choices=POOL_BOUNDARIES),
    Spec("pool.origin_x", _POOL.origin[0], "x of the pool's minimum corner in frame_id (m)", -1e6, 1e6),
    Spec("pool.origin_y", _POOL.origin[1], "y of the pool's minimum corner in frame_id (m)", -1e6, 1e6),
    Spec("sph.enabled", False, "Simulate the SPH particle fluid (topic sph/particles)"),
    Spec("sph.scene", _SPH.scene, "Particle scene", choices=SCENES),
    Spec("sph.solver", _SPH.solver, "Particle solver", choices=SOLVERS),
    Spec("sph.dimensions", _SPH.dimensions, "2 (x-z plane) or 3", 2, 3, step=1),
    Spec("sph.particle_spacing", _SPH.particle_spacing, "Initial particle spacing (m)", 0.001, 1.0),
    Spec("sph.column_width", _SPH.column_width, "Dam-break column width a / drop diameter (m)", 0.001, 100.0),
    Spec("sph.column_height", _SPH.column_height, "Dam-break column height / tank water depth (m)", 0.001, 100.0),
    Spec("sph.tank_length", _SPH.tank_length, "Tank length along x (m)", 0.01, 1000.0),
    Spec("sph.tank_height", _SPH.tank_height, "Tank height along z (m)", 0.01, 1000.0),
    Spec("sph.tank_width", _SPH.tank_width, "Tank width along y (m, 3D)", 0.01, 1000.0),
    Spec("sph.origin_x", float(_SPH.origin[0]), "x of the tank's minimum corner (m)", -1e6, 1e6),
    Spec("sph.origin_y", float(_SPH.origin[1]), "y of the tank's minimum corner (m)", -1e6, 1e6),
    Spec("sph.origin_z", float(_SPH.origin[2]), "z of the tank's minimum corner (m)", -1e6, 1e6),
    Spec("publish_rate", 30.0, "Publish rate of the surface topics (Hz, in the node's clock)", 0.1, 240.0),
    Spec("frame_id", "world", "frame_id of every published header"),
)



def ocean_config_from(values: dict) -> OceanConfig:
    """OceanConfig from parameter values by name (raises ValueError when the combination is invalid)."""
    for spec in SPECS:
        if spec.choices and values[spec.name] not in spec.choices:
            raise ValueError(f"{spec.name} must be one of {', '.join(spec.choices)}, got {values[spec.name]!r}")
    depth = float(values["ocean.depth"])
    gamma = float(values["ocean.gamma"])
    sea = SeaState(spectrum=values["ocean.spectrum"], wind_speed=float(values["ocean.wind_speed"]),
                   wind_direction=float(values["ocean.wind_direction"]), fetch=float(values["ocean.fetch"]),
                   hs=float(values["ocean.hs"]), tp=float(values["ocean.tp"]), gamma=gamma if gamma > 0.0 else None,
                   spreading=values["ocean.spreading"], spreading_s=float(values["ocean.spreading_s"]),
                   depth=depth if depth > 0.0 else math.inf)
    return OceanConfig(model=values["ocean.model"], sea_state=sea, grid_size=int(values["ocean.grid_size"]),
                       patch_size=float(values["ocean.patch_size"]), choppiness=float(values["ocean.choppiness"]),
                       seed=int(values["ocean.seed"]), wave_count=int(values["ocean.wave_count"]),
                       sharpness=int(values["ocean.sharpness"]))


def pool_config_from(values: dict) -> PoolConfig | None:
    """PoolConfig from parameter values (None when the pool is disabled)."""
    if not values["pool.enabled"]:
        return None
    return PoolConfig(size_x=float(values["pool.size_x"]), size_y=float(values["pool.size_y"]),
                      resolution=float(values["pool.resolution"]), depth=float(values["pool.depth"]),
                      damping=float(values["pool.damping"]), boundary=values["pool.boundary"],
                      origin=(float(values["pool.origin_x"]), float(values["pool.origin_y"])))


def ripple_config_from(values: dict) -> RippleConfig | None:
    """RippleConfig from parameter values (None when the ripple layer is disabled)."""
    if not values["ocean.ripples.enabled"]:
        return None
    return RippleConfig(extent=float(values["ocean.ripples.extent"]), depth=float(values["ocean.ripples.depth"]))


def sph_config_from(values: dict) -> SPHConfig | None:
    """SPHConfig from parameter values (None when the particle fluid is disabled)."""
    if not values["sph.enabled"]:
        return None
    return SPHConfig(scene=values["sph.scene"], solver=values["sph.solver"], dimensions=int(values["sph.dimensions"]),
                     particle_spacing=float(values["sph.particle_spacing"]),
                     column_width=float(values["sph.column_width"]), column_height=float(values["sph.column_height"]),
                     tank_length=float(values["sph.tank_length"]), tank_height=float(values["sph.tank_height"]),
                     tank_width=float(values["sph.tank_width"]),
                     origin=(float(values["sph.origin_x"]), float(values["sph.origin_y"]),
                             float(values["sph.origin_z"])))
