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

import numpy as np
import pyarrow.dataset as pads
import pyarrow.parquet as pq

from ecosim.replay.data import WorldView
from ecosim.run import EVENTS, TRAJECTORIES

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
    states, actions = _ethogram_counts(root)
    fig, ax = plt.subplots(2, 3, figsize=(15, 8.5))
    ax = ax.ravel()
    title = (f"{manifest.get('scenario', '?')} seed {manifest.get('seed', '?')} "
             f"{manifest.get('method', '')}: {manifest.get('status', '?')}")
    fig.suptitle(title)
    n = max(states.sum(), 1)
    ax[0].bar(np.arange(18), 100 * states / n, color="tab:blue")
    ax[0].set(title="state occupancy (Table 4; chosen rows)", xlabel="state", ylabel="% of steps",
              xticks=range(18))
    m = max(actions[1:].sum(), 1)
    ax[1].bar(np.arange(1, 13), 100 * actions[1:] / m, color="tab:green")
    ax[1].set(title="action frequencies (Table 5)", xlabel="action", ylabel="% of steps",
              xticks=range(1, 13))
    traj_path, ev_path = root / TRAJECTORIES, root / EVENTS
    if traj_path.exists():
        tr = pq.read_table(traj_path, columns=[c for c in ("t", "kind", "swarm")
                                               if c in pq.read_schema(traj_path).names])
        t = tr.column("t").to_numpy()
        bot = np.array(tr.column("kind").to_pylist()) == "bot"
        times, inv = np.unique(t[bot], return_inverse=True)
        alive = np.bincount(inv, minlength=len(times))
        ax[2].plot(times, alive, color="0.4", label="bots alive")
        if "swarm" in tr.column_names:
            sw = tr.column("swarm").fill_null(-1).to_numpy()[bot]
            pairs = np.unique(np.column_stack([inv[sw >= 0], sw[sw >= 0]]), axis=0)
            ax[2].plot(times, np.bincount(pairs[:, 0], minlength=len(times)) if len(pairs)
                       else np.zeros(len(times)), color="tab:blue", label="swarms")
        ax[2].legend()
    ax[2].set(title="swarms and bots over time", xlabel="t (s)")
    episodes = None
    if ev_path.exists():
        ev = pq.read_table(ev_path, columns=["t", "kind", "cause", "reward", "steps"])
        kind = np.array(ev.column("kind").to_pylist(), dtype=object)
        et = ev.column("t").to_numpy()
        dead = kind == "death"
        causes = np.array(ev.column("cause").to_pylist(), dtype=object)[dead]
        end = max(float(et.max()) if len(et) else 0.0, world.duration)
        for c in sorted(set(causes.tolist()) - {None}):
            tt = np.sort(et[dead][causes == c])
            ax[3].step(np.r_[0, tt, end], np.r_[np.arange(len(tt) + 1), len(tt)], where="post",
                       label=c)
        if dead.any():
            ax[3].legend()
        ep = kind == "episode_end"
        steps = ev.column("steps").fill_null(0).to_numpy()[ep]
        rew = ev.column("reward").fill_null(0).to_numpy()[ep]
        episodes = (et[ep], np.where(steps > 0, rew / np.maximum(steps, 1), np.nan))
    else:
        lost = manifest.get("counts", {}).get("bots_lost", {}) or {}
        ax[3].bar(list(lost), list(lost.values()), color="tab:red")
    ax[3].set(title="bots lost by cause (cumulative)", xlabel="t (s)")
    if episodes is None:
        mr = manifest.get("mean_reward_per_episode", [])
        episodes = (np.arange(len(mr), dtype=float), np.asarray(mr, float))
        ax[4].set_xlabel("episode")
    else:
        ax[4].set_xlabel("episode end (s)")
        end = max(float(episodes[0].max()) if len(episodes[0]) else 0.0, world.duration)
        grid = np.linspace(0, end, 600)
        night = world.daylight(grid) <= 0
        ax[4].fill_between(grid, 0, 1, where=night, color="0.85", step="mid",
                           transform=ax[4].get_xaxis_transform(), label="night")
    ax[4].plot(episodes[0], episodes[1], ".-", color="tab:purple", label="mean reward")
    ax[4].set(title="mean reward per episode", ylabel="reward per step")
    ax[4].legend()
    counts = manifest.get("counts", {})
    text = "\n".join(f"{k}: {counts[k]}" for k in (
        "episodes", "swarms_formed", "towers_inspected", "storms", "lightning_strikes",
        "emf_faults", "emf_reported", "adversary_attacks", "bots_lost") if k in counts)
    ax[5].axis("off")
    ax[5].text(0, 1, text, va="top", family="monospace", fontsize=10)
    fig.tight_layout()
    path = Path(out) if out is not None else root / SUMMARY
    tmp = path.with_name(f".{path.name}.tmp.png")
    fig.savefig(tmp, dpi=80)
    plt.close(fig)
    tmp.replace(path)
    return path
