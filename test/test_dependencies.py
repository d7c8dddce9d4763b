"""The declared dependencies are the used ones: every third-party module imported under
mixadv_ros/ is pinned in requirements/base.txt, named in setup.py's install_requires and
in package.xml (ROS packages: package.xml alone), and nothing is declared that no code
imports. Test code's imports are in some requirements file."""

from __future__ import annotations

import ast
import functools
import importlib.metadata
import re
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = "mixadv_ros"
#: rosdep keys whose name is not python3-<distribution>.
ROSDEP_NAMES = {"opencv-python-headless": "opencv", "pyyaml": "yaml"}


def normalise(name: str) -> str:
    """A distribution name as PEP 503 compares them."""
    return re.sub(r"[-_.]+", "-", name).lower()


def imported_modules(root: Path) -> dict[str, set[str]]:
    """Top-level names of the absolute imports in every ``.py`` file under ``root``
    (also those inside functions), with the files that import each."""
    found: dict[str, set[str]] = {}
    for path in sorted(root.rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.Import):
                names = [alias.name for alias in node.names]
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                names = [node.module]
            else:
                continue
            for name in names:
                found.setdefault(name.split(".")[0], set()).add(
                    str(path.relative_to(root.parent)))
    return found


def third_party(modules: dict[str, set[str]], local: set[str]) -> dict[str, set[str]]:
    return {m: files for m, files in modules.items()
            if m not in sys.stdlib_module_names and m != PACKAGE and m not in local}


@functools.cache
def _module_distributions() -> dict[str, list[str]]:
    return importlib.metadata.packages_distributions()


def distributions(module: str) -> set[str]:
    """The installed distributions that provide ``module`` (cv2 -> opencv-python-headless,
    yaml -> PyYAML, rclpy -> ros-rclpy ...), normalised."""
    return {normalise(d) for d in _module_distributions().get(module, [])}


def is_ros(module: str) -> bool:
    """ROS 2 packages come as ros-* wheels (or from the system's ROS)."""
    return any(d.startswith("ros-") for d in distributions(module))


def requirement_names(path: Path) -> set[str]:
    """The distributions a requirements file pins (and those of the files it includes)."""
    names = set()
    for raw in path.read_text().splitlines():
        line = raw.split("#", 1)[0].strip()
        if not line:
            continue
        if line.startswith("-r "):
            names |= requirement_names(path.parent / line[3:].strip())
            continue
        names.add(normalise(re.split(r"[\[=<>!~; ]", line, maxsplit=1)[0]))
    return names


def install_requires() -> set[str]:
    tree = ast.parse((ROOT / "setup.py").read_text())
    for node in ast.walk(tree):
        if isinstance(node, ast.keyword) and node.arg == "install_requires":
            return {normalise(re.split(r"[\[=<>!~; ]", ast.literal_eval(e), maxsplit=1)[0])
                    for e in node.value.elts}
    raise AssertionError("setup.py has no install_requires")


def package_xml_depends() -> set[str]:
    root = ET.parse(ROOT / "package.xml").getroot()
    return {e.text.strip() for tag in ("depend", "exec_depend") for e in root.findall(tag)}


def rosdep_keys(distribution: str) -> set[str]:
    name = ROSDEP_NAMES.get(distribution, distribution)
    return {f"python3-{name}", f"python3-{name}-pip"}


def test_every_imported_package_is_declared_and_every_declared_one_imported():
    used = third_party(imported_modules(ROOT / PACKAGE), set())
    pinned = requirement_names(ROOT / "requirements" / "base.txt")
    required = install_requires()
    depends = package_xml_depends()
    problems = []
    used_distributions = set()
    for module, files in sorted(used.items()):
        where = ", ".join(sorted(files)[:3])
        provided = distributions(module)
        if not provided:
            problems.append(f"{module} (imported in {where}) is not installed by any "
                            f"declared requirement")
        elif is_ros(module):
            if module not in depends:
                problems.append(f"ROS package {module} (imported in {where}) is not an "
                                f"exec_depend of package.xml")
        else:
            declared = provided & pinned
            if not declared:
                problems.append(f"{module} (imported in {where}; distribution "
                                f"{sorted(provided)}) is not pinned in requirements/base.txt")
            for dist in declared:
                used_distributions.add(dist)
                if dist not in required:
                    problems.append(f"{dist} is missing from setup.py install_requires")
                if not rosdep_keys(dist) & depends:
                    problems.append(f"{dist} has no exec_depend in package.xml "
                                    f"(one of {sorted(rosdep_keys(dist))})")
    for dist in sorted(pinned - used_distributions):
        problems.append(f"requirements/base.txt pins {dist}, which nothing under "
                        f"{PACKAGE}/ imports")
    for dist in sorted(required - pinned):
        problems.append(f"setup.py install_requires names {dist}, which "
                        f"requirements/base.txt does not pin")
    assert not problems, "\n".join(problems)


def test_ros_wheels_stay_out_of_install_requires():
    assert not {d for d in install_requires() if d.startswith("ros-") or d == "rclpy"}


def test_test_code_imports_are_in_a_requirements_file():
    local = {p.stem for p in (ROOT / "test").glob("*.py")}
    used = third_party(imported_modules(ROOT / "test"), local)
    declared = set()
    for path in (ROOT / "requirements").glob("*.txt"):
        declared |= requirement_names(path)
    depends = package_xml_depends()
    missing = [module for module in sorted(used)
               if not (is_ros(module) and module in depends)
               and not distributions(module) & declared]
    assert not missing, f"test code imports undeclared {missing}"


def test_the_check_finds_an_undeclared_import(tmp_path):
    """The checker itself: imports at the top and inside functions, mapped to their
    distributions."""
    (tmp_path / "m.py").write_text("import cv2\nfrom yaml import safe_load\nimport os\n"
                                   "def f():\n    import rclpy.node\n")
    modules = imported_modules(tmp_path)
    assert set(third_party(modules, set())) == {"cv2", "yaml", "rclpy"}
    assert distributions("cv2") == {"opencv-python-headless"}
    assert distributions("yaml") == {"pyyaml"}
    assert is_ros("rclpy") and not is_ros("numpy")
    assert "pyyaml" in requirement_names(ROOT / "requirements" / "standalone.txt")

