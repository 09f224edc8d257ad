"""The ROS adapter's own rules, in process: service callbacks cannot raise, descriptors come from the schema."""
import pytest
from rcl_interfaces.msg import ParameterType
from std_srvs.srv import Trigger

from water_sim.config import groups
from water_sim.ros.ocean_node import guarded_service
from water_sim.ros.parameters import descriptor
from water_sim_interfaces.srv import SpawnBody

pytestmark = pytest.mark.unit


class _Log:
    def __init__(self):
        self.warnings, self.errors = [], []

    def warning(self, text):
        self.warnings.append(text)

    def error(self, text):
        self.errors.append(text)


def test_unexpected_exceptions_become_refused_answers_with_the_reason():
    def _on_spawn_body(request, response):
        raise AttributeError("'NoneType' object has no attribute 'spawn'")   # what a race used to raise

    log = _Log()
    response = guarded_service(_on_spawn_body, log)(SpawnBody.Request(), SpawnBody.Response(id=7))
    assert response.success is False and response.id == -1 and "internal error" in response.message
    assert "AttributeError" in log.errors[0] and "Traceback" in log.errors[0]


def test_value_errors_are_refusals():
    def _on_reset(request, response):
        raise ValueError("not now")

    log = _Log()
    response = guarded_service(_on_reset, log)(Trigger.Request(), Trigger.Response(success=True))
    assert response.success is False and response.message == "not now" and "reset refused" in log.warnings[0]


def test_descriptors_carry_type_range_unit_and_values():
    table = groups.parameter_table()
    grid = descriptor(table["ocean.grid_size"])
    assert grid.type == ParameterType.PARAMETER_INTEGER and grid.integer_range[0].step == 2
    assert (grid.integer_range[0].from_value, grid.integer_range[0].to_value) == (16, 2048)
    depth = descriptor(table["ocean.depth"])   # 0 (deep water) is inside the ROS range, 0.005 is refused by us
    assert depth.floating_point_range[0].from_value == 0.0 and "(m)" in depth.description
    assert "dfsph" in descriptor(table["sph.solver"]).additional_constraints
