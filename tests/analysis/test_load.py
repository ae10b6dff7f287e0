"""analysis.load: runs, sweeps and directories of runs into one DataFrame."""

from __future__ import annotations

from pathlib import Path

import pyarrow.dataset as ds
import pytest
from analysis_fixtures import write_run

import analysis


def _steps(n: int, r: float = 1.0, agent: int = 0):
    return [(agent, 0.2 * k, 1, [1, 2], 0, None, r, None) for k in range(n)]


@pytest.fixture()
def tree(tmp_path: Path) -> Path:
    write_run(tmp_path / "a" / "irc-0", [_steps(2), _steps(3)], method="irc",
              params={"beta": 0.1, "alpha": 0.9}, seed=0)
    write_run(tmp_path / "a" / "irc-1", [_steps(2), _steps(3)], method="irc",
              params={"beta": 0.5, "alpha": 0.9}, seed=1)
    write_run(tmp_path / "b" / "rcrc-0", [_steps(1), _steps(1), _steps(4)], method="rcrc",
              params={"beta": 0.1}, seed=0)
    return tmp_path


def test_load_one_run_has_run_columns_in_front(tree: Path) -> None:
    """One run loads with run, kind, method, seed, parameter and episode columns first."""
    df = analysis.load(tree / "a" / "irc-0")
    assert list(df.columns[:7]) == ["run", "kind", "method", "seed", "beta", "alpha", "episode"]
    assert len(df) == (2 + 3) * 2  # one row per action of A(s)
    assert set(df["run"]) == {"irc-0"} and set(df["episode"]) == {0, 1}


def test_load_directory_of_runs_stacks_every_run(tree: Path) -> None:
    """A directory of runs gives every run's rows; a missing parameter is NaN."""
    df = analysis.load(tree)
    assert sorted(df["run"].unique()) == ["a/irc-0", "a/irc-1", "b/rcrc-0"]
    assert df.loc[df["method"] == "rcrc", "alpha"].isna().all()


def test_filters_by_method_and_parameters(tree: Path) -> None:
    """Method and parameter filters keep only the matching runs (floats within tolerance)."""
    assert set(analysis.load(tree, method="rcrc")["run"]) == {"b/rcrc-0"}
    assert set(analysis.load(tree, beta=0.1)["run"]) == {"a/irc-0", "b/rcrc-0"}
    assert set(analysis.load(tree, beta=[0.5], alpha=0.9)["run"]) == {"a/irc-1"}
    assert analysis.load(tree, gamma=1.0).empty


def test_episode_filter_never_opens_other_files(tree: Path) -> None:
    """Files outside the episode range are not read: a corrupt one there does no harm."""
    (tree / "b" / "rcrc-0" / "ethograms" / "episode-000002.parquet").write_bytes(b"garbage")
    df = analysis.load(tree / "b" / "rcrc-0", episodes=(0, 2))
    assert sorted(df["episode"].unique()) == [0, 1]
    with pytest.raises(analysis.AnalysisError,
                       match=r"episode-000002.parquet: not a readable Parquet file"):
        analysis.load(tree / "b" / "rcrc-0")


def test_runset_is_lazy_and_pushes_row_filters_down(tree: Path) -> None:
    """A RunSet narrows by run and episode, and a pyarrow filter selects rows in the scan."""
    rs = analysis.runs(tree).where(method="irc").episodes(1)
    assert len(rs) == 2
    df = rs.filter(ds.field("d") == 1).to_pandas(columns=["d", "r"])
    assert len(df) == 3 + 3 and (df["d"] == 1).all()
    assert list(df.columns) == ["run", "kind", "method", "seed", "beta", "alpha", "episode",
                                "r", "d"]


def test_episode_comes_from_the_file_and_agent_counter_is_kept(tmp_path: Path) -> None:
    """``episode`` is the run's (file) number; a controller's own counter stays as agent_episode."""
    run = write_run(tmp_path / "r", [_steps(1, agent=0), _steps(1, agent=1)])
    df = analysis.load(run)
    assert df.groupby("agent")["episode"].first().to_dict() == {0: 0, 1: 1}
    assert df.groupby("agent")["agent_episode"].first().to_dict() == {0: 0, 1: 0}


def test_missing_path_is_a_clear_error(tmp_path: Path) -> None:
    """A path that does not exist, or holds no run, names itself and what was expected."""
    with pytest.raises(analysis.AnalysisError, match="no such file or directory"):
        analysis.load(tmp_path / "nope")
    with pytest.raises(analysis.AnalysisError, match="no run directory found"):
        analysis.load(tmp_path)
