"""Test-wide environment and markers.

Environment: DDS stays on loopback in domains of this run's own (one per test module,
and one per test where a module asks for ``own_domain``), and MuJoCo renders
headless. Set before anything imports rclpy or mujoco.

Markers, assigned here from what a test uses (its own code, the fixtures it requests
and, transitively, the functions and classes of test/ and mixadv_ros/ that it names):

- ``ros``: starts ROS 2 (``rclpy.init``, a node, the ``ros_harness`` helpers);
- ``slow``: starts processes (``subprocess``, ``multiprocessing``, a node process),
  or is one of the few in-process tests listed in ``LONG_RUNNING`` (several seconds).

``make test-fast`` runs ``-m "not ros and not slow"``: the unit tests, with no DDS and
no processes. In such a run a test that starts ROS or a process anyway (the analysis
missed it) fails with a message naming the marker to add by hand
(``@pytest.mark.ros`` / ``@pytest.mark.slow``). ``make test`` (CI) runs everything.
"""

from __future__ import annotations

import importlib
import inspect
import itertools
import os
import random
import sys
import types
from pathlib import Path

os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ.setdefault("ROS_DOMAIN_ID", str(random.SystemRandom().randint(5, 95)))
os.environ.setdefault("MUJOCO_GL", "egl")

from mixadv_ros.graph.transport import use_transport_profile  # noqa: E402

use_transport_profile()  # the nodes' heartbeats (0.1 s) for this process's nodes too

import pytest  # noqa: E402

from mixadv_ros.learning.grasp_net import configure_cpu  # noqa: E402

# One intra-op thread: the suite also runs MuJoCo workers, and torch's spin-waiting
# threads on a busy 2-core machine make training steps ten times slower. Subnormals
# flushed as in every node and worker, so that reference computations here match them.
configure_cpu(1)

ROOT = Path(__file__).resolve().parents[1]
_OWN = (str(ROOT / "test"), str(ROOT / "mixadv_ros"))
#: Attributes of rclpy whose use starts ROS 2.
_ROS_CALLS = {"init", "create_node", "spin", "spin_once", "spin_until_future_complete"}
#: Modules whose use starts processes (and the attributes of other modules that do).
_PROCESS_MODULES = {"subprocess", "multiprocessing"}
_PROCESS_CALLS = {"ProcessPoolExecutor", "fork", "forkpty", "spawnv", "spawnve", "system",
                  "execv", "execve", "posix_spawn"}
#: Callers allowed to start a helper process in a fast run (ctypes.util.find_library
#: runs ldconfig when a library such as EGL is loaded).
_ALLOWED_CALLERS = {"ctypes.util", "platform", "uuid"}
_MAX_DEPTH = 12
#: In-process tests that run for several seconds (tiny end-to-end training, report
#: figures), marked ``slow`` too so that the unit subset stays under a minute. Measured
#: with ``pytest -m "not ros and not slow" --durations=15 test`` (s, on the shared
#: 2-core machine under load); a test id, or (module, fixture) for every test of the
#: module that requests a slow module-scoped fixture.
LONG_RUNNING = {
    "test/test_protocol.py::test_a_tiny_seeded_training_run_lifts_the_bar_more_often_than_random_grasps": 22.1,  # noqa: E501
    "test/test_study.py::test_write_study_draws_robust_rate_against_p_help_with_intervals": 12.9,
    "test/test_report.py::test_report_without_force_records": 9.0,
    ("test_report", "report"): 8.9,
    "test/test_algorithm.py::test_update_fits_the_recorded_targets": 6.3,
    "test/test_agents_oracles.py::test_intent_oracle_ignores_exactly_the_helps": 5.8,
    "test/test_stats.py::test_the_papers_own_numbers_give_its_analysis": 4.9,
}


def _own(obj: object) -> bool:
    """Defined in this repository's test/ or mixadv_ros/ (worth looking into)."""
    code = getattr(obj, "__code__", None)
    if code is not None:
        return code.co_filename.startswith(_OWN)
    try:
        source = inspect.getsourcefile(obj)  # type: ignore[arg-type]
    except TypeError:
        return False
    return bool(source) and source.startswith(_OWN)


