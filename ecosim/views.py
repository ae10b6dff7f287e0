"""The state of a running :class:`ecosim.Simulation` as pandas tables, for a notebook.

Each function reads the world at ``sim.now`` and returns a fresh DataFrame (a copy:
changing it changes nothing in the world)::

    >>> import ecosim
    >>> sim = ecosim.Simulation(ecosim.load_scenario("scenarios/storm.yaml"))
    >>> sim.run(until=30)
    >>> ecosim.views.bots(sim).groupby("support").charge.mean()
    >>> ecosim.views.swarms(sim)          # one row per swarm: size, leader, position
    >>> ecosim.views.hazards(sim)         # storm, strike zones, EMF faults, adversaries
    >>> ecosim.views.weather(sim)         # one row: sunlight, wind, storm

They are views only: the simulation's parts keep their own arrays and never depend on
these functions.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import pandas as pd

from ecosim.world.bots import SUPPORT_NAMES

if TYPE_CHECKING:  # pragma: no cover
    from ecosim.world import Simulation

__all__ = ["bots", "hazards", "swarms", "towers", "weather"]


def bots(sim: Simulation, *, dead: bool = False) -> pd.DataFrame:
    """One row per bot: position, support, charge, swarm, dormancy.

    Args:
        sim: the simulation.
        dead: include bots that have died (``alive`` False) as well.

    Columns: ``id``, ``x``, ``y``, ``z`` (m), ``support`` (ground, tower, wire),
    ``charge`` (0..1), ``swarm`` (-1 when alone), ``alive``, ``dormant``, ``born`` (s).
    """
    b = sim.bots
    n = len(b.x)
    df = pd.DataFrame({
        "id": np.arange(n),
        "x": b.x[:n].copy(), "y": b.y[:n].copy(), "z": b.z[:n].copy(),
        "support": pd.Categorical.from_codes(b.support[:n].astype(np.int8),
                                             categories=list(SUPPORT_NAMES)),
        "charge": b.charge[:n].copy(),
        "swarm": b.swarm[:n].copy(),
        "alive": b.alive[:n].copy(),
        "dormant": b.dormant[:n].copy(),
        "born": b.born[:n].copy(),
    })
    return df if dead else df[df.alive].reset_index(drop=True)


def swarms(sim: Simulation) -> pd.DataFrame:
    """One row per swarm alive now: ``swarm`` id, ``size``, ``leader`` (bot id), the mean
    ``x``, ``y`` and ``charge`` of its members, ``formed`` (s) and the ``method``."""
    b = sim.bots
    method = sim.scenario.controller.method  # every swarm learns with the scenario's method
    rows = []
    for sw in sim.registry.swarms.values():
        m = np.asarray(sw.members, np.int64)
        rows.append({
            "swarm": sw.id, "size": len(m), "leader": int(sw.leader),
            "x": float(b.x[m].mean()) if len(m) else np.nan,
            "y": float(b.y[m].mean()) if len(m) else np.nan,
            "charge": float(b.charge[m].mean()) if len(m) else np.nan,
            "formed": float(sw.formed), "method": method,
        })
    cols = ["swarm", "size", "leader", "x", "y", "charge", "formed", "method"]
    return pd.DataFrame(rows, columns=cols)


def hazards(sim: Simulation) -> pd.DataFrame:
    """One row per hazard present now, with its ``kind`` and position.

    Kinds: ``storm`` (while one rages; no position), ``strike_zone`` (a lightning strike
    building up, with ``radius`` and ``until``, the time it lands), ``emf_fault`` (with
    ``reported``), and one row per adversary (``kind`` its label, e.g. ``fox``).
    """
    rows: list[dict] = []
    if sim.weather.storm:
        rows.append({"kind": "storm", "x": np.nan, "y": np.nan})
    radius = sim.scenario.lightning.danger_radius
    for x, y, until in sim.lightning.zones:
        rows.append({"kind": "strike_zone", "x": x, "y": y, "radius": radius, "until": until})
    emf = sim.emf
    for x, y, rep in zip(emf.x, emf.y, emf.reported):
        rows.append({"kind": "emf_fault", "x": float(x), "y": float(y), "reported": bool(rep)})
    adv = sim.adversaries
    kinds = adv.kinds
    for i in range(adv.n):
        rows.append({"kind": kinds[int(adv.pop[i])], "x": float(adv.x[i]), "y": float(adv.y[i])})
    cols = ["kind", "x", "y", "radius", "until", "reported"]
    return pd.DataFrame(rows, columns=cols)


def towers(sim: Simulation) -> pd.DataFrame:
    """One row per tower: ``x``, ``y``, ``height``, ``last_inspected`` (s) and ``needs``
    (True when due for an inspection now)."""
    g, t = sim.geometry, sim.towers
    return pd.DataFrame({"x": g.tx.copy(), "y": g.ty.copy(), "height": g.th.copy(),
                         "last_inspected": t.last.copy(), "needs": t.needs(sim.now)})


def weather(sim: Simulation) -> pd.DataFrame:
    """One row: ``t``, ``irradiance`` (0..1), ``wind`` (m/s), ``storm``, ``cloud``."""
    w = sim.weather
    return pd.DataFrame([{"t": sim.now, "irradiance": w.irradiance(sim.now),
                          "wind": w.wind(sim.now), "storm": bool(w.storm),
                          "cloud": float(w.cloud)}])
