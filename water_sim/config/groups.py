"""The parameter groups of ocean_node and the test scene, the configs they build, and the parameter-file reader.

Every parameter is declared on its config's dataclass field (``water_sim.config.schema``); this module only says
which config sits under which prefix. The ROS node (``water_sim.ros``) and the scene CLI both read parameters
through it; it imports neither rclpy nor rerun.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import yaml

from water_sim import budget
from water_sim.config.schema import Group, Parameter, check_settings, setting
from water_sim.optics.underwater import CameraConfig, CausticsConfig, LightConfig
from water_sim.particles.scenes import SPHConfig
from water_sim.scene import SceneConfig
from water_sim.surfaces.ocean import OceanConfig
from water_sim.world import PoolConfig, RippleConfig, World, WorldConfig

RERUN_MODES = ("off", "save", "serve", "connect")


@dataclass(frozen=True)
class PublishConfig:
    """What the node publishes, how often, in which frame."""
    publish_rate: float = setting(30.0, "Publish rate of the surface topics (node clock)", unit="Hz", low=0.1,
                                  high=240.0)
    frame_id: str = setting("world", "frame_id of every published header")

    def __post_init__(self):
        check_settings(self)


@dataclass(frozen=True)
class RerunConfig:
    """Logging the scene to Rerun; every sink is bounded."""
    mode: str = setting("off", "Log the scene to Rerun: off, save (to rerun.path), serve (gRPC, bounded by "
                        "rerun.memory_limit) or connect (to a viewer at rerun.url)", choices=RERUN_MODES,
                        aliases=(("none", "off"),))
    path: str = setting("water_sim_scene.rrd", "Recording file of rerun.mode save")
    max_mb: float = setting(1024.0, "Size at which the recording file of rerun.mode save is closed (with its "
                            "footer) and logging stops", unit="MiB", low=1.0, high=1_048_576.0)
    memory_limit: str = setting("512MiB", "Memory bound of rerun.mode serve (oldest data dropped)")
    url: str = setting("rerun+http://127.0.0.1:9876/proxy", "Viewer address of rerun.mode connect")
    rate: float = setting(10.0, "Frames per second logged to Rerun (node clock)", unit="Hz", low=0.1, high=60.0)

    def __post_init__(self):
        check_settings(self)


OCEAN = Group("ocean", OceanConfig, title="the procedural ocean")
RIPPLES = Group("ocean.ripples", RippleConfig, optional=True, title="a ripple layer on the ocean; disturb target "
                "'ocean'")
POOL = Group("pool", PoolConfig, optional=True, title="the interactive height-field pool; topics pool/*")
SPH = Group("sph", SPHConfig, optional=True, title="the SPH particle fluid; topic sph/particles")
SCENE = Group("scene", SceneConfig, runtime=False, title="the test scene")
LIGHT = Group("scene", LightConfig, title="the sun, the ocean floor and the water's clarity")
CAUSTICS = Group("caustics", CausticsConfig, optional=True, title="the caustics maps; topics "
                 "caustics/<surface>/image and grid_info")
CAMERA = Group("camera", CameraConfig, optional=True, title="the underwater camera; topics camera/image and "
               "camera/camera_info")
RERUN = Group("rerun", RerunConfig, runtime=False, title="Rerun logging")
PUBLISH = Group("", PublishConfig, title="publishing")
LIMITS = Group("limits", budget.Limits, runtime=False, title="the budget every configuration must fit")
GROUPS = (OCEAN, RIPPLES, POOL, SPH, SCENE, LIGHT, CAUSTICS, CAMERA, RERUN, PUBLISH, LIMITS)


def parameters() -> list[Parameter]:
    """Every parameter of the node, in declaration order."""
    return [p for group in GROUPS for p in group.parameters()]


def parameter_table() -> dict[str, Parameter]:
    return {p.name: p for p in parameters()}


def defaults() -> dict:
    return {p.name: p.default for p in parameters()}


def world_config_from(values: dict) -> WorldConfig:
    """The world these parameter values describe, within the budget of their ``limits.*`` (ValueError with the
    reason, or the estimate, when they describe none or one over the budget)."""
    config = WorldConfig(OCEAN.build(values), POOL.build(values), RIPPLES.build(values), SPH.build(values))
    budget.check(config, PUBLISH.build(values).publish_rate, LIMITS.build(values), CAUSTICS.build(values),
                 CAMERA.build(values))
    return config


def world_from(values: dict) -> World:
    config = world_config_from(values)
    return World(config.ocean, config.pool, config.ripples, config.sph)


def check_values(values: dict) -> dict:
    """The values checked and normalised parameter by parameter (ValueError naming the first bad one)."""
    table = parameter_table()
    out = {}
    for name, value in values.items():
        if name not in table:
            raise ValueError(f"unknown parameter {name!r}")
        out[name] = table[name].check(value)
    return out


def load_parameter_file(path, node_name: str = "ocean_node") -> dict:
    """Parameter values by name from a ROS 2 parameter YAML file (``/**:`` or ``<node_name>:`` sections, then
    ``ros__parameters``; nested keys join with dots), over the defaults; unknown names, wrong types and
    out-of-range values raise ValueError naming the file and the parameter."""
    data = yaml.safe_load(Path(path).read_text()) or {}
    if not isinstance(data, dict):
        raise ValueError(f"{path}: not a ROS 2 parameter file (a mapping of node names)")
    values = defaults()
    for section in ("/**", node_name, "/" + node_name):
        params = (data.get(section) or {}).get("ros__parameters") or {}
        flat = {k: v for k, v in _flatten(params).items() if k != "use_sim_time"}
        try:
            values.update(check_values(flat))
        except ValueError as error:
            raise ValueError(f"{path}: {error}") from None
    return values


def _flatten(params: dict, prefix: str = "") -> dict:
    out = {}
    for key, value in params.items():
        if isinstance(value, dict):
            out.update(_flatten(value, f"{prefix}{key}."))
        else:
            out[prefix + str(key)] = value
    return out
