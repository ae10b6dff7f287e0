"""docs/tutorial.md runs as written, and the API reference builds with pdoc, warnings as errors."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
TUTORIAL = ROOT / "docs" / "tutorial.md"


def python_blocks(text: str) -> list[str]:
    return re.findall(r"^```python\n(.*?)^```$", text, flags=re.S | re.M)


def test_top_level_names() -> None:
    """One name for each thing, found at the top of the package."""
    import ecosim
    from ecosim.run import Run
    from ecosim.world import Simulation

    assert ecosim.Simulation is Simulation and ecosim.Run is Run
    assert callable(ecosim.load_scenario) and ecosim.views.bots
    assert {"Run", "Simulation", "load_scenario", "views"} <= set(ecosim.__all__)
    with pytest.raises(AttributeError, match="no attribute 'nope'"):
        ecosim.nope  # noqa: B018


@pytest.mark.slow
def test_tutorial_runs(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Every Python block of docs/tutorial.md, in order, in one namespace."""
    blocks = python_blocks(TUTORIAL.read_text())
    assert len(blocks) >= 8
    (tmp_path / "scenarios").symlink_to(ROOT / "scenarios")
    monkeypatch.chdir(tmp_path)
    namespace: dict = {"__name__": "tutorial"}
    for i, block in enumerate(blocks):
        exec(compile(block, f"docs/tutorial.md block {i + 1}", "exec"), namespace)  # noqa: S102
    assert namespace["result"].status == "complete"
    assert len(namespace["df"]) > 0 and set(namespace["df"]["method"]) == {"irc"}
    assert namespace["summary"]["status"] == "complete" and len(namespace["tdf"]) > 0
    assert set(namespace["hazards"].columns) >= {"kind", "x", "y"}


@pytest.mark.slow
def test_api_reference_builds_without_warnings(tmp_path: Path) -> None:
    """pdoc builds the reference from the docstrings; any pdoc warning fails the build."""
    proc = subprocess.run([sys.executable, str(ROOT / "docs" / "build_api.py"), str(tmp_path)],
                          capture_output=True, text=True, timeout=600, check=False)
    assert proc.returncode == 0, proc.stderr
    ecosim_page = (tmp_path / "ecosim.html").read_text()
    for name in ("load_scenario", "Simulation", "Run", "views"):
        assert name in ecosim_page
    assert (tmp_path / "learning.html").is_file() and (tmp_path / "ecosim" / "views.html").is_file()
    assert "check_controller" in (tmp_path / "learning.html").read_text()
