"""The examples run as a researcher runs them (a subprocess, a small budget) and print
their learning curves."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.parametrize(
    ("script", "args", "expect"),
    [
        ("q_learning_parallel.py", ["--budget", "40", "--blocks", "3"], "Q-learning  random"),
        ("q_learning_aec.py", ["--budget", "40", "--blocks", "3"], "Q-learning  random"),
        ("tracker_learning.py", ["--budget", "150", "--blocks", "2"], "irc  random"),
    ],
)
def test_example_runs_with_a_small_budget(script: str, args: list[str], expect: str) -> None:
    """The example finishes, prints its curve beside the random baseline and a total."""
    out = subprocess.run(
        [sys.executable, str(ROOT / "examples" / script), *args],
        cwd=ROOT, capture_output=True, text=True, timeout=300,
    )
    assert out.returncode == 0, out.stderr
    lines = out.stdout.splitlines()
    assert any(expect in line for line in lines), out.stdout
    assert lines[-1].startswith("overall ") and "nan" not in lines[-1], out.stdout
    table = [line.split() for line in lines if line.strip()[:1].isdigit()]
    # one row per block, numbered from 0; the overall mean of the learner's episodes is its
    # blocks' means weighted by their sizes (numpy.array_split of the episodes)
    blocks = int(args[args.index("--blocks") + 1])
    assert [int(row[0]) for row in table] == list(range(blocks)), out.stdout
    episodes = int(re.search(r"(\d+) episodes", out.stdout).group(1))
    sizes = [len(part) for part in np.array_split(np.arange(episodes), blocks)]
    means = [float(row[1]) for row in table]
    assert float(lines[-1].split()[1]) == pytest.approx(
        np.dot(sizes, means) / episodes, abs=1e-4), out.stdout  # 4 printed decimals
