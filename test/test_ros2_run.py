"""``ros2 run mixadv_ros learner`` as far as this machine allows (it has no ros2cli or
colcon): install the package as colcon's ament_python build does, resolve the
executable as ros2cli does, and run it with ``--help``."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest
from ament_index_python.packages import get_package_prefix, get_package_share_directory

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = "mixadv_ros"
SITE = f"lib/python{sys.version_info.major}.{sys.version_info.minor}/site-packages"


def colcon_install(prefix: Path, build: Path) -> None:
    """What colcon-core's python build task runs for an ament_python package
    (``setup.py ... install --prefix``); setup.cfg's ``install_scripts`` puts the
    console scripts in ``$base/lib/mixadv_ros``."""
    build.mkdir(parents=True)
    subprocess.run(
        [sys.executable, "setup.py", "egg_info", "--egg-base", str(build),
         "build", "--build-base", str(build / "build"),
         "install", "--prefix", str(prefix), "--record", str(build / "install.log"),
         "--single-version-externally-managed"],
        cwd=ROOT, check=True, capture_output=True, timeout=120)


def ros2_run_path(package: str, executable: str) -> Path:
    """``ros2run.api.get_executable_path``: the package's prefix from the ament index
    (``share/ament_index/resource_index/packages/<package>`` under a prefix of
    ``AMENT_PREFIX_PATH``), then the one executable file of that name under
    ``<prefix>/lib/<package>``."""
    base = Path(get_package_prefix(package)) / "lib" / package
    found = []
    for dirpath, dirnames, filenames in os.walk(base):
        dirnames[:] = sorted(d for d in dirnames if not d.startswith("."))
        found += [Path(dirpath) / f for f in sorted(filenames)
                  if f == executable and os.access(Path(dirpath) / f, os.X_OK)]
    if len(found) != 1:
        raise LookupError(f"{len(found)} executables {executable!r} in {base}")
    return found[0]


def sourced_env(prefix: Path) -> dict[str, str]:
    """The environment after sourcing the install space's setup script: the prefix on
    AMENT_PREFIX_PATH and its site-packages on PYTHONPATH (nothing of the source tree)."""
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    env["AMENT_PREFIX_PATH"] = str(prefix)
    env["PYTHONPATH"] = str(prefix / SITE)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    return env


@pytest.fixture(scope="module")
def install_space(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("colcon")
    colcon_install(root / "install" / PACKAGE, root / "build" / PACKAGE)
    return root / "install" / PACKAGE


def test_ros2_run_learner_help_from_an_installed_package(install_space, tmp_path,
                                                         monkeypatch):
    monkeypatch.setenv("AMENT_PREFIX_PATH", str(install_space))
    assert Path(get_package_prefix(PACKAGE)) == install_space
    share = Path(get_package_share_directory(PACKAGE))
    assert (share / "package.xml").is_file() and (share / "config" / "learner.yaml").is_file()
    learner = ros2_run_path(PACKAGE, "learner")
    assert learner == install_space / "lib" / PACKAGE / "learner"
    env = sourced_env(install_space)
    done = subprocess.run([str(learner), "--help"], cwd=tmp_path, env=env,
                          capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stderr[-2000:]
    assert "Traceback" not in done.stderr
    assert done.stdout.startswith("usage: learner")
    for parameter in ("cells", "episodes_per_iteration", "checkpoint", "initial_weights"):
        assert f"\n  {parameter} (" in done.stdout, parameter
    # The executable ran the installed copy, not the source tree.
    where = subprocess.run([sys.executable, "-c", "import mixadv_ros; print(mixadv_ros.__file__)"],
                           cwd=tmp_path, env=env, capture_output=True, text=True, timeout=60)
    assert Path(where.stdout.strip()).is_relative_to(install_space), where.stdout


def test_an_installed_package_reads_its_calibration_from_the_share(install_space, tmp_path):
    """``make run``'s tests use the calibrated force scale of config/experiment.yaml; an
    install has no source tree, so the installed share's copy is the one read."""
    code = ("from mixadv_ros.experiment.protocol import installed_calibration_file as f; "
            "from mixadv_ros.tools.bringup import BringupConfig as B; "
            "print(f()); print(B(object='t_shape').test_scale)")
    done = subprocess.run([sys.executable, "-c", code], cwd=tmp_path,
                          env=sourced_env(install_space), capture_output=True, text=True,
                          timeout=120)
    assert done.returncode == 0, done.stderr[-2000:]
    path, scale = done.stdout.split()
    assert Path(path) == install_space / "share" / PACKAGE / "config" / "experiment.yaml"
    import yaml

    calibrated = yaml.safe_load((ROOT / "config" / "experiment.yaml").read_text())
    assert float(scale) == calibrated["test_force_scale"]["t_shape"]


def test_every_console_script_is_where_ros2_run_looks(install_space, monkeypatch):
    import ast

    monkeypatch.setenv("AMENT_PREFIX_PATH", str(install_space))
    tree = ast.parse((ROOT / "setup.py").read_text())
    scripts = next(ast.literal_eval(k.value)["console_scripts"] for k in ast.walk(tree)
                   if isinstance(k, ast.keyword) and k.arg == "entry_points")
    names = [s.split("=")[0].strip() for s in scripts]
    assert {"learner", "recorder", "reindex", "sim_bridge", "grasp_planner",
            "perturber"} <= set(names)
    for name in names:
        assert ros2_run_path(PACKAGE, name).parent == install_space / "lib" / PACKAGE
    with pytest.raises(LookupError):
        ros2_run_path(PACKAGE, "no_such_node")
