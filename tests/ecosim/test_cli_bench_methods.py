"""``ecosim bench-methods`` end to end through the real command (subprocess)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import matplotlib.image as mpimg
import pandas as pd
import pytest
from procs import read_pty

import learning
from learning.problems import SUITE

_SCRIPT = Path(sys.executable).with_name("ecosim")
ECOSIM = [str(_SCRIPT)] if _SCRIPT.exists() else [sys.executable, "-m", "ecosim"]


def _run(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    env = {**os.environ, "MPLBACKEND": "Agg"}
    return subprocess.run([*ECOSIM, *args], cwd=cwd, env=env, check=False, capture_output=True,
                          text=True, timeout=300)


@pytest.fixture(scope="module")
def quick_run(tmp_path_factory) -> tuple[subprocess.CompletedProcess, Path]:
    cwd = tmp_path_factory.mktemp("bench")
    return _run("bench-methods", "--quick", "--out", "tmp", cwd=cwd), cwd / "tmp"


@pytest.mark.slow
def test_quick_run_succeeds(quick_run) -> None:
    """The quick comparison exits 0 and says what it wrote."""
    proc, _ = quick_run
    assert proc.returncode == 0, proc.stderr
    assert "wrote tmp/summary.md, summary.csv, curves.csv and 4 PNG file(s)" in proc.stdout


@pytest.mark.slow
def test_summary_covers_every_method_and_problem(quick_run) -> None:
    """summary.csv has one row per (problem, method), every registered method included."""
    _, out = quick_run
    summary = pd.read_csv(out / "summary.csv")
    assert set(summary.problem) == set(SUITE)
    assert set(summary.method) == set(learning.method_names())
    assert len(summary) == len(SUITE) * len(learning.method_names())
    assert (summary.seeds == 2).all() and summary.optimum.notna().all()


@pytest.mark.slow
def test_curves_start_untrained_and_stay_below_the_optimum(quick_run) -> None:
    """curves.csv evaluates every run from episode 0; no greedy return exceeds the optimum."""
    _, out = quick_run
    curves = pd.read_csv(out / "curves.csv")
    summary = pd.read_csv(out / "summary.csv")
    assert (curves.groupby(["problem", "method", "seed"]).episode.min() == 0).all()
    opt = curves.merge(summary[["problem", "method", "optimum"]], on=["problem", "method"])
    assert (opt.greedy_return <= opt.optimum + 1e-9).all()


@pytest.mark.slow
def test_markdown_has_a_table_per_problem(quick_run) -> None:
    """summary.md holds one table per problem with a row for q_learning and for random."""
    _, out = quick_run
    text = (out / "summary.md").read_text()
    for p in SUITE:
        assert f"### {p}" in text
    assert text.count("| q_learning |") == len(SUITE) and text.count("| random |") == len(SUITE)


@pytest.mark.slow
def test_learning_curve_pngs_decode(quick_run) -> None:
    """Each problem's learning-curve PNG decodes to a non-empty RGBA image."""
    _, out = quick_run
    for p in SUITE:
        img = mpimg.imread(out / f"{p}.png")
        assert img.ndim == 3 and img.shape[0] > 100 and img.shape[1] > 100


def test_unknown_problem_exits_2(tmp_path: Path) -> None:
    """An unknown --problems name is a one-line error with status 2, nothing written."""
    proc = _run("bench-methods", "--problems", "maze,chess", "--out", "o", cwd=tmp_path)
    assert proc.returncode == 2
    assert proc.stderr.strip() == (
        "error: unknown problem 'chess'; known problems: bandit, maze, cliff, cards, mdp18x8")
    assert not (tmp_path / "o").exists()


def test_selected_methods_and_problems_only(tmp_path: Path) -> None:
    """--methods and --problems restrict the run; --episodes and --seeds set its size."""
    proc = _run("bench-methods", "-p", "maze", "-m", "q_learning,random", "--seeds", "1",
                "--episodes", "5", "--evals", "1", "--out", "o", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    summary = pd.read_csv(tmp_path / "o" / "summary.csv")
    assert sorted(summary.method) == ["q_learning", "random"] and list(summary.episodes) == [5, 5]


@pytest.mark.slow
def test_progress_bar_on_a_terminal(tmp_path: Path) -> None:
    """On a real pseudo-terminal the command shows a rich progress bar counting the runs."""
    import pty

    master, slave = pty.openpty()
    proc = subprocess.Popen(
        [*ECOSIM, "bench-methods", "-p", "maze", "-m", "irc,random", "--seeds", "2",
         "--episodes", "3", "--evals", "1", "--out", "o"],
        cwd=tmp_path, stdin=slave, stdout=slave, stderr=slave, env={**os.environ, "COLUMNS": "100"})
    os.close(slave)
    data = read_pty(master, proc)
    os.close(master)
    assert proc.wait(timeout=120) == 0
    text = data.decode(errors="replace")
    assert "4/4" in text and "maze" in text and "wrote o/summary.md" in text
