"""Rough-set views of saved ethograms, through :mod:`learning.roughsets` (§2-3, §11.1).

An ethogram is a decision table: rows are behaviours, the condition attributes B are
ethogram columns (default ``s, pc, a, p, r`` as the methods use them), and the accepted
behaviours are D = {x : d(x) = 1}.  Float columns are discretised as in §11.1 (intervals
one standard deviation wide) before blocks are formed, exactly as the methods do at each
episode end, so the numbers here are the ones the learners saw.

Each agent's episode is its own decision table (a swarm's controller computes coverage on
its own ethogram), so per-episode values are computed per (run, episode, agent) and
averaged over agents.

Example::

    >>> df = analysis.load("runs/sweeps/thesis-rc", method="rcrc", beta=0.5)
    >>> one = df[(df.run == df.run.iloc[0]) & (df.episode == 10) & (df.agent == df.agent.iloc[0])]
    >>> approximations(one)                  # per action: |X|, |B_*X|, |B^*X|, accuracy
    >>> episode_coverage(df).groupby("episode").overall.mean()   # Eq. 26 per episode
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pandas as pd

from learning import roughsets as rs

__all__ = ["ATTRIBUTES", "approximations", "episode_coverage"]

#: The condition attributes B the methods use (Table 1 of §3.2).
ATTRIBUTES: tuple[str, ...] = ("s", "pc", "a", "p", "r")


def approximations(table: pd.DataFrame, attributes: Sequence[str] = ATTRIBUTES, *,
                   action: str = "a", decision: str = "d", rows: bool = False) -> pd.DataFrame:
    """Lower and upper approximation of the accepted behaviours, per action (Eq. 2-3).

    The universe is the ethogram's rows, discretised (§11.1); blocks are those of
    B ∪ {action}, so each block lies within one action.  For action ``a``, X is its
    accepted rows (``d = 1``); B_*X is the union of its blocks wholly accepted and B^*X
    of its blocks with any accepted row.

    Args:
        table: one decision table (one agent's episode, or any rows you choose).
        attributes: the condition attributes B.
        action: the action column.
        decision: the decision column (1 accepted, 0 rejected).
        rows: also return the row labels of X, B_*X and B^*X.

    Returns:
        One row per action: ``rows`` (|rows of a|), ``accepted`` (|X|), ``lower``
        (|B_*X|), ``upper`` (|B^*X|), ``boundary`` (|B^*X| - |B_*X|), ``accuracy``
        (|B_*X| / |B^*X|, NaN when B^*X is empty) and ``nu_bar`` (Eq. 37, the action's
        average lower rough coverage); with ``rows`` also ``X``, ``B_lower``, ``B_upper``.

    Example::

        >>> approximations(ethogram_df).loc[9, ["accepted", "lower", "upper"]]
    """
    missing = [c for c in (*attributes, action, decision) if c not in table]
    if missing:
        raise rs.RoughSetError(f"ethogram has no column(s) {missing}; "
                               f"it has {list(table.columns)}")
    used = list(dict.fromkeys([*attributes, action, decision]))
    t = rs.discretize(table[used].reset_index(drop=True), [c for c in attributes if c != action])
    b = list(dict.fromkeys([action, *attributes]))
    accepted = t[decision].to_numpy() == 1
    lower = rs.lower_approximation(t, b, accepted)
    upper = rs.upper_approximation(t, b, accepted)
    nu_bar = (rs.average_coverage(t, [c for c in attributes if c != action], decision=decision,
                                  action=action, by_action=True)
              if len(t) else pd.Series(dtype=float))
    in_lower = np.zeros(len(t), bool)
    in_lower[lower] = True
    in_upper = np.zeros(len(t), bool)
    in_upper[upper] = True
    out = []
    for a, idx in t.groupby(action, sort=True).groups.items():
        idx = np.asarray(idx)
        row = {action: a, "rows": len(idx), "accepted": int(accepted[idx].sum()),
               "lower": int(in_lower[idx].sum()), "upper": int(in_upper[idx].sum())}
        row["boundary"] = row["upper"] - row["lower"]
        row["accuracy"] = row["lower"] / row["upper"] if row["upper"] else float("nan")
        row["nu_bar"] = float(nu_bar.get(a, np.nan))
        if rows:
            labels = table.index.to_numpy()
            row["X"] = labels[idx[accepted[idx]]].tolist()
            row["B_lower"] = labels[idx[in_lower[idx]]].tolist()
            row["B_upper"] = labels[idx[in_upper[idx]]].tolist()
        out.append(row)
    return pd.DataFrame(out).set_index(action) if out else pd.DataFrame(
        columns=["rows", "accepted", "lower", "upper", "boundary", "accuracy", "nu_bar"])


def episode_coverage(df: pd.DataFrame, attributes: Sequence[str] = ATTRIBUTES, *,
                     action: str = "a", decision: str = "d",
                     per_agent: bool = False) -> pd.DataFrame:
    """Average lower rough coverage per episode (Eq. 26) and per action (Eq. 37).

    Args:
        df: rows as returned by :func:`analysis.load`.
        attributes: the condition attributes B.
        action: the action column.
        decision: the decision-flag column.
        per_agent: one row per (run, episode, agent) instead of the mean over agents.

    Returns:
        Columns ``run``, ``episode`` (and ``agent``), ``overall`` (r̄ of Eq. 26),
        ``blocks`` (|𝓑|), ``lower_size`` (|B_*D|), and ``nu_<action>`` (ν̄ of Eq. 37)
        for every action seen.

    Example::

        >>> cov = episode_coverage(analysis.load("runs/storm-rcrc-0"))
        >>> cov[["episode", "overall", "blocks"]].head()
    """
    keys = [k for k in ("run", "episode", "agent") if k in df]
    rows = []
    cols = list(dict.fromkeys([*attributes, action, decision]))
    for key, g in df.groupby(keys, sort=True, observed=True):
        res = rs.ethogram_coverage({c: g[c].to_numpy() for c in cols}, tuple(attributes),
                                   decision=decision, action=action)
        row = dict(zip(keys, key if isinstance(key, tuple) else (key,)))
        row.update(overall=res.overall, blocks=res.n_blocks, lower_size=res.lower_size)
        for a, v in res.action_map().items():
            row[f"nu_{a}"] = v
        rows.append(row)
    out = pd.DataFrame(rows)
    if per_agent or "agent" not in keys or out.empty:
        return out
    by = [k for k in keys if k != "agent"]
    return out.drop(columns="agent").groupby(by, sort=True, observed=True).mean().reset_index()
