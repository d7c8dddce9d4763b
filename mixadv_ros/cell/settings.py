"""Read the cell's constants from YAML (``config/cell.yaml`` by default)."""

from __future__ import annotations

from pathlib import Path

import yaml

from mixadv_ros.cell.cell import CellConfig
from mixadv_ros.cell.forces import ForceRange


def load_cell_settings(path: Path | None = None) -> tuple[CellConfig, ForceRange]:
    """Parse ``cell:`` and ``forces:`` sections of a YAML file (default: the installed
    ``config/cell.yaml``).

    Raises
    ------
    ValueError
        If the file is not a YAML mapping or holds unknown keys or bad values.
    """
    if path is None:
        from mixadv_ros.paths import config_path

        path = config_path("cell.yaml")
    try:
        document = yaml.safe_load(Path(path).read_text()) or {}
    except yaml.YAMLError as exc:
        raise ValueError(f"{path}: not valid YAML: {exc}") from exc
    if not isinstance(document, dict):
        raise ValueError(f"{path}: expected a mapping with 'cell' and 'forces' sections")
    unknown = sorted(set(document) - {"cell", "forces"})
    if unknown:
        raise ValueError(f"{path}: unknown sections {unknown}")
    forces = document.get("forces") or {}
    try:
        return CellConfig.from_dict(document.get("cell") or {}), ForceRange(**forces)
    except TypeError as exc:
        raise ValueError(f"{path}: bad 'forces' section: {exc}") from exc
