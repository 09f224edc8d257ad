"""The one configuration schema: every config field is a parameter, values are checked once, YAML's retyping is
undone, the README table is the schema's, and the core imports nothing of ROS."""
import dataclasses
import math
import subprocess
import sys
from pathlib import Path

import pytest

from water_sim.config import groups
from water_sim.config.__main__ import replace_table
from water_sim.particles.scenes import SPHConfig
from water_sim.particles.solvers import SOLVERS
from water_sim.surfaces.ocean import OCEAN_MODELS, OceanConfig
from water_sim.surfaces.sea_state import SPECTRA, SeaState
from water_sim.surfaces.spreading import SPREADINGS

pytestmark = pytest.mark.unit

REPO = Path(__file__).resolve().parents[1]


def _field_parameter_names(cls, prefix: str) -> list[tuple[str, list[str]]]:
    """(field path, the parameter names it should have) for every field of cls, its nested configs and every
    registered solver's settings."""
    out = []
    for f in dataclasses.fields(cls):
        meta = f.metadata
        if "nested" in meta:
            out += _field_parameter_names(type(getattr(cls(), f.name)), prefix)
        elif "per_choice" in meta:
            for name in meta["per_choice"][1].names():
                out += _field_parameter_names(meta["per_choice"][1][name].Settings, f"{prefix}{name}.")
        else:
            components = meta["setting"].components if "setting" in meta else ()
            names = [f"{prefix}{f.name}_{c}" for c in components] or [f"{prefix}{f.name}"]
            out.append((f"{cls.__name__}.{f.name}", names))
    return out


def test_every_field_of_every_config_is_a_parameter():
    table = groups.parameter_table()
    missing = []
    for group in groups.GROUPS:
        prefix = f"{group.prefix}." if group.prefix else ""
        for path, names in _field_parameter_names(group.config, prefix):
            missing += [f"{path} -> {n}" for n in names if n not in table]
    assert not missing
    # all 26 fields SPHConfig had before the split are reachable (15 solver-tuning ones now per solver)
    for name in ("sph.drop_height", "sph.max_particles", "sph.gravity", "sph.pbf.iterations", "sph.pbf.substeps",
                 "sph.pbf.frame_dt", "sph.pbf.xsph", "sph.wcsph.viscosity", "sph.lennard_jones.viscosity",
                 "sph.dfsph.max_error", "sph.dfsph.max_div_error", "sph.dfsph.max_iterations", "sph.dfsph.viscosity",
                 "sph.dfsph.xsph", "sph.dfsph.max_dt", "sph.dfsph.cfl", "ocean.small_wave_cutoff"):
        assert name in table, name


def test_choices_come_from_the_registries():
    table = groups.parameter_table()
    assert table["sph.solver"].choices == SOLVERS.names() and "dfsph" in SOLVERS.names()
    assert table["ocean.model"].choices == OCEAN_MODELS.names()
    assert table["ocean.spectrum"].choices == SPECTRA.names()
    assert table["ocean.spreading"].choices == SPREADINGS.names()


def test_defaults_build_the_default_configs_and_round_trip():
    values = groups.defaults()
    assert groups.OCEAN.build(values) == OceanConfig()
    assert groups.POOL.build(values) is None and groups.SPH.build(values) is None
    values.update({"sph.enabled": True, "pool.enabled": True})
    assert groups.SPH.build(values) == SPHConfig()
    for group in groups.GROUPS:
        config = group.build(values)
        assert group.build({**values, **group.values_of(config)}) == config


def test_parameter_spellings_of_sentinels():
    values = groups.defaults()
    deep = groups.OCEAN.build(values)
    assert math.isinf(deep.sea_state.depth) and deep.sea_state.gamma is None
    shallow = groups.OCEAN.build({**values, "ocean.depth": 20.0, "ocean.gamma": 2.0})
    assert shallow.sea_state.depth == 20.0 and shallow.sea_state.gamma == 2.0
    with pytest.raises(ValueError, match="ocean.gamma"):   # 0 means "the rule"; 0.5 is outside [1, 10]
        groups.OCEAN.build({**values, "ocean.gamma": 0.5})
    with pytest.raises(ValueError):   # in Python the sentinel is inf / None, not the parameter spelling 0
        SeaState(depth=0.0)


@pytest.mark.parametrize("name, value, reason", [
    ("ocean.wind_speed", 1e308, "ocean.wind_speed"), ("ocean.wind_speed", math.nan, "finite"),
    ("ocean.grid_size", 257, "multiple of 2"), ("ocean.grid_size", 64.5, "int"),
    ("sph.solver", "sph", "one of"), ("pool.boundary", True, "string"), ("publish_rate", 0.0, "publish_rate"),
])
def test_bad_values_are_refused_with_the_parameter_named(name, value, reason):
    with pytest.raises(ValueError, match=reason):
        groups.check_values({name: value})


def test_values_that_yaml_retypes_are_accepted(tmp_path):
    """YAML 1.1 (PyYAML, rcl's parser, -p name:=value) reads off as false and 30 as an int."""
    path = tmp_path / "p.yaml"
    path.write_text("/**:\n  ros__parameters:\n    rerun.mode: off\n    publish_rate: 30\n    frame_id: 7\n"
                    "    ocean:\n      wind_speed: 12\n")
    values = groups.load_parameter_file(path)
    assert values["rerun.mode"] == "off" and values["publish_rate"] == 30.0
    assert values["frame_id"] == "7" and values["ocean.wind_speed"] == 12.0
    assert groups.check_values({"rerun.mode": "none"}) == {"rerun.mode": "off"}
    with pytest.raises(ValueError, match="quote"):
        groups.check_values({"frame_id": True})
    # the audit: which string parameters YAML can retype, decided from their values, not from a list
    retyped = sorted(p.name for p in groups.parameters() if p.retyped_by_yaml)
    assert retyped == ["camera.frame_id", "frame_id", "rerun.memory_limit", "rerun.mode", "rerun.path", "rerun.url"]


def test_readme_parameter_table_is_the_schema():
    text = (REPO / "README.md").read_text()
    assert replace_table(text) == text, "run: python -m water_sim.config --write README.md"


def test_core_and_scene_cli_import_nothing_of_ros_or_rerun():
    code = ("import sys, water_sim.scene.__main__, water_sim.config.groups, water_sim.world, water_sim.optics, "
            "water_sim.particles.fluid\n"
            "bad = sorted(m for m in sys.modules if m.split('.')[0] in ('rclpy', 'rerun') or "
            "m.startswith('water_sim.ros') or m.startswith('water_sim.viz'))\n"
            "print(bad); sys.exit(1 if bad else 0)")
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, cwd=REPO)
    assert run.returncode == 0, run.stdout + run.stderr


def test_the_repository_cites_only_its_own_files():
    outside = "shared" + "/references"   # split so this file does not match itself
    tracked = subprocess.run(["git", "ls-files"], capture_output=True, text=True, cwd=REPO, check=True).stdout
    hits = []
    for name in tracked.split():
        path = REPO / name
        if path.suffix in (".png", ".svg") or not path.is_file():
            continue
        if outside in path.read_text(errors="ignore"):
            hits.append(name)
    assert not hits
