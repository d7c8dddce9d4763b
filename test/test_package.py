"""The ament_python package: metadata, share files, and what an installed wheel carries."""

import configparser
import subprocess
import sys
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_package_xml_is_format_3_and_names_the_dependencies():
    root = ET.parse(ROOT / "package.xml").getroot()
    assert root.get("format") == "3"
    assert root.findtext("name") == "mixadv_ros"
    assert root.find("export/build_type").text == "ament_python"
    depends = {e.text for e in root.findall("exec_depend")}
    for dep in ("rclpy", "sensor_msgs", "geometry_msgs", "std_msgs", "std_srvs", "python3-numpy"):
        assert dep in depends


def test_setup_cfg_installs_executables_where_ros2_run_looks():
    cfg = configparser.ConfigParser()
    cfg.read(ROOT / "setup.cfg")
    assert cfg["install"]["install_scripts"] == "$base/lib/mixadv_ros"
    assert cfg["develop"]["script_dir"] == "$base/lib/mixadv_ros"
    assert (ROOT / "resource" / "mixadv_ros").is_file()


def test_wheel_carries_models_and_share_files(tmp_path):
    subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q",
         "-w", str(tmp_path), str(ROOT)],
        check=True, capture_output=True,
    )
    (wheel,) = tmp_path.glob("mixadv_ros-*.whl")
    names = zipfile.ZipFile(wheel).namelist()
    assert "mixadv_ros/cell/models/scene.xml" in names
    for obj in ("bottle", "t_shape", "bar", "half_nut", "round_nut"):
        assert f"mixadv_ros/cell/models/objects/{obj}.xml" in names
    data = [n for n in names if ".data/data/share/" in n]
    assert any(n.endswith("share/ament_index/resource_index/packages/mixadv_ros") for n in data)
    assert any(n.endswith("share/mixadv_ros/package.xml") for n in data)
