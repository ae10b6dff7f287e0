"""ecosim: the artificial ecosystem testbed of Henry's thesis (§7, App. A-B) on SimPy.

The Python API, for a notebook (docs/tutorial.md walks through it)::

    import ecosim

    sc = ecosim.load_scenario("scenarios/storm.yaml", overrides=["bots.count=20"])
    sim = ecosim.Simulation(sc)          # the world, built and seeded, at t = 0
    sim.run(until=30)                    # simulate to t = 30 s
    ecosim.views.bots(sim)               # its state as pandas tables (bots, swarms, hazards)
    sim.run(until=sim.now + sim.dt)      # one decision step more
    result = ecosim.Run(sc, out="runs").execute()   # a run with its records written

One name for each thing: :func:`load_scenario` (a file, or the defaults, with
``--set``-style overrides), :class:`Simulation` (the world), :class:`Run` (a run
directory: manifest, ethograms, trajectories), :mod:`ecosim.views` (state as tables).
``analysis.load(result.run_dir)`` reads the ethograms back.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

__version__ = "0.1.0"

__all__ = ["Run", "RunResult", "Scenario", "ScenarioError", "Simulation", "load_scenario",
           "views"]

if TYPE_CHECKING:  # pragma: no cover
    from ecosim import views
    from ecosim.errors import ScenarioError
    from ecosim.run import Run, RunResult
    from ecosim.scenario import Scenario
    from ecosim.scenario.api import load_scenario
    from ecosim.world import Simulation

# Imported on first use, so that `ecosim --help` and the CLI's own imports stay light.
_LAZY = {
    "Run": ("ecosim.run", "Run"),
    "RunResult": ("ecosim.run", "RunResult"),
    "Scenario": ("ecosim.scenario", "Scenario"),
    "ScenarioError": ("ecosim.errors", "ScenarioError"),
    "Simulation": ("ecosim.world", "Simulation"),
    "load_scenario": ("ecosim.scenario.api", "load_scenario"),
    "views": ("ecosim.views", None),
}


def __getattr__(name: str) -> Any:
    try:
        module, attr = _LAZY[name]
    except KeyError:
        raise AttributeError(f"module 'ecosim' has no attribute {name!r}") from None
    import importlib

    mod = importlib.import_module(module)
    value = mod if attr is None else getattr(mod, attr)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted([*globals(), *__all__])
