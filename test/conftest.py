"""Test-wide environment: DDS stays on loopback in a domain of this run's own, and MuJoCo
renders headless. Set before anything imports rclpy or mujoco."""

import os
import random

os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ.setdefault("ROS_DOMAIN_ID", str(random.SystemRandom().randint(5, 95)))
os.environ.setdefault("MUJOCO_GL", "egl")
