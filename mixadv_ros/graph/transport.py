"""The DDS transport settings of every mixadv_ros process: Fast DDS's default profile
file, ``fastdds.xml`` beside this module, whose data writers send a heartbeat every
0.1 s (Fast DDS's default: 3 s).

Reliable delivery repairs a lost sample only after a heartbeat (the reader answers it
with the sequence numbers it lacks), and a writer knows a sample arrived only from the
acknowledgement that answers one. With the default period one lost datagram holds a
reliable topic up for up to 3 s; ``python -m mixadv_ros.graph.transport`` measures the
acknowledgement time of a small message with and without the profile.

A profile file of the user's own (``FASTRTPS_DEFAULT_PROFILES_FILE`` or
``FASTDDS_DEFAULT_PROFILES_FILE`` set) is kept, and another RMW than Fast DDS is left
alone.
"""

from __future__ import annotations

import os
from collections.abc import MutableMapping
from pathlib import Path

PROFILE = Path(__file__).with_name("fastdds.xml")
PROFILE_VARIABLES = ("FASTRTPS_DEFAULT_PROFILES_FILE", "FASTDDS_DEFAULT_PROFILES_FILE")


def use_transport_profile(env: MutableMapping[str, str] | None = None) -> bool:
    """Point Fast DDS at ``PROFILE`` in ``env`` (default: this process's environment,
    before ``rclpy.init``). Returns whether it did (not when the user set a profile
    file, or chose another RMW)."""
    env = os.environ if env is None else env
    rmw = env.get("RMW_IMPLEMENTATION", "rmw_fastrtps_cpp") or "rmw_fastrtps_cpp"
    if not rmw.startswith("rmw_fastrtps") or any(env.get(v) for v in PROFILE_VARIABLES):
        return False
    env["FASTRTPS_DEFAULT_PROFILES_FILE"] = str(PROFILE)
    return True


def acknowledgement_times(profile: bool, messages: int = 5) -> list[float]:
    """Seconds from publishing a 100-byte reliable message to its acknowledgement by a
    subscriber in another process, for ``messages`` messages, with the profile or
    without it (a child process each side; the caller's domain, on loopback)."""
    import subprocess
    import sys

    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    for variable in PROFILE_VARIABLES:
        env.pop(variable, None)
    if profile:
        use_transport_profile(env)
    command = [sys.executable, "-m", "mixadv_ros.graph.transport", "--role"]
    reader = subprocess.Popen([*command, "reader"], env=env)
    try:
        done = subprocess.run([*command, "writer", "--messages", str(messages)], env=env,
                              capture_output=True, text=True, timeout=120, check=True)
    finally:
        reader.terminate()
        reader.wait(10)
    return [float(x) for x in done.stdout.split()]


def _role(role: str, messages: int) -> None:
    import time

    import rclpy
    from rclpy.context import Context
    from rclpy.duration import Duration
    from rclpy.executors import SingleThreadedExecutor
    from std_msgs.msg import UInt8MultiArray

    from mixadv_ros.graph.contract import EPISODE_QOS

    context = Context()
    rclpy.init(context=context)
    try:
        node = rclpy.create_node(f"transport_{role}", context=context)
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(node)
        if role == "reader":
            node.create_subscription(UInt8MultiArray, "/transport_check", lambda _: None,
                                     EPISODE_QOS)
            executor.spin()
            return
        writer = node.create_publisher(UInt8MultiArray, "/transport_check", EPISODE_QOS)
        while writer.get_subscription_count() < 1:
            executor.spin_once(timeout_sec=0.05)
        time.sleep(1.0)  # discovery settles on both sides
        for _ in range(messages):
            start = time.monotonic()
            writer.publish(UInt8MultiArray(data=bytes(100)))
            if not writer.wait_for_all_acked(Duration(seconds=10)):
                raise SystemExit("no acknowledgement within 10 s")
            print(f"{time.monotonic() - start:.4f}", flush=True)
            time.sleep(0.3)
    except KeyboardInterrupt:
        pass
    finally:
        rclpy.try_shutdown(context=context)


def main(args: list[str] | None = None) -> int:
    """Without ``--role``: the acknowledgement times with Fast DDS's default and with
    the profile."""
    import argparse

    import numpy as np

    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--role", choices=["reader", "writer"])
    parser.add_argument("--messages", type=int, default=5)
    options = parser.parse_args(args)
    if options.role:
        _role(options.role, options.messages)
        return 0
    for profile in (False, True):
        times = np.array(acknowledgement_times(profile, options.messages)) * 1e3
        name = f"profile {PROFILE.name}" if profile else "Fast DDS default"
        print(f"{name:22s} acknowledged in median {np.median(times):6.0f} ms, "
              f"max {times.max():6.0f} ms ({len(times)} messages)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
