"""Read the cell's constants from YAML (``config/cell.yaml`` by default)."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import yaml

from mixadv_ros.cell.forces import ForceRange

if TYPE_CHECKING:
    from mixadv_ros.cell.cell import CellConfig


def _read_sections(path: Path | None) -> tuple[Path, dict]:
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
    return Path(path), document


def _force_range(path: Path, document: dict) -> ForceRange:
    try:
        return ForceRange(**(document.get("forces") or {}))
    except TypeError as exc:
        raise ValueError(f"{path}: bad 'forces' section: {exc}") from exc


def load_force_settings(path: Path | None = None) -> ForceRange:
    """Only the ``forces:`` section (what the perturber needs; it does not load MuJoCo).

    Raises
    ------
    ValueError
        As :func:`load_cell_settings`, for the forces section.
    """
    return _force_range(*_read_sections(path))


def load_cell_settings(path: Path | None = None) -> tuple[CellConfig, ForceRange]:
    """Parse ``cell:`` and ``forces:`` sections of a YAML file (default: the installed
    ``config/cell.yaml``).

    Raises
    ------
    ValueError
        If the file is not a YAML mapping or holds unknown keys or bad values.
    """
    from mixadv_ros.cell.cell import CellConfig  # MuJoCo: only for the cell's own settings

    path, document = _read_sections(path)
    forces = _force_range(path, document)
    return CellConfig.from_dict(document.get("cell") or {}), forces
