"""Where the package's share files (config/, msg_docs/) are at run time.

Installed by colcon or pip, they live in ``<prefix>/share/mixadv_ros``; in a source
checkout they sit at the top of the repository. MJCF models are package data inside
``mixadv_ros/cell/models`` and are found with ``importlib.resources`` instead.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

PACKAGE = "mixadv_ros"


def share_dir() -> Path:
    """The package's share directory: the ament index if ROS knows the package, else
    the Python prefix it was installed into, else the source tree.

    Raises
    ------
    FileNotFoundError
        If none of these holds a ``config`` folder.
    """
    candidates = []
    if os.environ.get("AMENT_PREFIX_PATH"):
        try:
            from ament_index_python.packages import get_package_share_directory

            candidates.append(Path(get_package_share_directory(PACKAGE)))
        except (ImportError, LookupError, ValueError):
            pass
    candidates.append(Path(sys.prefix) / "share" / PACKAGE)
    candidates.append(Path(__file__).resolve().parents[1])
    for candidate in candidates:
        if (candidate / "config").is_dir():
            return candidate
    raise FileNotFoundError(
        f"no share directory with config/ for {PACKAGE}; looked in "
        + ", ".join(str(c) for c in candidates)
    )


def config_path(name: str) -> Path:
    """A file in the package's ``config/`` folder, e.g. ``config_path("cell.yaml")``."""
    path = share_dir() / "config" / name
    if not path.is_file():
        raise FileNotFoundError(f"no config file {name!r} in {path.parent}")
    return path
