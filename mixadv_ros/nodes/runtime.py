"""The ``main()`` of every node: init, build, spin, and shut down in ``finally``."""

from __future__ import annotations

from collections.abc import Callable

import rclpy
from rclpy.exceptions import (
    InvalidParameterValueException,
    NameValidationException,
    ParameterException,
)
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node

# What a node's constructor raises for a refused setting or a file that does not load.
REFUSED = (InvalidParameterValueException, ParameterException, NameValidationException,
           ValueError, OSError)


def run_node(name: str, make_node: Callable[[], Node], args: list[str] | None = None,
             refused: tuple[type[BaseException], ...] = REFUSED) -> int:
    """Spin the node that ``make_node`` builds until Ctrl-C or shutdown.

    Returns 0, or 1 (with a fatal log line giving the reason) when the constructor
    refused its settings. Jazzy's ``rclpy.init`` is no context manager, hence the
    ``finally``.
    """
    rclpy.init(args=args)
    node = None
    try:
        try:
            node = make_node()
        except refused as error:
            rclpy.logging.get_logger(name).fatal(f"cannot run: {error}")
            return 1
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            close = getattr(node, "close", None)
            if callable(close):
                close()
            node.destroy_node()
        rclpy.try_shutdown()
    return 0
