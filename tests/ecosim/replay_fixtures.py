"""Synthetic run records for the replay tests: a world, a trajectory and events built by hand.

A line of three towers along y = 500 from x = 200 to x = 800 (height 30), one fox, and
over 0..60 s (a sample every second): swarm 3 (bots 1 and 2, bot 1 leader) crawling
along the wire, lone bot 5 on the ground at (300, 200), shut-down bot 6 at (700, 800),
and bot 7 of swarm 4 climbing the first tower.  A storm from 20 s to 40 s, a strike at
30 s at (500, 650), an EMF fault at (650, 500) from 10 s, reported at 25 s.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from ecosim.replay.data import RunRecords, WorldView
from ecosim.world.records import EVENT_SCHEMA, TRAJECTORY_SCHEMA, EventLog

STRIKE = (30.0, 500.0, 650.0)
WIRE_BOT = 1  # on the wire: x = 200 + 5 t, y = 500

SCENARIO = {
    "name": "synthetic", "seed": 7, "duration": 60.0,
    "world": {"width": 1000, "height": 1000, "inspection_interval": 60,
              "lines": [{"name": "main", "towers": [
                  {"x": 200, "y": 500, "height": 30}, {"x": 500, "y": 500, "height": 30},
                  {"x": 800, "y": 500, "height": 30}]}]},
    "bots": {"sensor_range": 30},
    "lightning": {"danger_radius": 60},
    "adversaries": [{"kind": "fox", "sensor_range": 90}],
    "sunlight": {"day_length": 120, "start_phase": 0.5},
    "controller": {"method": "irc"},
    "output": {"trajectory_interval": 1.0},
}


def world() -> WorldView:
    return WorldView.from_scenario(SCENARIO)


_COLUMNS = ("kind", "id", "x", "y", "z", "support", "swarm", "leader", "charge", "state", "action",
            "dormant")


def bot_rows(t: float) -> list[dict]:
    x1 = 200.0 + 5.0 * t
    rows = [  # kind, id, x, y, z, support, swarm, leader, charge, state, action, dormant
        ("bot", 1, x1, 500.0, 30.0, "wire", 3, True, 0.8, 11, 3, False),
        ("bot", 2, x1 - 20.0, 500.0, 30.0, "wire", 3, False, 0.6, 11, 3, False),
        ("bot", 5, 300.0, 200.0, 0.0, "ground", None, False, 0.25, 17, 1, False),
        ("bot", 6, 700.0, 800.0, 0.0, "ground", None, False, 0.0, 17, 2, True),
        ("bot", 7, 200.0, 500.0, min(30.0, t), "tower", 4, True, 0.9, 13, 11, False),
        ("fox", 0, 100.0 + t, 900.0, 0.0, "ground", None, None, None, None, None, None),
    ]
    return [dict(zip(_COLUMNS, r)) for r in rows]


def trajectory(until: int = 60) -> pa.Table:
    rows = [dict(t=float(t), **r) for t in range(until + 1) for r in bot_rows(float(t))]
    return pa.Table.from_pylist(rows, schema=TRAJECTORY_SCHEMA)


def events() -> pa.Table:
    log = EventLog()
    log.emit("inspection", -50.0, 200.0, 500.0, tower=0)
    log.emit("inspection", -10.0, 500.0, 500.0, tower=1)
    log.emit("inspection", -70.0, 800.0, 500.0, tower=2)
    log.emit("emf_fault", 10.0, 650.0, 500.0, fault=0)
    log.emit("storm_start", 20.0)
    log.emit("emf_reported", 25.0, 650.0, 500.0, fault=0, swarm=3)
    log.emit("strike", STRIKE[0], STRIKE[1], STRIKE[2], victims=0, killed=0, dismounted=0)
    log.emit("storm_end", 40.0)
    log.emit("attack", 45.0, 150.0, 900.0, adversary=0, victims=1, killed=1)
    log.emit("death", 45.0, 150.0, 900.0, bot=9, cause="adversary")
    for k in range(20):
        log.emit("episode_end", 3.0 * (k + 1), episode=k, steps=10, reward=4.0)
    return log.take()


def records() -> RunRecords:
    return RunRecords.from_tables(world(), trajectory(), events())


def write_run(root: Path, *, with_events: bool = True, with_trajectory: bool = True,
              status: str = "complete", until: int = 60) -> Path:
    """A run directory as `ecosim run` leaves it (manifest, trajectory, events)."""
    root.mkdir(parents=True, exist_ok=True)
    (root / "manifest.json").write_text(json.dumps({
        "status": status, "scenario": "synthetic", "seed": 7, "method": "irc",
        "scenario_resolved": SCENARIO, "counts": {"bots_lost": {"adversary": 1}},
        "reason": None if status == "complete" else "stopped by SIGINT",
        "mean_reward_per_episode": [0.4] * 20}))
    if with_trajectory:
        pq.write_table(trajectory(until), root / "trajectories.parquet")
    if with_events:
        pq.write_table(events(), root / "events.parquet")
    return root


def empty_events() -> pa.Table:
    return EVENT_SCHEMA.empty_table()


def rgb_at(img: np.ndarray, c: int, r: int) -> tuple[int, int, int]:
    return tuple(int(v) for v in img[r, c])
