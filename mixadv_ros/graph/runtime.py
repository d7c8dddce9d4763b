"""The ``main()`` of every node: init, build, spin, and shut down in ``finally``.

SIGINT and SIGTERM end a node cleanly (exit 0, no traceback): rclpy's signal handler
shuts the context down, possibly while one of the node's callbacks is running; whatever
that callback then raises (e.g. ``RCLError: publisher's context is invalid``) is the
shutdown, not a fault. An error raised while the context is still valid is a real fault
and is raised.
"""

from __future__ import annotations

import sys
from collections.abc import Callable

import rclpy
from rclpy.exceptions import (
    InvalidParameterValueException,
    NameValidationException,
    ParameterException,
)
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node

from mixadv_ros.graph.params import describe_settings
from mixadv_ros.graph.transport import use_transport_profile

# What a node's constructor raises for a refused setting or a file that does not load.
REFUSED = (InvalidParameterValueException, ParameterException, NameValidationException,
           ValueError, OSError)


def wants_help(args: list[str] | None) -> bool:
    """``--help`` or ``-h`` among the node's own arguments (before ``--ros-args``)."""
    argv = sys.argv[1:] if args is None else list(args)
    if "--ros-args" in argv:
        argv = argv[:argv.index("--ros-args")]
    return "--help" in argv or "-h" in argv


def node_help(name: str, settings: type | None, summary: str = "") -> str:
    """The ``--help`` text of a node: what it is, how to set parameters, the parameters."""
    lines = [f"usage: {name} [--ros-args -r __ns:=/cell0 -p NAME:=VALUE "
             f"--params-file config/{name}.yaml]", ""]
    if summary:
        lines += [summary.strip(), ""]
    if settings is not None:
        lines += ["parameters:", describe_settings(settings)]
    return "\n".join(lines)


def run_node(name: str, make_node: Callable[[], Node], args: list[str] | None = None,
             refused: tuple[type[BaseException], ...] = REFUSED,
             settings: type | None = None, summary: str = "") -> int:
    """Spin the node that ``make_node`` builds until Ctrl-C or shutdown.

    Returns 0, or 1 (with a fatal log line giving the reason) when the constructor
    refused its settings or the node's ``close()`` failed. ``--help`` prints the
    node's parameters (from its ``settings`` dataclass, see ``graph.params``) and returns
    0 without starting ROS. Jazzy's
    ``rclpy.init`` is no context manager, hence the ``finally``.
    """
    if wants_help(args):
        print(node_help(name, settings, summary))
        return 0
    use_transport_profile()  # before rclpy.init: Fast DDS reads it with the first node
    rclpy.init(args=args)
    log = rclpy.logging.get_logger(name)
    node = None
    try:
        try:
            node = make_node()
        except refused as error:
            log.fatal(f"cannot run: {error}")
            return 1
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except Exception as error:  # noqa: BLE001 - re-raised unless ROS is shutting down
        if rclpy.ok():
            raise
        # Not the node's own logger: its /rosout publisher has died with the context.
        # The error is only the context going away under a running callback or wait set
        # (rclpy raises RCLError or similar); it is expected and not worth its text.
        runtime_log = rclpy.logging.get_logger(f"{name}.runtime")
        runtime_log.info("stopped by the shutdown request while ROS was busy; clean stop")
        runtime_log.debug(f"shutdown interrupted: {type(error).__name__}: {error}")
    finally:
        closed = _close(node, log)
        rclpy.try_shutdown()
    return 0 if closed else 1


def _close(node: Node | None, log) -> bool:
    """The node's own ``close()`` (files consistent), then ``destroy_node``. A failure
    of either is logged in one line and the other step still runs; returns whether both
    succeeded."""
    if node is None:
        return True
    ok = True
    for step in (getattr(node, "close", None), node.destroy_node):
        if not callable(step):
            continue
        try:
            step()
        except KeyboardInterrupt:  # a second Ctrl-C: stop closing, quietly
            return False
        except Exception as error:  # noqa: BLE001 - shutdown must not end in a traceback
            ok = False
            log.error(f"{getattr(step, '__name__', step)} failed during shutdown: "
                      f"{type(error).__name__}: {error}")
    return ok
