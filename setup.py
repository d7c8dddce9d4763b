"""ament_python package mixadv_ros (also pip-installable on its own; see README)."""

from glob import glob

from setuptools import find_packages, setup

PACKAGE = "mixadv_ros"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test", "test.*"]),
    package_data={"mixadv_ros.cell": ["models/*.xml", "models/objects/*.xml"],
                  "mixadv_ros.graph": ["fastdds.xml"]},
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        (f"share/{PACKAGE}/config", glob("config/*.yaml")),
        (f"share/{PACKAGE}/msg_docs", glob("msg_docs/*.md")),
    ],
    # ROS 2 (rclpy, messages) comes from the system or from requirements/standalone.txt;
    # it is deliberately not an install requirement.
    # The names of requirements/base.txt (which pins them); test_dependencies checks both
    # against what the code imports.
    install_requires=["mujoco", "numpy", "opencv-python-headless", "torch", "safetensors",
                      "rosbags", "scipy", "statsmodels", "pandas", "matplotlib", "tqdm",
                      "PyYAML"],
    zip_safe=False,
    maintainer="mixadv_ros maintainers",
    maintainer_email="maintainers@mixadv-ros.invalid",
    description="Robot learning of robust grasps in mixed adversarial/collaborative settings",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "cell_demo = mixadv_ros.cell.demo:main",
            "robustness_map = mixadv_ros.cell.robustness:main",
            "cell_benchmark = mixadv_ros.cell.benchmark:main",
            "experiment = mixadv_ros.experiment.protocol:main",
            "pretrain = mixadv_ros.experiment.pretrain:main",
            "sim_bridge = mixadv_ros.nodes.sim_bridge:main",
            "grasp_planner = mixadv_ros.nodes.grasp_planner:main",
            "perturber = mixadv_ros.nodes.perturber:main",
            "learner = mixadv_ros.nodes.learner:main",
            "recorder = mixadv_ros.nodes.recorder:main",
            "reindex = mixadv_ros.tools.reindex:main",
            "offline_learner = mixadv_ros.tools.offline:main",
            "bringup = mixadv_ros.tools.bringup:main",
            "graph_benchmark = mixadv_ros.tools.graph_benchmark:main",
        ],
    },
)
