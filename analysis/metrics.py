"""Per-episode metrics of §14 (Fig. 13-22) and the ecosystem's outcomes.

The thesis plots "normalized average reward", "normalized total Q" and "the RMS between
the average value of Q(s, a) at the end of an episode and each individual value of
Q(s, a)" without defining the normalisations.  They are defined here (docs/experiments.md
repeats the definitions):

*Step.*  One decision of one agent: the rows of an ethogram that share ``(agent, t)``.
Only the chosen row carries a reward, so the step's reward is the sum of ``r`` over its
rows, whatever rule marked ``d``.

*Normalised average reward* of episode e (Fig. 13-18)::

    reward_mean = (1 / n_steps) * sum over steps of r          # average reward per decision
    reward_norm = (reward_mean - r_lo) / (r_hi - r_lo)          # into [0, 1]

with ``[r_lo, r_hi]`` the range of the testbed's reward function: [0, 1] for both Table 6
(the ecosystem) and Eq. 21 (the tracker); pass ``reward_range`` for another reward
function (e.g. the tracker's optional penalty for losing the target).  1 means every
decision earned the best reward there is.

*Normalised total Q* of episode e (Fig. 19-20).  ``Q_e(agent, s, a)`` is the last value of
``q`` recorded for the pair in episode e (the estimate in force when the episode ended;
rejected rows carry ``q`` too, so every action of A(s) of a visited state counts).  Then::

    q_total = sum over pairs of Q_e                             # "total Q"
    q_norm  = q_total / (n_pairs * (r_hi - r_lo))               # mean Q per pair, reward units

Dividing by the number of pairs makes runs with different numbers of swarms and visited
states comparable; dividing by the reward scale puts Q in units of the best reward.

*RMS of Q* of episode e (Fig. 21-22)::

    q_rms = sqrt(mean over pairs of (Q_e - mean Q_e)^2) / (r_hi - r_lo)

Methods without a state-action value (q is NaN: IRC, RCRC, AC, ACRC) get NaN for both.

Example::

    >>> df = analysis.load("runs/sweeps/thesis-mc")
    >>> m = analysis.episode_metrics(df)
    >>> m.groupby(["method", "episode"]).reward_norm.mean().unstack(0).plot()
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import pandas as pd

__all__ = [
    "DANGER_STATES",
    "INSPECT_ACTION",
    "METRICS",
    "episode_metrics",
    "run_outcomes",
]

#: Table 4: the states whose description says "Danger" (adversary, lightning, high winds).
#: Only the default for runs whose ethogram files do not declare their ``danger_states``
#: (written before the run recorded them): a run's own declaration, which ``ecosim run``
#: takes from Table 4 in ``ecosim.world.tables``, comes first (see :func:`episode_metrics`).
DANGER_STATES: frozenset[int] = frozenset({4, 5, 6, 7, 8, 9, 14, 15, 16})
#: Table 5: action 09 is "Inspect Tower"; it earns a reward only when effective (Table 6).
INSPECT_ACTION: int = 9
#: The metric columns of :func:`episode_metrics` with a label for figures.
METRICS: dict[str, str] = {
    "reward_norm": "normalised average reward",
    "q_norm": "normalised total Q",
    "q_rms": "RMS of Q about its mean",
    "reward_mean": "average reward per decision",
    "q_total": "total Q",
    "inspections": "towers inspected",
    "danger_fraction": "fraction of decisions in danger",
    "size_mean": "mean swarm size",
    "charge_mean": "mean swarm charge",
    "agents": "agents (swarms) deciding",
}


def _run_columns(df: pd.DataFrame) -> list[str]:
    """The run-level columns of a loaded frame (everything in front of ``episode``)."""
    cols = list(df.columns)
    if "episode" not in cols:
        raise KeyError("the frame has no 'episode' column (use analysis.load)")
    return cols[: cols.index("episode")]


def _is_inspect(a: pd.Series) -> np.ndarray:
    if pd.api.types.is_numeric_dtype(a):
        return (a.to_numpy() == INSPECT_ACTION)
    text = a.astype(str).str.lower()
    return (text.str.contains("inspect") | (text == str(INSPECT_ACTION))).to_numpy()


def _is_danger(s: pd.Series, danger_states: Sequence[Any]) -> np.ndarray:
    if pd.api.types.is_numeric_dtype(s):
        return s.isin(list(danger_states)).to_numpy()
    text = s.astype(str).str.lower()
    named = s.astype(str).isin([str(x) for x in danger_states])
    return (text.str.contains("danger") | named).to_numpy()


#: What :func:`episode_metrics` accepts as ``danger_states``.
DangerStates = Sequence[Any] | Mapping[str, Sequence[Any]] | None


def _in_danger(df: pd.DataFrame, run_code: np.ndarray, run_ids: Sequence[Any],
               danger_states: DangerStates) -> np.ndarray:
    """Rows whose state is one of their run's danger states (see :func:`episode_metrics`)."""
    if danger_states is None:
        danger_states = df.attrs.get("danger_states", {})
    if not isinstance(danger_states, Mapping):
        return _is_danger(df["s"], danger_states)
    runs: dict[frozenset, list[int]] = {}  # danger states -> the run codes declaring them
    for code, run in enumerate(run_ids):
        runs.setdefault(frozenset(danger_states.get(str(run), DANGER_STATES)), []).append(code)
    if len(runs) == 1:
        return _is_danger(df["s"], sorted(next(iter(runs)), key=str))
    out = np.zeros(len(df), bool)
    for states, codes in runs.items():
        rows = np.isin(run_code, codes)
        out[rows] = _is_danger(df["s"][rows], sorted(states, key=str))
    return out