def _imported(name: str) -> types.ModuleType | None:
    """The module a function-local ``import name`` binds, for the modules that matter
    here (imported now if need be: a node module imports rclpy only when it runs)."""
    if name in sys.modules:
        return sys.modules[name]
    if name.split(".")[0] not in {"rclpy", "mixadv_ros", *_PROCESS_MODULES}:
        return None
    try:
        return importlib.import_module(name)
    except ImportError:
        return None


class _Usage:
    """What code reaches, ``ros`` and/or ``slow``, from the names it uses: our own
    functions and classes are looked into (memoised per code object); rclpy, subprocess
    and multiprocessing are what mark."""

    def __init__(self) -> None:
        self._done: dict[int, set[str]] = {}

    def of_code(self, code: types.CodeType, namespace: dict, depth: int) -> set[str]:
        key = id(code)
        if key in self._done:
            return self._done[key]
        self._done[key] = set()  # recursion guard
        kinds: set[str] = set()
        if depth < _MAX_DEPTH:
            names = set(code.co_names)
            for const in code.co_consts:  # nested functions, lambdas, comprehensions
                if isinstance(const, types.CodeType):
                    kinds |= self.of_code(const, namespace, depth + 1)
            for name in names:
                if name in namespace:
                    kinds |= self.of_object(namespace[name], names, depth + 1)
                elif (module := _imported(name)) is not None:  # imported inside the function
                    kinds |= self.of_object(module, names, depth + 1)
        self._done[key] = kinds
        return kinds

    def of_object(self, obj: object, names: set[str], depth: int) -> set[str]:
        """``names``: the attribute names the referring code uses (``rclpy.init``)."""
        if isinstance(obj, types.ModuleType):
            top = obj.__name__.split(".")[0]
            if top == "rclpy":
                return {"ros"} if names & _ROS_CALLS else set()
            if top in _PROCESS_MODULES or names & _PROCESS_CALLS and top in ("os", "concurrent"):
                return {"slow"}
            kinds: set[str] = set()
            if _own(obj):  # module.function of our own modules
                for name in names & set(vars(obj)):
                    value = vars(obj)[name]
                    if not isinstance(value, types.ModuleType):
                        kinds |= self.of_object(value, set(), depth)
            return kinds
        module = getattr(obj, "__module__", None) or ""
        if module.split(".")[0] in _PROCESS_MODULES and callable(obj):
            return {"slow"}  # from subprocess import run
        if module.split(".")[0] == "rclpy" and getattr(obj, "__name__", "") in _ROS_CALLS:
            return {"ros"}  # from rclpy import init
        kinds = {"ros"} if module == "ros_harness" and callable(obj) else set()
        function = getattr(obj, "__func__", obj)
        if isinstance(function, types.FunctionType):
            function = inspect.unwrap(function)  # e.g. @contextmanager
            if _own(function):
                kinds |= self.of_code(function.__code__, function.__globals__, depth)
        elif isinstance(obj, type) and _own(obj):
            for value in vars(obj).values():
                value = getattr(value, "__func__", value)
                value = value.fget if isinstance(value, property) else value
                if isinstance(value, types.FunctionType):
                    value = inspect.unwrap(value)
                    kinds |= self.of_code(value.__code__, value.__globals__, depth)
        return kinds


_USAGE = _Usage()


def usage(item: pytest.Function) -> set[str]:
    """``ros`` / ``slow``: what the test function and the fixtures it requests reach
    (and ``slow`` for the tests of ``LONG_RUNNING``)."""
    kinds = _USAGE.of_object(item.function, set(), 0)
    module = getattr(item.module, "__name__", "")
    if item.nodeid.split("[")[0] in LONG_RUNNING or any(
            (module, name) in LONG_RUNNING for name in item.fixturenames):
        kinds.add("slow")
    for defs in item._fixtureinfo.name2fixturedefs.values():
        for fixturedef in defs:
            if getattr(fixturedef.func, "__name__", "") != "_fast_subset_guard":
                kinds |= _USAGE.of_object(fixturedef.func, set(), 0)
    return kinds


