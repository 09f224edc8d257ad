"""ROS parameters of ocean_node: declarations (descriptors with ranges and descriptions) and their translation to
the core's config objects. Validation beyond ranges happens in the core (OceanConfig / SeaState raise ValueError
with the reason), so a parameter set that the model cannot take is rejected as a whole.

The specs and translations need no ROS (rcl_interfaces is imported only to make descriptors): the test scene
(``python -m water_sim.scene``) reads the same parameter YAML files with ``load_parameter_file``."""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import yaml

from water_sim.particles.scenes import SCENES, SOLVERS, SPHConfig
from water_sim.scene import SceneConfig
from water_sim.surfaces.ocean import OCEAN_MODELS, OceanConfig
from water_sim.surfaces.sea_state import SPECTRUM_NAMES, SeaState
from water_sim.surfaces.spreading import SPREADING_NAMES
from water_sim.world import POOL_BOUNDARIES, PoolConfig, RippleConfig, World


@dataclass(frozen=True)
class Spec:
    name: str
    default: object
    description: str
    low: float | None = None
    high: float | None = None
    choices: tuple[str, ...] = ()
    step: int = 0

    def check(self, value):
        """The value if it has this parameter's type and lies in its range (as ROS would check it), else
        ValueError."""
        kind = type(self.default)
        if kind is float and isinstance(value, int) and not isinstance(value, bool):
            value = float(value)   # YAML 30 for a double: ROS refuses it, a file reader need not
        if type(value) is not kind:
            raise ValueError(f"{self.name} must be a {kind.__name__}, got {value!r}")
        if self.choices and value not in self.choices:
            raise ValueError(f"{self.name} must be one of {', '.join(self.choices)}, got {value!r}")
        if self.low is not None and not (self.low <= value <= self.high):
            raise ValueError(f"{self.name} must be in [{self.low}, {self.high}], got {value!r}")
        return value

    def descriptor(self):
        from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, ParameterType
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
_SCENE = SceneConfig()
RERUN_MODES = ("off", "save", "serve", "connect")
START_ONLY = ("rerun.", "scene.")
"""Parameters read once at start (changing them at runtime is refused with this reason)."""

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
    Spec("sph.obstacle_x", 0.0, "Box obstacle on the tank floor: x of its near face from the tank's x = 0 wall (m)",
         0.0, 1000.0),
    Spec("sph.obstacle_width", 0.0, "Box obstacle width along x (m); 0 = no obstacle", 0.0, 1000.0),
    Spec("sph.obstacle_height", 0.0, "Box obstacle height (m)", 0.0, 1000.0),
    Spec("rerun.mode", "off", "Log the scene to Rerun: off, save (to rerun.path), serve (gRPC, bounded by "
         "rerun.memory_limit) or connect (to a viewer at rerun.url)", choices=RERUN_MODES),
    Spec("rerun.path", "water_sim_scene.rrd", "Recording file of rerun.mode save"),
    Spec("rerun.memory_limit", "512MiB", "Memory bound of rerun.mode serve (oldest data dropped)"),
    Spec("rerun.url", "rerun+http://127.0.0.1:9876/proxy", "Viewer address of rerun.mode connect"),
    Spec("rerun.rate", 10.0, "Frames per second logged to Rerun (node clock)", 0.1, 60.0),
    Spec("scene.script", False, "Run the test scene's scripted bodies and disturbances"),
    Spec("scene.sun_elevation", _SCENE.sun_elevation_deg, "Sun elevation above the horizon (deg)", 5.0, 90.0),
    Spec("scene.sun_azimuth", _SCENE.sun_azimuth_deg, "Direction the sunlight comes from (deg from +x)",
         -360.0, 360.0),
    Spec("scene.ocean_floor_depth", _SCENE.ocean_floor_depth, "Depth of the caustics-lit ocean floor (m)",
         0.5, 1000.0),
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
                             float(values["sph.origin_z"])),
                     obstacles=_sph_obstacles(values))


def _sph_obstacles(values: dict) -> tuple:
    """The optional box on the tank floor, in world coordinates (full tank width in 3D)."""
    width, height = float(values["sph.obstacle_width"]), float(values["sph.obstacle_height"])
    if width <= 0.0 or height <= 0.0:
        return ()
    ox, oy, oz = (float(values[f"sph.origin_{k}"]) for k in "xyz")
    x0 = ox + float(values["sph.obstacle_x"])
    return (((x0, oy, oz), (x0 + width, oy + float(values["sph.tank_width"]), oz + height)),)


def world_from(values: dict) -> World:
    """The World these parameter values describe (raises ValueError when they cannot make one)."""
    return World(ocean_config_from(values), pool_config_from(values), ripple_config_from(values),
                 sph_config_from(values))


def scene_config_from(values: dict) -> SceneConfig:
    return SceneConfig(sun_elevation_deg=float(values["scene.sun_elevation"]),
                       sun_azimuth_deg=float(values["scene.sun_azimuth"]),
                       ocean_floor_depth=float(values["scene.ocean_floor_depth"]),
                       script=bool(values["scene.script"]))


def defaults() -> dict:
    return {spec.name: spec.default for spec in SPECS}


def load_parameter_file(path, node_name: str = "ocean_node") -> dict:
    """Parameter values by name from a ROS 2 parameter YAML file (``/**:`` or ``<node_name>:`` sections, then
    ``ros__parameters``), over the defaults; unknown names, wrong types and out-of-range values raise
    ValueError."""
    data = yaml.safe_load(Path(path).read_text()) or {}
    values = defaults()
    specs = {spec.name: spec for spec in SPECS}
    for section in ("/**", node_name, "/" + node_name):
        params = (data.get(section) or {}).get("ros__parameters") or {}
        for name, value in _flatten(params).items():
            if name == "use_sim_time":
                continue
            if name not in specs:
                raise ValueError(f"{path}: unknown parameter {name!r}")
            values[name] = specs[name].check(value)
    return values


def _flatten(params: dict, prefix: str = "") -> dict:
    out = {}
    for key, value in params.items():
        if isinstance(value, dict):
            out.update(_flatten(value, f"{prefix}{key}."))
        else:
            out[prefix + key] = value
    return out