def episode_metrics(
    df: pd.DataFrame,
    *,
    reward_range: tuple[float, float] | None = None,
    danger_states: DangerStates = None,
) -> pd.DataFrame:
    """One row per (run, episode) with the §14 metrics and the ecosystem outcomes.

    Args:
        df: rows as returned by :func:`analysis.load` (run columns, ``episode``, ethogram).
        reward_range: ``(r_lo, r_hi)`` of the reward function; default ``(0, 1)``
            (Table 6, Eq. 21).
        danger_states: states counted as "in danger": one list for every run, or a map
            from run id to its list.  Default: what each run's ethogram files declare
            (``df.attrs["danger_states"]``, filled by :func:`analysis.load`), and
            :data:`DANGER_STATES` (Table 4) for a run that declares none.

    Returns:
        Columns: the run columns, ``episode``, ``steps``, ``agents``, ``reward_mean``,
        ``reward_norm``, ``q_total``, ``q_pairs``, ``q_norm``, ``q_rms``, ``inspections``
        (steps choosing Inspect Tower that earned a reward), ``danger_steps``,
        ``danger_fraction``, and ``size_mean`` / ``charge_mean`` where the ethogram has
        ``size`` / ``charge`` columns.

    Example::

        >>> m = episode_metrics(analysis.load("runs/storm-irc-0"))
        >>> m[["episode", "reward_norm", "inspections"]].tail()
    """
    run_cols = _run_columns(df)
    keys = run_cols + ["episode"]
    if df.empty:
        return pd.DataFrame(columns=keys + ["steps", "reward_norm", "q_norm", "q_rms"])
    lo, scale = _reward_scale(reward_range)
    # Group on integer codes: far faster than on categorical/object keys.
    run_code, run_ids = (pd.factorize(df["run"]) if "run" in df
                         else (np.zeros(len(df), np.int64), [None]))
    work, steps = _steps(df, run_code, run_ids, danger_states)
    out = _episodes(steps, lo, scale)
    out = _with_q_at_end(out, df, work, run_code, scale).reset_index()
    out = _with_run_columns(out, df, run_code, run_cols)
    front = run_cols + ["episode", "steps", "agents", "reward_mean", "reward_norm",
                        "q_total", "q_pairs", "q_norm", "q_rms"]
    rest = [c for c in out.columns if c not in front]
    return out[[c for c in front if c in out] + rest].sort_values(
        [c for c in ("run", "episode") if c in out], kind="stable").reset_index(drop=True)


def _reward_scale(reward_range: tuple[float, float] | None) -> tuple[float, float]:
    """(r_lo, r_hi - r_lo) of the reward function; (0, 1) by default (Table 6, Eq. 21)."""
    if reward_range is None:
        lo, hi = 0.0, 1.0
    else:
        lo, hi = map(float, reward_range)
    if hi <= lo:
        raise ValueError(f"reward_range must have r_lo < r_hi (got {reward_range!r})")
    return lo, hi - lo


def _steps(
    df: pd.DataFrame, run_code: np.ndarray, run_ids: Sequence[Any], danger_states: DangerStates
) -> tuple[pd.DataFrame, pd.DataFrame]:
    """The rows as integer-keyed columns, and one row per decision step (summed reward)."""
    work = pd.DataFrame({
        "_run": run_code,
        "episode": df["episode"].to_numpy(),
        "agent": pd.factorize(df["agent"])[0] if "agent" in df else 0,
        "t": df["t"].to_numpy() if "t" in df else 0.0,
        "r": df["r"].to_numpy(float),
    })
    step_keys = ["_run", "episode", "agent", "t"]
    extra = {}
    # Tower inspections and danger states are the ecosystem's (Tables 4-5) only.
    eco = "kind" not in df or bool((df["kind"].astype(str) == "ecosystem").all())
    if "a" in df and eco:
        work["inspect"] = _is_inspect(df["a"]) & (work["r"].to_numpy() > 0)
        extra["inspections"] = ("inspect", "sum")
    if "s" in df and eco:
        work["danger"] = _in_danger(df, run_code, run_ids, danger_states)
        extra["danger"] = ("danger", "max")
    for c in ("size", "charge"):
        if c in df:
            work[c] = pd.to_numeric(df[c], errors="coerce").to_numpy(float)
            extra[c] = (c, "first")
    steps = work.groupby(step_keys, sort=False).agg(r=("r", "sum"), **extra).reset_index()
    return work, steps


