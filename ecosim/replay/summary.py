"""A picture of every run: ``RUN/summary.png``, drawn from the run directory's files.

Five panels: state occupancy by Table 4 code and action frequencies (the chosen rows,
``d = 1``, of the ethograms), swarms and bots alive over time (trajectory), bots lost by
cause over time (events; the manifest's counts for older runs), and the mean reward per
episode with the nights shaded (clear-sky day cycle of the scenario).  ``ecosim run``
writes it at the end unless ``--no-plots``; it reads only files, so it works on any run
directory, finished or interrupted.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import pyarrow as pa
import pyarrow.dataset as pads
import pyarrow.parquet as pq

from ecosim.replay.data import WorldView
from ecosim.run import EVENTS, TRAJECTORIES
from learning.records import atomic_save_figure

if TYPE_CHECKING:
    from matplotlib.axes import Axes

__all__ = ["SUMMARY", "write_summary"]

SUMMARY = "summary.png"


def _ethogram_counts(run_dir: Path) -> tuple[np.ndarray, np.ndarray]:
    folder = run_dir / "ethograms"
    states, actions = np.zeros(18, np.int64), np.zeros(13, np.int64)
    files = sorted(folder.glob("episode-*.parquet")) if folder.is_dir() else []
    if not files:
        return states, actions
    table = pads.dataset([str(f) for f in files], format="parquet").to_table(
        columns=["s", "a", "d"])
    d = table.column("d").to_numpy() == 1
    s = table.column("s").to_numpy()[d].astype(np.int64)
    a = table.column("a").to_numpy()[d].astype(np.int64)
    states += np.bincount(s[(s >= 0) & (s < 18)], minlength=18)
    actions += np.bincount(a[(a >= 0) & (a < 13)], minlength=13)
    return states, actions


def write_summary(run_dir: str | Path, out: str | Path | None = None) -> Path:
    """Draw ``summary.png`` for ``run_dir`` (or to ``out``); return its path."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    root = Path(run_dir)
    manifest = json.loads((root / "manifest.json").read_text())
    world = WorldView.from_scenario(manifest.get("scenario_resolved") or {})
    fig, ax = plt.subplots(2, 3, figsize=(15, 8.5))
    ax = ax.ravel()
    title = (f"{manifest.get('scenario', '?')} seed {manifest.get('seed', '?')} "
             f"{manifest.get('method', '')}: {manifest.get('status', '?')}")
    fig.suptitle(title)
    _choices(ax[0], ax[1], *_ethogram_counts(root))
    _population(ax[2], root / TRAJECTORIES)
    episodes = _losses(ax[3], root / EVENTS, manifest, world)
    _rewards(ax[4], episodes, manifest, world)
    _counters(ax[5], manifest.get("counts", {}))
    fig.tight_layout()
    path = Path(out) if out is not None else root / SUMMARY
    atomic_save_figure(fig, path, dpi=80)
    plt.close(fig)
    return path


def _choices(ax_s: Axes, ax_a: Axes, states: np.ndarray, actions: np.ndarray) -> None:
    """State occupancy (Table 4) and action frequencies (Table 5) of the chosen rows."""
    n = max(states.sum(), 1)
    ax_s.bar(np.arange(18), 100 * states / n, color="tab:blue")
    ax_s.set(title="state occupancy (Table 4; chosen rows)", xlabel="state",
             ylabel="% of steps", xticks=range(18))
    m = max(actions[1:].sum(), 1)
    ax_a.bar(np.arange(1, 13), 100 * actions[1:] / m, color="tab:green")
    ax_a.set(title="action frequencies (Table 5)", xlabel="action", ylabel="% of steps",
             xticks=range(1, 13))


