"""ROS descriptors for the node's parameters: a thin translation of the core schema (``water_sim.config``)."""
from __future__ import annotations

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, ParameterType

from water_sim.config.schema import Parameter

_TYPES = {bool: ParameterType.PARAMETER_BOOL, int: ParameterType.PARAMETER_INTEGER,
          float: ParameterType.PARAMETER_DOUBLE, str: ParameterType.PARAMETER_STRING}


def descriptor(parameter: Parameter) -> ParameterDescriptor:
    """Type, range (ROS checks it too), description with unit, and the valid values in words."""
    unit = parameter.setting.unit
    d = ParameterDescriptor(name=parameter.name, type=_TYPES[parameter.kind],
                            description=parameter.description + (f" ({unit})" if unit else ""),
                            additional_constraints=parameter.range_text(),
                            read_only=False)
    bounds = parameter.ros_range()
    if bounds is not None and parameter.kind is int:
        d.integer_range = [IntegerRange(from_value=int(bounds[0]), to_value=int(bounds[1]),
                                        step=max(parameter.setting.step, 1))]
    elif bounds is not None and parameter.kind is float:
        d.floating_point_range = [FloatingPointRange(from_value=float(bounds[0]), to_value=float(bounds[1]),
                                                     step=0.0)]
    return d
