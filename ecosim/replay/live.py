"""The picture of a live world: :func:`render` draws a running :class:`~ecosim.world.World`
with the replay's own drawer (:func:`ecosim.replay.draw.draw_frame`), so an environment's
``rgb_array`` render and a replayed video show the same symbols.

The records are made on the spot: one trajectory sample of the world now, the towers'
last inspections, the storm and the open EMF faults as they stand, and the events of the
last few seconds still held by the world's event log (strikes, attacks, deaths), so
flashes show as they do in a replay.  Nothing the run records is taken or changed.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc

from ecosim.replay.data import RunRecords, WorldView
from ecosim.replay.draw import Drawer
from ecosim.replay.style import STYLE
from ecosim.world.records import EventLog

if TYPE_CHECKING:
    from ecosim.world.world import World

__all__ = ["live_records", "render"]

_RECENT = max(STYLE["strike_flash"], STYLE["attack_flash"], STYLE["death_flash"])


def live_records(world: World) -> RunRecords:
    """Records of ``world`` as it is now (one sample; hazards in force; recent events)."""
    t = world.now
    traj = world.sampler.snapshot(t)
    log = world.event_log.recent(t - _RECENT) if world.event_log.enabled else EventLog()
    state = EventLog()
    g, towers, emf = world.geometry, world.towers, world.emf
    state.emit("inspection", towers.last.copy(), g.tx, g.ty, tower=np.arange(g.n_towers))
    if world.weather.storm:
        state.emit("storm_start", t)
    open_ = np.flatnonzero(~emf.reported)
    if len(open_):
        state.emit("emf_fault", t, emf.x[open_], emf.y[open_], fault=open_)
    recent = log.take()
    recent = recent.filter(pc.is_in(recent["kind"], pa.array(["attack", "death", "strike"])))
    events = pa.concat_tables([state.take(), recent])
    view = WorldView.from_scenario(world.scenario.model_dump())
    rec = RunRecords.from_tables(view, traj, events, status="live")
    st = world.stats
    rec.counters = {"strikes": st["lightning_strikes"], "inspections": st["towers_inspected"],
                    "lost": sum(st["bots_lost"].values())}
    return rec


def render(world: World, drawer: Drawer | None = None) -> np.ndarray:
    """The world now as an RGB image (the replay's frame layout)."""
    return Drawer(live_records(world)).draw(world.now) if drawer is None else drawer.draw(world.now)
