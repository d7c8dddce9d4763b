"""Test-wide environment: DDS stays on loopback in a domain of this run's own, and MuJoCo
renders headless. Set before anything imports rclpy or mujoco."""

import os
import random

os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ.setdefault("ROS_DOMAIN_ID", str(random.SystemRandom().randint(5, 95)))
os.environ.setdefault("MUJOCO_GL", "egl")

import torch  # noqa: E402

# One intra-op thread: the suite also runs MuJoCo workers, and torch's spin-waiting
# threads on a busy 2-core machine make training steps ten times slower.
torch.set_num_threads(1)