def pytest_configure(config: pytest.Config) -> None:
    config.addinivalue_line("markers", "ros: starts ROS 2 (rclpy.init, nodes, DDS)")
    config.addinivalue_line("markers", "slow: starts processes")


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    for item in items:
        if not isinstance(item, pytest.Function):
            continue
        for kind in sorted(usage(item)):
            if item.get_closest_marker(kind) is None:
                item.add_marker(kind)


def _excluded(config: pytest.Config) -> set[str]:
    expression = config.getoption("markexpr") or ""
    return {kind for kind in ("ros", "slow") if f"not {kind}" in expression}


#: ROS domains of this run: ids in 5..101 (above 101 a domain's ports reach Linux's
#: ephemeral range), counted on from the run's own ``ROS_DOMAIN_ID``. Under
#: pytest-xdist (``make test`` runs ``-n 2``) each worker process counts in a share of
#: its own, so that two modules running at once never meet in one domain.
_ALL_DOMAIN_IDS = range(5, 102)
_WORKERS = max(1, int(os.environ.get("PYTEST_XDIST_WORKER_COUNT", "1")))
_WORKER = int(os.environ.get("PYTEST_XDIST_WORKER", "gw0").removeprefix("gw") or 0) % _WORKERS
_SHARE = len(_ALL_DOMAIN_IDS) // _WORKERS
_DOMAIN_IDS = _ALL_DOMAIN_IDS[_WORKER * _SHARE:(_WORKER + 1) * _SHARE]
_START = int(os.environ["ROS_DOMAIN_ID"])
_DOMAINS = itertools.count(_ALL_DOMAIN_IDS.index(_START) % _SHARE
                           if _START in _ALL_DOMAIN_IDS else 0)


def _next_domain():
    """This process (and the nodes it starts meanwhile) in the next domain, then back."""
    previous = os.environ["ROS_DOMAIN_ID"]
    os.environ["ROS_DOMAIN_ID"] = str(_DOMAIN_IDS[next(_DOMAINS) % len(_DOMAIN_IDS)])
    yield
    os.environ["ROS_DOMAIN_ID"] = previous


#: Each test module in a ROS domain of its own: a participant that an earlier module
#: left behind (a node killed with SIGKILL stays in the others' discovery until its
#: lease runs out, and keeps its matched readers and writers) never meets this one's.
_module_domain = pytest.fixture(scope="module", autouse=True, name="_module_domain")(
    _next_domain)
#: A domain for one test alone (for the tests of a module that kill nodes).
own_domain = pytest.fixture(name="own_domain")(_next_domain)


@pytest.fixture(autouse=True)
def _fast_subset_guard(request, monkeypatch):
    """In a run that leaves out ``ros`` or ``slow`` tests, a test without the marker
    that starts ROS or a process fails and says which marker it lacks."""
    excluded = _excluded(request.config) - {
        kind for kind in ("ros", "slow") if request.node.get_closest_marker(kind)}
    if "ros" in excluded:
        import rclpy

        def no_ros(*_args, **_kwargs):
            pytest.fail(f"{request.node.nodeid} starts ROS 2 but is not marked: add "
                        f"@pytest.mark.ros", pytrace=False)

        monkeypatch.setattr(rclpy, "init", no_ros)
    if "slow" in excluded:
        import multiprocessing.process
        import subprocess

        popen_init = subprocess.Popen.__init__

        def no_process(*args, **kwargs):
            frame = sys._getframe(1)
            while frame is not None and frame.f_globals.get("__name__") == "subprocess":
                frame = frame.f_back  # subprocess.run -> Popen: who called run
            if frame is not None and frame.f_globals.get("__name__") in _ALLOWED_CALLERS:
                return popen_init(*args, **kwargs)
            pytest.fail(f"{request.node.nodeid} starts a process but is not marked: add "
                        f"@pytest.mark.slow", pytrace=False)

        monkeypatch.setattr(subprocess.Popen, "__init__", no_process)
        monkeypatch.setattr(multiprocessing.process.BaseProcess, "start", no_process)
    yield
