"""Per-episode metrics on hand-built ethograms with known answers."""

from __future__ import annotations

import math
from pathlib import Path

import pytest
from analysis_fixtures import write_run

import analysis

ROOT = Path(__file__).resolve().parents[2]

# agent, t, s, A(s), chosen, q per action, reward, extra
EPISODE = [
    (0, 0.0, 4, [9, 1], 0, [0.2, 0.4], 1.0, {"size": 3, "charge": 0.5}),   # danger, inspects
    (0, 0.2, 10, [9, 1], 1, [0.6, 0.8], 0.0, {"size": 3, "charge": 0.7}),
    (0, 0.4, 4, [9, 1], 0, [1.0, 0.4], 0.5, {"size": 3, "charge": 0.3}),   # danger, inspects
    (1, 0.0, 17, [1, 2, 3], 2, None, 0.5, {"size": 2, "charge": 0.4}),     # no q (NaN)
]
Q_END = [1.0, 0.4, 0.6, 0.8]  # last q of (4,9), (4,1), (10,9), (10,1) for agent 0


@pytest.fixture()
def run(tmp_path: Path) -> Path:
    return write_run(tmp_path / "run", [EPISODE, EPISODE[:1]], method="toe", kind="ecosystem")


def test_reward_is_averaged_over_decision_steps(run: Path) -> None:
    """reward_mean is the mean reward per decision step, whatever the rows per step."""
    m = analysis.episode_metrics(analysis.load(run))
    row = m[m.episode == 0].iloc[0]
    assert row.steps == 4 and row.agents == 2
    assert row.reward_mean == pytest.approx((1.0 + 0.0 + 0.5 + 0.5) / 4)
    assert row.reward_norm == pytest.approx(0.5)
    assert m[m.episode == 1].iloc[0].reward_norm == pytest.approx(1.0)


def test_total_q_uses_the_last_value_of_each_pair(run: Path) -> None:
    """q_total sums the last q of each (agent, s, a); q_norm is its mean; q_rms its RMS."""
    row = analysis.episode_metrics(analysis.load(run)).iloc[0]
    mean = sum(Q_END) / 4
    assert row.q_pairs == 4
    assert row.q_total == pytest.approx(sum(Q_END))
    assert row.q_norm == pytest.approx(mean)
    assert row.q_rms == pytest.approx(math.sqrt(sum((q - mean) ** 2 for q in Q_END) / 4))


def test_reward_range_normalises_reward_and_q(run: Path) -> None:
    """With reward range [-1, 1] the reward maps to (r + 1) / 2 and Q is divided by 2."""
    row = analysis.episode_metrics(analysis.load(run), reward_range=(-1.0, 1.0)).iloc[0]
    assert row.reward_norm == pytest.approx((0.5 + 1.0) / 2)
    assert row.q_norm == pytest.approx(sum(Q_END) / 4 / 2)
    assert row.q_rms == pytest.approx(math.sqrt(0.05) / 2)


def test_ecosystem_outcomes(run: Path) -> None:
    """Inspections that earned a reward, danger states, swarm size and charge per episode."""
    row = analysis.episode_metrics(analysis.load(run)).iloc[0]
    assert row.inspections == 2
    assert row.danger_steps == 2 and row.danger_fraction == pytest.approx(0.5)
    assert row.size_mean == pytest.approx((3 + 3 + 3 + 2) / 4)
    assert row.charge_mean == pytest.approx((0.5 + 0.7 + 0.3 + 0.4) / 4)


def test_danger_states_are_read_from_each_runs_files(tmp_path: Path) -> None:
    """A run whose files declare other danger states gets other danger counts; a run whose
    files declare none (written before the key) gets Table 4's."""
    write_run(tmp_path / "old", [EPISODE])  # states 4, 10, 4, 17: two in Table 4's danger
    write_run(tmp_path / "declared", [EPISODE], danger_states=[10])
    df = analysis.load(tmp_path)
    assert df.attrs["danger_states"] == {"declared": [10]}
    m = analysis.episode_metrics(df).set_index("run")
    assert m.loc["old", "danger_steps"] == 2 and m.loc["old", "danger_fraction"] == 0.5
    assert m.loc["declared", "danger_steps"] == 1
    assert m.loc["declared", "danger_fraction"] == 0.25
    # one run on its own, a filtered frame, and a caller's own list over every run
    one = analysis.episode_metrics(analysis.load(tmp_path / "declared")).iloc[0]
    assert one.danger_steps == 1
    assert analysis.episode_metrics(df[df.run == "declared"]).iloc[0].danger_steps == 1
    both = analysis.episode_metrics(df, danger_states=[17]).set_index("run")
    assert both["danger_steps"].to_dict() == {"declared": 1, "old": 1}
    by_run = analysis.episode_metrics(df, danger_states={"old": [10, 17]}).set_index("run")
    assert by_run["danger_steps"].to_dict() == {"declared": 2, "old": 2}


def test_a_real_run_declares_table_4(tmp_path: Path) -> None:
    """`ecosim run` writes Table 4's danger states into every ethogram file; analysis reads
    them and counts the steps in those states."""
    from ecosim.run import Run
    from ecosim.scenario import load, override
    from ecosim.world.tables import DANGER_STATES

    sc = override(load(ROOT / "scenarios" / "storm.yaml"), duration=8.0)
    result = Run(sc, out=tmp_path, writer="inline").execute()
    df = analysis.load(result.run_dir)
    assert df.attrs["danger_states"] == {result.run_dir.name: sorted(DANGER_STATES)}
    steps = df.groupby(["episode", "agent", "t"], observed=True)["s"].first().reset_index()
    want = steps.assign(danger=steps["s"].isin(DANGER_STATES)).groupby("episode")["danger"].sum()
    m = analysis.episode_metrics(df).set_index("episode")
    assert m["danger_steps"].to_dict() == want.to_dict()


def test_decision_rule_does_not_change_the_reward(tmp_path: Path) -> None:
    """Marking d by reward (d = 1 when r >= r_ref) leaves the per-step reward unchanged."""
    a = write_run(tmp_path / "a", [EPISODE])
    b = write_run(tmp_path / "b", [EPISODE], decide_by_reward=True)
    ma, mb = (analysis.episode_metrics(analysis.load(p)).iloc[0] for p in (a, b))
    assert analysis.load(a)["d"].sum() != analysis.load(b)["d"].sum()
    assert ma.reward_mean == pytest.approx(mb.reward_mean)


def test_methods_without_q_get_nan(tmp_path: Path) -> None:
    """Without a state-action value (IRC, AC ...) the Q metrics are NaN, not zero."""
    run = write_run(tmp_path / "r", [[(0, 0.0, 1, [1, 2], 0, None, 1.0, None)]])
    row = analysis.episode_metrics(analysis.load(run)).iloc[0]
    assert row.q_pairs == 0 and math.isnan(row.q_norm) and math.isnan(row.q_rms)


def test_run_outcomes_flatten_manifest_counts(run: Path) -> None:
    """run_outcomes gives each run's manifest counts as columns."""
    out = analysis.run_outcomes(analysis.runs(run).runs)
    assert out.loc[0, "towers_inspected"] == 3 and out.loc[0, "episodes"] == 2


def test_bad_reward_range_is_refused(run: Path) -> None:
    """A reward range with r_lo >= r_hi is refused with its value."""
    with pytest.raises(ValueError, match=r"r_lo < r_hi \(got \(1.0, 1.0\)\)"):
        analysis.episode_metrics(analysis.load(run), reward_range=(1.0, 1.0))
