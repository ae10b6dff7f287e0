"""Sweep files: validation with file:line:col errors, and expansion into runs."""

from __future__ import annotations

from pathlib import Path

import pytest

from ecosim.cli import _tracker_kind  # noqa: F401  (registers the tracker kind, as the CLI does)
from ecosim.errors import ScenarioError
from ecosim.sweep import load_plan, plan_from_text, run_id

ROOT = Path(__file__).resolve().parents[2]

PROBLEM = """\
name: t
kind: problem
overrides: {problem: bandit, episodes: 5}
seeds: 3
grid:
  beta: [0.1, 0.5, 0.9]
  alpha: [0.1, 0.9]
methods:
  irc: {}
  rcrc: {axes: [beta]}
"""


def test_grid_maps_axes_to_each_method() -> None:
    """IRC runs beta x alpha x seeds; RCRC, with beta only, beta x seeds."""
    plan = plan_from_text(PROBLEM)
    by = {}
    for r in plan.runs:
        by.setdefault(r.method, []).append(r)
    assert len(by["irc"]) == 3 * 2 * 3 and len(by["rcrc"]) == 3 * 3
    assert all(set(r.params) == {"beta", "alpha"} for r in by["irc"])
    assert all(set(r.params) == {"beta"} for r in by["rcrc"])


def test_a_run_is_drawn_in_every_panel_it_agrees_with() -> None:
    """An RCRC run at beta 0.5 belongs to the (0.5, 0.1) and (0.5, 0.9) panels."""
    plan = plan_from_text(PROBLEM)
    rc = next(r for r in plan.runs if r.method == "rcrc" and r.params["beta"] == 0.5)
    assert rc.panels == [{"beta": 0.5, "alpha": 0.1}, {"beta": 0.5, "alpha": 0.9}]
    irc = next(r for r in plan.runs if r.method == "irc")
    assert irc.panels == [irc.cell]


def test_run_ids_and_seeds() -> None:
    """Run ids name method, cell and seed; seeds may be a count, a list or a range."""
    assert run_id("irc", {"beta": 0.1, "alpha": 0.9}, 3) == "irc-beta0.1-alpha0.9-s003"
    plan = plan_from_text(PROBLEM.replace("seeds: 3", "seeds: {start: 100, count: 2}"))
    assert sorted({r.seed for r in plan.runs}) == [100, 101]
    plan = plan_from_text(PROBLEM.replace("seeds: 3", "seeds: [4, 9]"))
    assert sorted({r.seed for r in plan.runs}) == [4, 9]


def test_explicit_runs_list() -> None:
    """``runs:`` lists cells one by one, each with all seeds unless it gives its own."""
    text = "name: t\nkind: problem\nseeds: 2\nruns:\n  - {method: irc, params: {beta: 0.3}}\n" \
           "  - {method: mc, params: {epsilon: 0.2}, seeds: [7]}\n"
    plan = plan_from_text(text)
    assert [(r.method, r.seed) for r in plan.runs] == [("irc", 0), ("irc", 1), ("mc", 7)]


@pytest.mark.parametrize(("old", "new", "expected"), [
    # a misspelt key, at its line and column, with a suggestion
    pytest.param("seeds: 3", "sedes: 3", r"sw.yaml:4:1: sedes: unknown key .*did you mean 'seeds'",
                 id="unknown-key"),
    # a method learning.make does not know, where it is named
    pytest.param("rcrc:", "rcrx:", r"sw.yaml:10:3: methods.rcrx: expected one of .*irc",
                 id="unknown-method"),
    # a method's axis must be a grid axis
    pytest.param("axes: [beta]", "axes: [gamma]",
                 r"sw.yaml:10:\d+: methods.rcrc.axes\[0\]: expected a grid axis",
                 id="axis-not-in-grid"),
    # a grid axis a method does not have (alpha for RCRC), named at the axis
    pytest.param("axes: [beta]", "axes: [beta, alpha]",
                 r"sw.yaml:7:10: grid.alpha: .*unknown parameter.*'alpha'",
                 id="parameter-the-method-lacks"),
    # a parameter value the method refuses, named with its value
    pytest.param("[0.1, 0.5, 0.9]", "[0.1, 1.5]", r"sw.yaml:\d+:\d+: .*beta.*1.5",
                 id="out-of-range-parameter"),
])
def test_a_problem_is_refused_where_it_was_written(old: str, new: str, expected: str) -> None:
    """Each problem of a sweep file is refused with the file:line:col of the key at fault."""
    with pytest.raises(ScenarioError, match=expected):
        plan_from_text(PROBLEM.replace(old, new), filename="sw.yaml")


