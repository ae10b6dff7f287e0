"""Every Table 4 state occurs: scenarios/every-state.yaml, and the run summary's occupancy."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest

import learning
from ecosim.cli.run import _state_lines
from ecosim.run import _count_states

ROOT = Path(__file__).resolve().parents[2]
SWARM_STATES = list(range(17))  # Table 4: 0-16 are swarm states, 17 a lone bot


def _episode(states: list[int]) -> learning.Ethogram:
    """An ethogram whose steps are in ``states`` (A(s) of two actions: two rows a step)."""
    ctl = learning.make("irc", seed=0)
    for k, s in enumerate(states):
        ctl.act(s, (1, 3))
        ctl.observe(s, 1, 0.1, s, t=0.2 * k)
    return ctl.end_episode()


def test_count_states_counts_steps_not_rows() -> None:
    """A step writes one row per action of A(s); it counts once, whatever d says."""
    counts: dict[int, int] = {}
    _count_states(_episode([2, 2, 12, 13]), counts)
    _count_states(_episode([12]), counts)
    assert counts == {2: 2, 12: 2, 13: 1}


def test_summary_names_the_states_never_visited() -> None:
    """The summary gives each state's share and lists the swarm states that never occur."""
    (share, (_, seen)) = _state_lines({2: 3, 12: 1})
    assert share == ("states", "2:75.0% 12:25.0% of 4 decision steps")
    assert seen.startswith("2 of 17 swarm states (0-16) occur; never: 0, 1, 3, 4,")
    assert _state_lines({}) == []
    assert _state_lines({k: 1 for k in SWARM_STATES})[1][1] == "17 of 17 swarm states (0-16) occur"


@pytest.mark.slow
def test_every_table_4_state_occurs_in_600_s(tmp_path: Path) -> None:
    """every-state.yaml at its default seed visits each of states 0-16 within 600 s."""
    proc = subprocess.run(
        [sys.executable, "-m", "ecosim", "run", str(ROOT / "scenarios" / "every-state.yaml"),
         "--duration", "600", "--out", str(tmp_path)],
        capture_output=True, text=True, timeout=600, check=False)
    assert proc.returncode == 0, proc.stderr
    (run_dir,) = list(tmp_path.iterdir())
    files = sorted((run_dir / "ethograms").glob("*.parquet"))
    df = pd.concat([pd.read_parquet(f, columns=["t", "agent", "s"]) for f in files])
    steps = df.drop_duplicates(["t", "agent"])  # one step: one agent at one time
    visited = set(steps["s"].astype(int))
    assert set(SWARM_STATES) <= visited, f"never visited: {sorted(set(SWARM_STATES) - visited)}"
    counts = json.loads((run_dir / "manifest.json").read_text())["counts"]["state_steps"]
    assert {int(k): v for k, v in counts.items()} == steps["s"].astype(int).value_counts().to_dict()
    assert "17 of 17 swarm states (0-16) occur" in proc.stdout