def _episodes(steps: pd.DataFrame, lo: float, scale: float) -> pd.DataFrame:
    """One row per (run, episode): step counts, rewards, inspections, danger, size, charge."""
    ep_keys = ["_run", "episode"]
    agg: dict[str, tuple[str, str]] = {"steps": ("r", "size"), "reward_mean": ("r", "mean"),
                                      "agents": ("agent", "nunique")}
    if "inspections" in steps:
        agg["inspections"] = ("inspections", "sum")
    if "danger" in steps:
        agg["danger_steps"] = ("danger", "sum")
    for c in ("size", "charge"):
        if c in steps:
            agg[f"{c}_mean"] = (c, "mean")
    out = steps.groupby(ep_keys, sort=True).agg(**agg)
    out["reward_norm"] = (out["reward_mean"] - lo) / scale  # normalised average reward
    if "danger_steps" in out:
        out["danger_steps"] = out["danger_steps"].astype(np.int64)
        out["danger_fraction"] = out["danger_steps"] / out["steps"]
    if "inspections" in out:
        out["inspections"] = out["inspections"].astype(np.int64)
    return out


def _with_q_at_end(
    out: pd.DataFrame, df: pd.DataFrame, work: pd.DataFrame, run_code: np.ndarray, scale: float
) -> pd.DataFrame:
    """Add q_total, q_pairs, q_norm, q_rms: the last q recorded for each (agent, s, a)."""
    if "q" in df and "s" in df and "a" in df:
        qv = df["q"].to_numpy(float)
        has_q = ~np.isnan(qv)
        if has_q.any():
            qw = pd.DataFrame({
                "_run": run_code[has_q], "episode": work["episode"].to_numpy()[has_q],
                "agent": np.asarray(work["agent"])[has_q],
                "s": pd.factorize(df["s"])[0][has_q], "a": pd.factorize(df["a"])[0][has_q],
                "t": work["t"].to_numpy()[has_q], "q": qv[has_q],
            })
            qw = qw.sort_values(["_run", "episode", "t"], kind="stable")
            last = qw.groupby(["_run", "episode", "agent", "s", "a"], sort=False)["q"].last()
            g = last.groupby(level=["_run", "episode"])
            qa = pd.DataFrame({"q_total": g.sum(), "q_pairs": g.size(),
                               "q_rms": g.std(ddof=0)})  # RMS about the mean (Fig. 21-22)
            out = out.join(qa, how="left")
    for c in ("q_total", "q_rms"):
        if c not in out:
            out[c] = np.nan
    if "q_pairs" not in out:
        out["q_pairs"] = 0
    out["q_pairs"] = out["q_pairs"].fillna(0).astype(np.int64)
    out["q_norm"] = out["q_total"] / (out["q_pairs"].where(out["q_pairs"] > 0) * scale)
    out["q_rms"] = out["q_rms"] / scale
    return out


def _with_run_columns(
    out: pd.DataFrame, df: pd.DataFrame, run_code: np.ndarray, run_cols: list[str]
) -> pd.DataFrame:
    """Put the run columns back from the first row of each run; drop the run code."""
    first = df.groupby(run_code, sort=True)[run_cols].first() if run_cols else None
    if first is not None:
        first.index.name = "_run"
        out = first.reset_index().merge(out, on="_run", how="right")
        for c in ("run", "kind", "method"):
            if c in out and isinstance(df[c].dtype, pd.CategoricalDtype):
                out[c] = out[c].astype(df[c].dtype)
    return out.drop(columns="_run")


def run_outcomes(runs: pd.DataFrame) -> pd.DataFrame:
    """The outcome counts of each run's manifest (``counts``), one row per run.

    Args:
        runs: the run table of :func:`analysis.runs` (``RunSet.runs``) or
            :func:`analysis.read_runs`.

    Returns:
        The run table's id columns plus one column per count the testbed wrote
        (e.g. towers inspected, bots lost, storms), NaN where a run lacks it.

    Example::

        >>> rs = analysis.runs("runs/sweeps/thesis-rc")
        >>> analysis.run_outcomes(rs.runs).groupby("method").mean(numeric_only=True)
    """
    from pathlib import Path

    from analysis.load import read_json

    rows = []
    for _, row in runs.iterrows():
        manifest = read_json(Path(row["dir"]) / "manifest.json", "run manifest")
        counts = manifest.get("counts") or {}
        flat = {}
        for k, v in counts.items():
            if isinstance(v, dict):  # e.g. bots_lost by cause: each cause and the total
                nums = {kk: vv for kk, vv in v.items() if isinstance(vv, (int, float))}
                flat.update({f"{k}.{kk}": vv for kk, vv in nums.items()})
                flat[k] = sum(nums.values())
            elif isinstance(v, (int, float)):
                flat[k] = v
        rows.append({"run": row["run"], "method": row["method"], "seed": row["seed"], **flat})
    return pd.DataFrame(rows)
