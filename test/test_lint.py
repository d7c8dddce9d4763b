"""The configured linter (ruff, see ruff.toml) passes on the package and the tests."""

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_ruff_passes():
    result = subprocess.run(
        [sys.executable, "-m", "ruff", "check", "mixadv_ros", "test"],
        cwd=ROOT, capture_output=True, text=True,
    )
    assert result.returncode == 0, result.stdout + result.stderr
