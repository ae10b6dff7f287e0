"""Figures in the layout of Fig. 13-22: one panel per parameter setting, one curve per method.

Each panel shows, per method, the mean across seeds of a per-episode metric with its 95%
t-interval as a band.  Panels are laid out as the thesis does: with two grid axes, one
row per value of the first (beta) and one column per value of the second (alpha or
gamma), lettered (a), (b), ... row by row.

Example::

    >>> m = analysis.episode_metrics(analysis.load("runs/sweeps/thesis-rc"))
    >>> panels = analysis.panel_frames(m, analysis.runs("runs/sweeps/thesis-rc").runs)
    >>> fig = analysis.panel_figure(panels, "reward_norm", title="Fig. 13")
    >>> fig.savefig("fig13.png", dpi=120)
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")  # files only; never a window (workers and CI have no display)
import matplotlib.pyplot as plt
import pandas as pd

from analysis.metrics import METRICS
from analysis.stats import mean_band
from learning.records import atomic_save_figure

__all__ = ["Panel", "panel_figure", "panel_frames", "panel_title", "save"]

_GREEK = {"alpha": "α", "beta": "β", "gamma": "γ", "epsilon": "ε", "delta": "δ", "nu": "ν"}
_COLOURS = ("#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b")


def panel_title(coords: dict[str, Any]) -> str:
    """``{"beta": 0.1, "alpha": 0.9}`` -> ``β = 0.1, α = 0.9``."""
    return ", ".join(f"{_GREEK.get(k, k)} = {v:g}" if isinstance(v, (int, float)) else f"{k} = {v}"
                     for k, v in coords.items()) or "all runs"


class Panel:
    """The runs drawn in one panel: its coordinates and its per-episode metrics."""

    def __init__(self, coords: dict[str, Any], metrics: pd.DataFrame) -> None:
        self.coords = coords
        self.metrics = metrics

    @property
    def title(self) -> str:
        return panel_title(self.coords)

    @property
    def labels(self) -> list[str]:
        return list(dict.fromkeys(self.metrics["label"].astype(str)))


def panel_frames(metrics: pd.DataFrame, runs: pd.DataFrame,
                 axes: dict[str, Sequence[Any]] | None = None) -> list[Panel]:
    """Split per-episode metrics into panels, using each run's panels (from its sweep task).

    A run drawn in several panels (RCRC, which has no alpha, in both alpha panels of
    Fig. 13) appears in each.  Runs without panel information (not from a sweep) form
    one panel per distinct parameter setting, or a single panel when there is none.

    Args:
        metrics: :func:`analysis.episode_metrics` output.
        runs: the run table (:attr:`analysis.RunSet.runs`), with ``panels`` and ``label``.
        axes: panel axes and their order (default: the sweep's grid, as found in the runs).
    """
    table = runs.set_index("run")
    m = metrics.copy()
    m["run"] = m["run"].astype(str)
    m["label"] = m["run"].map(table["label"]).fillna(m["method"].astype(str).str.upper())
    owners: dict[str, list[str]] = {}
    coords: dict[str, dict[str, Any]] = {}
    for run, panels_json in table["panels"].items():
        for p in json.loads(panels_json or "[]"):
            key = json.dumps(p, sort_keys=True)
            coords.setdefault(key, p)
            owners.setdefault(key, []).append(run)
    if not owners:
        coords = {"{}": {}}
        owners = {"{}": list(table.index)}
    if axes:
        order = {k: list(v) for k, v in axes.items()}

        def sort_key(key: str) -> tuple:
            c = coords[key]
            return tuple(order[a].index(c[a]) if a in c and c[a] in order[a] else 99 for a in order)
    else:
        def sort_key(key: str) -> tuple:
            return tuple(coords[key].values())
    out = []
    for key in sorted(owners, key=sort_key):
        sub = m[m["run"].isin(owners[key])]
        if len(sub):
            if axes:
                c = {a: coords[key][a] for a in axes if a in coords[key]}
            else:
                c = coords[key]
            out.append(Panel(c, sub))
    return out


def panel_figure(panels: list[Panel], metric: str, *, title: str = "",
                 labels: Sequence[str] | None = None, ncols: int | None = None,
                 ylabel: str | None = None) -> plt.Figure:
    """One figure: a panel per :class:`Panel`, a curve (mean, 95% band) per method.

    Args:
        panels: from :func:`panel_frames`.
        metric: the per-episode metric column to plot (``reward_norm``, ``q_norm``, ...).
        title: the figure's title (e.g. ``"Fig. 13: normalised average reward"``).
        labels: methods in drawing order (default: as found).
        ncols: panels per row (default: the number of values of the last axis, at most 3).
        ylabel: y-axis label (default: the metric's description).
    """
    n = max(len(panels), 1)
    if ncols is None:
        last_axis_values = {tuple(p.coords.values())[-1] for p in panels if p.coords}
        ncols = min(max(len(last_axis_values), 1), 3) if len(panels) > 1 else 1
        if n % ncols:
            ncols = min(n, 2)
    nrows = math.ceil(n / ncols)
    fig, axs = plt.subplots(nrows, ncols, figsize=(5.2 * ncols, 3.3 * nrows), squeeze=False,
                            sharex=True)
    order = list(labels) if labels else list(dict.fromkeys(
        lab for p in panels for lab in p.labels))
    colours = {lab: _COLOURS[i % len(_COLOURS)] for i, lab in enumerate(order)}
    for i, panel in enumerate(panels):
        ax = axs[i // ncols][i % ncols]
        band = mean_band(panel.metrics, metric, by="label")
        for lab in order:
            b = band[band["label"] == lab]
            if b.empty or b["mean"].isna().all():
                continue
            nseeds = int(b["n"].max())
            # Episodes without data (no swarm decided) are gaps, never bridged by a line.
            b = b.set_index("episode").reindex(range(int(b["episode"].max()) + 1)).reset_index()
            ax.plot(b["episode"], b["mean"], color=colours[lab], lw=1.2,
                    label=f"{lab} (n={nseeds})")
            ax.fill_between(b["episode"], b["low"], b["high"], color=colours[lab], alpha=0.2, lw=0)
        if metric == "reward_norm":  # bounded in [0, 1]: a t-band beyond it says "few seeds"
            ax.set_ylim(-0.05, 1.05)
        letter = chr(ord("a") + i) if i < 26 else str(i)
        ax.set_title(f"({letter}) {panel.title}", fontsize=10)
        ax.grid(alpha=0.3)
        if i % ncols == 0:
            ax.set_ylabel(ylabel or METRICS.get(metric, metric), fontsize=9)
        if i // ncols == nrows - 1:
            ax.set_xlabel("episode", fontsize=9)
        ax.legend(fontsize=8, loc="best")
    for j in range(len(panels), nrows * ncols):
        axs[j // ncols][j % ncols].set_visible(False)
    if title:
        fig.suptitle(title, fontsize=11)
    fig.tight_layout()
    return fig


def save(fig: plt.Figure, path: str | Path, *, dpi: int = 110) -> None:
    """Write ``fig`` atomically (PNG for a ``.png`` path) and free it."""
    atomic_save_figure(fig, path, dpi=dpi)
    plt.close(fig)

