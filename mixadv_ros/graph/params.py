"""One parameter scheme for every node: a frozen dataclass whose fields carry their
default, description and read-only flag, declared on the node by one helper.

A node's settings are written once::

    @dataclass(frozen=True)
    class PerturberConfig:
        mode: str = setting("random", "random, adversarial, collaborative, mixed, teleop")
        p_help: float = setting(0.5, "probability of helping (mode mixed)", read_only=False)

        def __post_init__(self) -> None:  # the checks, with ValueError naming the problem
            ...

    settings = declare_settings(node, PerturberConfig)   # declares, reads, validates

``declare_settings`` declares every field as a ROS parameter with its description,
reads the values given on the command line or in a params file, and builds the
dataclass; its ``__post_init__`` refuses a bad value with a ``ValueError`` (the node's
``run_node`` turns it into one FATAL line and exit code 1). Parameters that may change
while the node runs (``read_only=False``) are checked by building the dataclass with the
new values, so a bad change is refused with the same reason and nothing is half-applied.
``describe_settings`` renders the same fields for ``--help``.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from typing import Any

from rcl_interfaces.msg import ParameterDescriptor, ParameterType, SetParametersResult

_DESCRIPTION = "description"
_READ_ONLY = "read_only"


def setting(default: Any, description: str, *, read_only: bool = True) -> Any:
    """A dataclass field that is a node parameter (``default`` may be a tuple for an
    array parameter; it is immutable, so no ``default_factory`` is needed)."""
    return dataclasses.field(default=default,
                             metadata={_DESCRIPTION: description, _READ_ONLY: read_only})


def _settings_fields(cls: type) -> list[dataclasses.Field]:
    if not dataclasses.is_dataclass(cls):
        raise TypeError(f"{cls!r} is not a dataclass")
    found = [f for f in dataclasses.fields(cls) if _DESCRIPTION in f.metadata]
    if not found:
        raise TypeError(f"{cls.__name__} has no setting() fields")
    return found


def _ros_type(field: dataclasses.Field, default: Any) -> int:
    hint = str(field.type)
    if isinstance(default, bool) or hint == "bool":
        return ParameterType.PARAMETER_BOOL
    if isinstance(default, int) or hint == "int":
        return ParameterType.PARAMETER_INTEGER
    if isinstance(default, float) or hint == "float":
        return ParameterType.PARAMETER_DOUBLE
    if isinstance(default, str) or hint == "str":
        return ParameterType.PARAMETER_STRING
    if isinstance(default, (tuple, list)):
        if "float" in hint:
            return ParameterType.PARAMETER_DOUBLE_ARRAY
        if "int" in hint:
            return ParameterType.PARAMETER_INTEGER_ARRAY
        return ParameterType.PARAMETER_STRING_ARRAY
    raise TypeError(f"setting {field.name}: no ROS parameter type for {default!r}")


def _to_ros(value: Any) -> Any:
    return list(value) if isinstance(value, tuple) else value


def _from_ros(field: dataclasses.Field, value: Any) -> Any:
    """A parameter value as the dataclass holds it: arrays as tuples, an integer given
    for a float setting as a float (``-p p_help:=1`` means 1.0)."""
    if isinstance(value, list):
        return tuple(value)
    if str(field.type) == "float" and isinstance(value, int) and not isinstance(value, bool):
        return float(value)
    return value


def declare_settings(node, cls: type, *, on_change: Callable[[Any], None] | None = None):
    """Declare every ``setting`` of ``cls`` on ``node``, read them and build ``cls``.

    Parameters
    ----------
    node : rclpy.node.Node
    cls : a frozen dataclass with ``setting`` fields
    on_change : called with the new settings after a change of a ``read_only=False``
        parameter was accepted.

    Raises
    ------
    ValueError
        From ``cls.__post_init__`` (or a wrongly typed value) naming the bad setting.
    """
    fields = _settings_fields(cls)
    defaults = cls()
    by_name = {f.name: f for f in fields}
    for f in fields:
        default = getattr(defaults, f.name)
        ros_type = _ros_type(f, default)
        descriptor = ParameterDescriptor(
            description=f.metadata[_DESCRIPTION], read_only=f.metadata[_READ_ONLY],
            type=ros_type,
            # an integer given for a float setting is accepted (and converted)
            dynamic_typing=ros_type == ParameterType.PARAMETER_DOUBLE)
        node.declare_parameter(f.name, _to_ros(default), descriptor)
    values = {}
    for f in fields:
        value = node.get_parameter(f.name).value
        if value is None:
            raise ValueError(f"parameter {f.name}: no value (expected like "
                             f"{getattr(defaults, f.name)!r})")
        values[f.name] = _from_ros(f, value)
    try:
        settings = cls(**values)
    except TypeError as error:
        raise ValueError(f"{cls.__name__}: {error}") from error
    holder = {"settings": settings}

    def check(parameters) -> SetParametersResult:
        changes = {p.name: _from_ros(by_name[p.name], p.value)
                   for p in parameters if p.name in by_name}
        if not changes:
            return SetParametersResult(successful=True)
        try:
            candidate = dataclasses.replace(holder["settings"], **changes)
        except (ValueError, TypeError) as error:
            return SetParametersResult(successful=False, reason=str(error))
        holder["settings"] = candidate
        if on_change is not None:
            on_change(candidate)
        return SetParametersResult(successful=True)

    node.add_on_set_parameters_callback(check)
    return settings


def describe_settings(cls: type) -> str:
    """The ``--help`` text of a node's settings: name, type, default, description."""
    defaults = cls()
    lines = []
    for f in _settings_fields(cls):
        default = getattr(defaults, f.name)
        shown = list(default) if isinstance(default, tuple) else default
        flag = "" if f.metadata[_READ_ONLY] else " (may change while running)"
        lines.append(f"  {f.name} ({f.type}, default {shown!r}){flag}\n"
                     f"      {f.metadata[_DESCRIPTION]}")
    return "\n".join(lines)


def check_finite(name: str, value: Any, minimum: float | None = None,
                 maximum: float | None = None) -> None:
    """Raise ValueError unless ``value`` is a finite number within the bounds."""
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ValueError(f"{name} must be a finite number, got {value!r}")
    if minimum is not None and value < minimum:
        raise ValueError(f"{name} must be >= {minimum}, got {value!r}")
    if maximum is not None and value > maximum:
        raise ValueError(f"{name} must be <= {maximum}, got {value!r}")