def _population(ax: Axes, traj_path: Path) -> None:
    """Bots alive and swarms over time, from the trajectory (if it was kept)."""
    if traj_path.exists():
        tr = pq.read_table(traj_path, columns=[c for c in ("t", "kind", "swarm")
                                               if c in pq.read_schema(traj_path).names])
        t = tr.column("t").to_numpy()
        bot = np.array(tr.column("kind").to_pylist()) == "bot"
        times, inv = np.unique(t[bot], return_inverse=True)
        alive = np.bincount(inv, minlength=len(times))
        ax.plot(times, alive, color="0.4", label="bots alive")
        if "swarm" in tr.column_names:
            sw = tr.column("swarm").fill_null(-1).to_numpy()[bot]
            pairs = np.unique(np.column_stack([inv[sw >= 0], sw[sw >= 0]]), axis=0)
            ax.plot(times, np.bincount(pairs[:, 0], minlength=len(times)) if len(pairs)
                    else np.zeros(len(times)), color="tab:blue", label="swarms")
        ax.legend()
    ax.set(title="swarms and bots over time", xlabel="t (s)")


def _losses(ax: Axes, ev_path: Path, manifest: dict[str, Any],
            world: WorldView) -> tuple[np.ndarray, np.ndarray] | None:
    """Bots lost by cause over time (the manifest's totals without events); return the
    episodes' (end time, mean reward per step) from the events, if there are events."""
    episodes = None
    if ev_path.exists():
        episodes = _deaths(ax, pq.read_table(
            ev_path, columns=["t", "kind", "cause", "reward", "steps"]), world)
    else:
        lost = manifest.get("counts", {}).get("bots_lost", {}) or {}
        ax.bar(list(lost), list(lost.values()), color="tab:red")
    ax.set(title="bots lost by cause (cumulative)", xlabel="t (s)")
    return episodes


def _deaths(ax: Axes, ev: pa.Table, world: WorldView) -> tuple[np.ndarray, np.ndarray]:
    """Deaths by cause as steps over time; return the episodes' (end time, mean reward)."""
    kind = np.array(ev.column("kind").to_pylist(), dtype=object)
    et = ev.column("t").to_numpy()
    dead = kind == "death"
    causes = np.array(ev.column("cause").to_pylist(), dtype=object)[dead]
    end = max(float(et.max()) if len(et) else 0.0, world.duration)
    for c in sorted(set(causes.tolist()) - {None}):
        tt = np.sort(et[dead][causes == c])
        ax.step(np.r_[0, tt, end], np.r_[np.arange(len(tt) + 1), len(tt)], where="post",
                label=c)
    if dead.any():
        ax.legend()
    ep = kind == "episode_end"
    steps = ev.column("steps").fill_null(0).to_numpy()[ep]
    rew = ev.column("reward").fill_null(0).to_numpy()[ep]
    return et[ep], np.where(steps > 0, rew / np.maximum(steps, 1), np.nan)


def _rewards(ax: Axes, episodes: tuple[np.ndarray, np.ndarray] | None,
             manifest: dict[str, Any], world: WorldView) -> None:
    """Mean reward per episode: by end time with the nights shaded, else by episode."""
    if episodes is None:
        mr = manifest.get("mean_reward_per_episode", [])
        episodes = (np.arange(len(mr), dtype=float), np.asarray(mr, float))
        ax.set_xlabel("episode")
    else:
        ax.set_xlabel("episode end (s)")
        end = max(float(episodes[0].max()) if len(episodes[0]) else 0.0, world.duration)
        grid = np.linspace(0, end, 600)
        night = world.daylight(grid) <= 0
        ax.fill_between(grid, 0, 1, where=night, color="0.85", step="mid",
                        transform=ax.get_xaxis_transform(), label="night")
    ax.plot(episodes[0], episodes[1], ".-", color="tab:purple", label="mean reward")
    ax.set(title="mean reward per episode", ylabel="reward per step")
    ax.legend()


def _counters(ax: Axes, counts: dict[str, Any]) -> None:
    """The run's headline counters as text."""
    text = "\n".join(f"{k}: {counts[k]}" for k in (
        "episodes", "swarms_formed", "towers_inspected", "storms", "lightning_strikes",
        "emf_faults", "emf_reported", "adversary_attacks", "bots_lost") if k in counts)
    ax.axis("off")
    ax.text(0, 1, text, va="top", family="monospace", fontsize=10)
