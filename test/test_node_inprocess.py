"""MonitorNode in this process, its callbacks called directly: the failure paths that cannot be
provoked over topics (the inputs are validated before they reach the model) must be caught,
reported as ERROR and leave the node working."""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

import pytest

pytestmark = pytest.mark.ros


@pytest.fixture
def node(ros_domain: int) -> Iterator[Any]:
    import rclpy
    from rclpy.parameter import Parameter

    from corrugation_monitor.node import MonitorNode

    context = rclpy.Context()
    rclpy.init(context=context)
    n = MonitorNode(
        context=context,
        parameter_overrides=[Parameter("max_input_age", value=3600.0)],
    )
    try:
        yield n
    finally:
        n.destroy_node()
        context.try_shutdown()


def _float(value: float) -> Any:
    from std_msgs.msg import Float64

    return Float64(data=value)


def _status(node: Any) -> tuple[int, str, dict[str, str]]:
    (st,) = node.diagnostics().status
    return st.level[0], st.message, {kv.key: kv.value for kv in st.values}


class _Broken:
    def __getattr__(self, name: str) -> Any:
        raise RuntimeError(f"broken evaluator ({name})")


def test_a_failing_evaluation_is_reported_and_the_node_goes_on(node: Any) -> None:
    node._on_axle_load(_float(100e3))
    node._on_braking(_float(0.002))
    node._on_speed(_float(20.0))
    assert _status(node)[0] == 0
    good = node._monitor.evaluator
    node._monitor.evaluator = _Broken()
    node._on_speed(_float(21.0))  # must not raise
    level, message, values = _status(node)
    assert level == 2 and "broken evaluator" in message, message
    assert values["internal_errors"] == "0"  # an evaluation error is not an internal one
    node._monitor.evaluator = good
    node._on_speed(_float(22.0))
    assert _status(node)[0] == 0


def test_an_unexpected_error_in_a_callback_is_caught_and_reported_once(node: Any) -> None:
    class Exploding:
        def __getattr__(self, name: str) -> Any:
            raise KeyError(name)

    good = node._monitor
    node._monitor = Exploding()
    for callback in (node._on_speed, node._on_braking, node._on_axle_load):
        callback(_float(1.0))  # must not raise
    node._monitor = good
    level, message, values = _status(node)
    assert level == 2 and "internal error" in message, message
    assert values["internal_errors"] == "3"
    level, message, _ = _status(node)  # reported; the next report is about the state again
    assert level != 2, message
