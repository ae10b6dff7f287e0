"""Damaged run folders: `ecosim report` and `analysis` name the file or warn what they skip.

Issue 11, class 12: a manifest that is ``[]``, a bad ``task.json`` or ``sweep.json``, a
deleted manifest, a run whose ``ethograms/`` is gone.
"""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from analysis_fixtures import write_run

import analysis
from analysis import AnalysisError, AnalysisWarning

STEP = [(0, 0.0, 1, [1, 2], 0, None, 1.0, None)]


def _sweep(root: Path, n: int = 2) -> Path:
    for i in range(n):
        write_run(root / "runs" / f"r{i}", [STEP, STEP], seed=i)
    return root


def _report(path: Path) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "ecosim", "report", str(path)],
                          capture_output=True, text=True, timeout=120, check=False)


@pytest.mark.parametrize("text, what", [
    ("[]", r"must be a JSON object \(got list\)"),
    ('{"status": "complete",', "is not valid JSON"),
    ("", "is not valid JSON"),
])
def test_a_bad_manifest_is_named(tmp_path: Path, text: str, what: str) -> None:
    """A manifest that is not a JSON object: an AnalysisError naming the file."""
    _sweep(tmp_path)
    bad = tmp_path / "runs" / "r1" / "manifest.json"
    bad.write_text(text)
    with pytest.raises(AnalysisError, match=what) as info:
        analysis.runs(tmp_path)
    assert str(bad) in str(info.value)


def test_a_bad_task_file_is_named(tmp_path: Path) -> None:
    """A sweep task file that is not JSON: the error names it, with line and column."""
    _sweep(tmp_path)
    bad = tmp_path / "runs" / "r0" / "task.json"
    bad.write_text('{"method": irc}')
    with pytest.raises(AnalysisError, match=r"task.json:1:\d+: the sweep task file is not valid"):
        analysis.runs(tmp_path)


def test_a_deleted_manifest_is_a_warning_naming_the_folder(tmp_path: Path) -> None:
    """A run folder without its manifest is not silently dropped: a warning lists it."""
    _sweep(tmp_path, 3)
    (tmp_path / "runs" / "r2" / "manifest.json").unlink()
    with pytest.warns(AnalysisWarning, match=r"skipped 1 folder.*r2"):
        rs = analysis.runs(tmp_path)
    assert len(rs) == 2


def test_a_run_without_ethograms_is_not_complete(tmp_path: Path) -> None:
    """Episodes counted but ethograms/ gone: status 'missing ethograms' and a warning."""
    _sweep(tmp_path)
    shutil.rmtree(tmp_path / "runs" / "r0" / "ethograms")
    with pytest.warns(AnalysisWarning, match="ethograms/ is gone"):
        rs = analysis.runs(tmp_path)
    assert sorted(rs.runs["status"]) == ["complete", "missing ethograms"]


@pytest.mark.slow
@pytest.mark.parametrize("damage, message", [
    ("manifest-list", "manifest.json: the run manifest must be a JSON object (got list)"),
    ("sweep-json", "sweep.json:1:2: the sweep manifest is not valid JSON"),
    ("task-json", "task.json:1:1: the sweep task file is not valid JSON"),
])
def test_ecosim_report_names_the_bad_file_without_a_traceback(
        tmp_path: Path, damage: str, message: str) -> None:
    """The real `ecosim report` exits 2 with one line naming the damaged file."""
    _sweep(tmp_path)
    if damage == "manifest-list":
        (tmp_path / "runs" / "r1" / "manifest.json").write_text("[]")
    elif damage == "sweep-json":
        (tmp_path / "sweep.json").write_text("{oops")
    else:
        (tmp_path / "runs" / "r1" / "task.json").write_text("not json")
    proc = _report(tmp_path)
    assert proc.returncode == 2, proc.stderr
    assert message in proc.stderr and "Traceback" not in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1
