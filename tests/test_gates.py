"""The CI gates: ruff (rules in pyproject.toml) on the tree and mypy on the files that
pyproject.toml's [tool.mypy] lists (learning/, analysis/, vision/, ecosim/)."""

from __future__ import annotations

import importlib.util
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _gate(tool: str, *args: str) -> subprocess.CompletedProcess[str]:
    if importlib.util.find_spec(tool) is None:
        pytest.skip(f"{tool} is not installed "
                    "(it is in the [test] extra: pip install -e '.[test]')")
    return subprocess.run([sys.executable, "-m", tool, *args], cwd=ROOT,
                          capture_output=True, text=True, timeout=600)


def test_ruff_check_passes():
    """`ruff check .` finds nothing under the rules pyproject.toml selects."""
    done = _gate("ruff", "check", "--no-cache", ".")
    assert done.returncode == 0, done.stdout + done.stderr


def test_mypy_passes():
    """`mypy` (the command of CONTRIBUTING.md and .pre-commit-config.yaml) finds no type
    error in the files that pyproject.toml's [tool.mypy] lists: learning/, analysis/,
    vision/ and ecosim/."""
    done = _gate("mypy")
    assert done.returncode == 0, done.stdout + done.stderr
