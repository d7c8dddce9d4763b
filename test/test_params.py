"""graph.params, the one parameter scheme: declare_settings declares, reads and validates
a settings dataclass; a bad value or change is refused naming the setting; describe_settings
is the --help text."""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass

import pytest
import rclpy
from rcl_interfaces.msg import ParameterType
from rclpy.context import Context
from rclpy.parameter import Parameter

from mixadv_ros.graph.params import check_finite, declare_settings, describe_settings, setting


@dataclass(frozen=True)
class DemoConfig:
    mode: str = setting("random", "random | greedy")
    count: int = setting(3, "how many, >= 1")
    gain: float = setting(0.5, "in [0, 1]", read_only=False)
    verbose: bool = setting(False, "log every step", read_only=False)
    weights: tuple[float, ...] = setting((1.0, 2.0), "per-axis weights")

    def __post_init__(self) -> None:
        if self.mode not in ("random", "greedy"):
            raise ValueError(f"mode must be random or greedy, got {self.mode!r}")
        if isinstance(self.count, bool) or not isinstance(self.count, int) or self.count < 1:
            raise ValueError(f"count must be an integer >= 1, got {self.count!r}")
        check_finite("gain", self.gain, 0.0, 1.0)


@pytest.fixture()
def make_node() -> Iterator:
    context = Context()
    rclpy.init(context=context)
    nodes = []

    def make(**overrides):
        node = rclpy.create_node(f"demo{len(nodes)}", context=context, parameter_overrides=[
            Parameter(name, value=value) for name, value in overrides.items()])
        nodes.append(node)
        return node

    try:
        yield make
    finally:
        for node in nodes:
            node.destroy_node()
        rclpy.shutdown(context=context)


def test_declares_every_setting_with_its_description_and_flags(make_node) -> None:
    node = make_node()
    settings = declare_settings(node, DemoConfig)
    assert settings == DemoConfig()
    descriptors = node.describe_parameters(["mode", "count", "gain", "verbose", "weights"])
    by_name = {d.name: d for d in descriptors}
    assert by_name["mode"].description == "random | greedy" and by_name["mode"].read_only
    assert not by_name["gain"].read_only
    assert by_name["count"].type == ParameterType.PARAMETER_INTEGER
    assert by_name["gain"].type == ParameterType.PARAMETER_DOUBLE
    assert by_name["verbose"].type == ParameterType.PARAMETER_BOOL
    assert by_name["weights"].type == ParameterType.PARAMETER_DOUBLE_ARRAY


def test_reads_given_values_and_converts_an_int_for_a_float(make_node) -> None:
    node = make_node(mode="greedy", count=5, gain=1, weights=[3.0, 4.0])
    settings = declare_settings(node, DemoConfig)
    assert settings == DemoConfig(mode="greedy", count=5, gain=1.0, weights=(3.0, 4.0))
    assert isinstance(settings.gain, float) and isinstance(settings.weights, tuple)


@pytest.mark.parametrize(("overrides", "reason"), [
    ({"mode": "friendly"}, "mode must be random or greedy"),
    ({"count": 0}, "count must be an integer >= 1"),
    ({"gain": 2.5}, "gain must be <= 1.0"),
    ({"gain": float("nan")}, "gain must be a finite number"),
])
def test_a_bad_value_is_refused_naming_the_setting(make_node, overrides, reason) -> None:
    with pytest.raises(ValueError, match=reason):
        declare_settings(make_node(**overrides), DemoConfig)


def test_a_wrongly_typed_value_is_refused(make_node) -> None:
    with pytest.raises(Exception, match="count"):
        declare_settings(make_node(count="many"), DemoConfig)


def test_dynamic_changes_are_checked_whole_and_applied_once(make_node) -> None:
    node = make_node()
    seen: list[DemoConfig] = []
    declare_settings(node, DemoConfig, on_change=seen.append)
    ok = node.set_parameters([Parameter("gain", value=0.75)])[0]
    assert ok.successful and seen == [DemoConfig(gain=0.75)]
    bad = node.set_parameters([Parameter("gain", value=3.0)])[0]
    assert not bad.successful and "gain must be <= 1.0" in bad.reason
    assert node.get_parameter("gain").value == 0.75 and len(seen) == 1
    # The next change builds on the accepted settings, not on the refused ones.
    node.set_parameters([Parameter("verbose", value=True)])
    assert seen[-1] == DemoConfig(gain=0.75, verbose=True)
    read_only = node.set_parameters([Parameter("mode", value="greedy")])[0]
    assert not read_only.successful and seen[-1].mode == "random"


def test_describe_settings_lists_name_type_default_and_description() -> None:
    text = describe_settings(DemoConfig)
    assert "  mode (str, default 'random')\n      random | greedy" in text
    assert "gain (float, default 0.5) (may change while running)" in text
    assert "weights (tuple[float, ...], default [1.0, 2.0])" in text
    with pytest.raises(TypeError, match="not a dataclass"):
        describe_settings(int)