def test_bad_override_points_at_the_override(tmp_path: Path) -> None:
    """An ecosystem override the scenario schema refuses is located in the sweep file."""
    f = tmp_path / "sw.yaml"
    f.write_text("name: t\nseeds: 1\noverrides:\n  bots: {count: -3}\nmethods: {irc: {}}\n")
    with pytest.raises(ScenarioError,
                       match=r"sw.yaml:4:\d+: overrides.bots.count: expected .*>= 0.*-3"):
        load_plan(f)


def test_missing_base_scenario_is_refused(tmp_path: Path) -> None:
    """The base scenario must exist, relative to the sweep file."""
    f = tmp_path / "sw.yaml"
    f.write_text("name: t\nscenario: nope.yaml\nmethods: {irc: {}}\n")
    with pytest.raises(ScenarioError,
                       match=r"sw.yaml:2:11: scenario: expected an existing scenario file"):
        load_plan(f)


def test_sweep_parameters_replace_the_base_scenarios(tmp_path: Path) -> None:
    """Each run's controller has exactly the sweep's method and parameters, seed and duration."""
    plan = load_plan(ROOT / "scenarios" / "sweeps" / "thesis-ac.yaml")
    cfg = plan.runs[0].config
    assert cfg["controller"]["method"] == "ac"
    assert cfg["controller"]["params"] == {"beta": 0.1, "gamma": 0.1}
    assert cfg["seed"] == plan.runs[0].seed and cfg["duration"] == 600


@pytest.mark.parametrize("name,runs", [  # + 2: the random and q_learning arms, one cell each
    ("thesis-rc", (6 + 3 + 2) * 10), ("thesis-ac", (12 + 2) * 10), ("thesis-mc", (3 + 2) * 10),
    ("thesis-vision-rc", (6 + 3 + 2) * 10), ("thesis-vision-ac", (12 + 2) * 10),
    ("thesis-vision-mc", (3 + 2) * 10),
])
def test_shipped_sweeps_load(name: str, runs: int) -> None:
    """Every shipped thesis sweep validates, has 10 seeds per cell and the two baselines."""
    plan = load_plan(ROOT / "scenarios" / "sweeps" / f"{name}.yaml")
    assert len(plan.runs) == runs
    assert len(plan.sweep.seed_list()) >= 10
    assert {"random", "q_learning"} <= {r.method for r in plan.runs}


def test_cli_refuses_a_bad_sweep_file_without_running(tmp_path: Path) -> None:
    """`ecosim sweep` on a bad file prints each problem with its position and exits 2."""
    import subprocess
    import sys

    f = tmp_path / "sw.yaml"
    f.write_text("name: t\nkind: problem\nseeds: 0\nmethods: {irc: {}}\n")
    res = subprocess.run([sys.executable, "-m", "ecosim", "sweep", str(f),
                          "--out", str(tmp_path / "o")],
                         capture_output=True, text=True, check=False, timeout=60)
    assert res.returncode == 2
    assert f"{f}:3:8: seeds: a seed count must be at least 1 (got 0)" in res.stderr
    assert "nothing was run" in res.stderr and "Traceback" not in res.stderr
    assert not (tmp_path / "o").exists()
