"""Test-session set-up shared by every test in test/.

ROS isolation is applied in ``pytest_configure``, i.e. before any test module is
imported and so before any ``rclpy.init`` in this process: the run takes one
ROS_DOMAIN_ID from domain_coordinator for its whole duration and restricts
discovery to this host. Child processes (the nodes under test) inherit both
through ``os.environ``.

Fixtures for node tests:

``ros_domain`` (session) -> int
    The ROS_DOMAIN_ID of this run (already exported).
``start_node`` (function) -> callable
    ``start_node(args=(), params_file=None, extra_ros_args=(), *, executable="monitor_node",
    env=None, stop_timeout=10.0) -> NodeProcess``; see ros_harness.start_node. Logs go to
    the test's tmp_path; any node still running at teardown is stopped, and a failed
    test shows the tail of every node's output.
``ros_client`` (function) -> RosTestClient
    A test-side participant in its own rclpy Context, closed at teardown. For more than
    one, or other options, use ``RosTestClient(...)`` as a context manager.
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import pytest
from ros_harness import NodeProcess, RosTestClient
from ros_harness import start_node as _start_node

# Set by the Makefile: the colcon install must be there, and the run must pass tests.
REQUIRE_INSTALL = os.environ.get("CORRUGATION_REQUIRE_INSTALL") == "1"

_domain_stack = contextlib.ExitStack()
_domain_id: int | None = None
_passed = 0


def pytest_configure(config: pytest.Config) -> None:
    global _domain_id
    try:
        import domain_coordinator
    except ImportError as exc:
        raise pytest.UsageError(
            "domain_coordinator is missing (ros-jazzy-domain-coordinator); run the tests "
            "through `make test`, or install requirements/dev.txt"
        ) from exc
    _domain_id = _domain_stack.enter_context(domain_coordinator.domain_id())
    os.environ["ROS_DOMAIN_ID"] = str(_domain_id)
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    # Nothing may widen discovery beyond this host.
    os.environ["ROS_STATIC_PEERS"] = ""
    os.environ.pop("ROS_LOCALHOST_ONLY", None)  # deprecated in Jazzy, would warn


def pytest_unconfigure(config: pytest.Config) -> None:
    _domain_stack.close()


def pytest_report_header(config: pytest.Config) -> list[str]:
    return [
        f"ROS_DOMAIN_ID={_domain_id} ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST",
        f"AMENT_PREFIX_PATH={os.environ.get('AMENT_PREFIX_PATH', '')}",
    ]


def pytest_runtest_logreport(report: pytest.TestReport) -> None:
    global _passed
    if report.when == "call" and report.passed:
        _passed += 1


def pytest_sessionfinish(session: pytest.Session, exitstatus: int) -> None:
    # Under `make test` a run in which nothing passed (all skipped, deselected) is
    # not a success, whatever pytest's own exit status would be.
    if REQUIRE_INSTALL and exitstatus == pytest.ExitCode.OK and _passed == 0:
        session.exitstatus = pytest.ExitCode.NO_TESTS_COLLECTED
        reporter = session.config.pluginmanager.get_plugin("terminalreporter")
        if reporter is not None:
            reporter.write_line(
                "error: no test passed (CORRUGATION_REQUIRE_INSTALL=1 wants at least one)",
                red=True,
            )


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item: pytest.Item, call: pytest.CallInfo[None]) -> Iterator[None]:
    outcome = yield
    report = outcome.get_result()  # type: ignore[attr-defined]
    if report.when == "call":
        item.stash[_CALL_FAILED] = report.failed


_CALL_FAILED = pytest.StashKey[bool]()


@pytest.fixture(scope="session")
def ros_domain() -> int:
    """The ROS_DOMAIN_ID reserved for this test run (exported to os.environ)."""
    assert _domain_id is not None
    return _domain_id


@pytest.fixture
def start_node(
    request: pytest.FixtureRequest, tmp_path: Path, ros_domain: int
) -> Iterator[Callable[..., NodeProcess]]:
    """Factory that starts monitor_node (or another executable) for this test."""
    started: list[NodeProcess] = []

    def start(*args: Any, **kwargs: Any) -> NodeProcess:
        kwargs.setdefault("log_dir", tmp_path / "nodes")
        node = _start_node(*args, **kwargs)
        started.append(node)
        return node

    yield start

    for node in started:
        node.stop()  # no-op for a node the test stopped already
    if request.node.stash.get(_CALL_FAILED, False):
        for node in started:
            print(f"\n=== {node!r}\n{node.describe()}")


@pytest.fixture
def ros_client(ros_domain: int) -> Iterator[RosTestClient]:
    """A RosTestClient for this test, shut down afterwards."""
    with RosTestClient() as client:
        yield client
