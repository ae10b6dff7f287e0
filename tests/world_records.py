"""What a run's trajectory must hold, derived from its scenario and its events."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow.parquet as pq


def check_trajectory(run_dir: Path, scenario: Any, *, complete: bool = True) -> int:
    """Assert ``trajectories.parquet`` holds every living bot and every adversary at
    t = 0, dt, 2 dt, ... (dt = ``output.trajectory_interval``), and nothing else.

    The bots alive at a sample are the scenario's fleet plus the arrivals minus the deaths
    that ``events.parquet`` records before it; the adversaries are the scenario's
    populations.  ``complete``: the samples are all those before the duration (else a
    stopped run's: as many as the file holds, still from 0 without a gap).  Returns the
    number of samples.
    """
    traj = pq.read_table(run_dir / "trajectories.parquet", columns=["t", "kind"]).to_pandas()
    events = pq.read_table(run_dir / "events.parquet", columns=["t", "kind"]).to_pandas()
    dt = scenario.output.trajectory_interval
    n = math.ceil(scenario.duration / dt - 1e-9) if complete else traj["t"].nunique()
    times = np.arange(n) * dt
    assert n >= 1 and np.allclose(np.sort(traj["t"].unique()), times)
    arrived = events.loc[events["kind"] == "arrival", "t"].to_numpy()
    died = events.loc[events["kind"] == "death", "t"].to_numpy()
    alive = (scenario.bots.count + (arrived[None, :] <= times[:, None]).sum(axis=1)
             - (died[None, :] <= times[:, None]).sum(axis=1))
    assert traj[traj["kind"] == "bot"].groupby("t").size().tolist() == alive.tolist()
    populations: dict[str, int] = {}
    for a in scenario.adversaries:
        populations[a.kind] = populations.get(a.kind, 0) + n * a.count
    assert traj[traj["kind"] != "bot"].groupby("kind").size().to_dict() == populations
    return n
