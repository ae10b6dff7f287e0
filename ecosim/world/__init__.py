"""The ecosystem world (§7, App. A-B): hazards, bots and swarms as SimPy processes.

``Simulation(scenario).run(on_episode=...)`` runs a scenario with its own learners;
``World(scenario)`` is the world alone, stepped from outside at its decision boundary
(``advance`` / ``apply``, :mod:`ecosim.world.boundary`).  The modules hold one concept
each: geometry and towers, weather, hazards (lightning, EMF) and strike effects,
adversaries, bots, lone bots, swarms, climbs, the decision tables (Tables 4-7), the
decision step, the episode clock, the boundary records, the learners.
"""

from ecosim.world.clock import EpisodeRecord
from ecosim.world.simulation import COMPONENTS, Simulation
from ecosim.world.world import World

__all__ = ["COMPONENTS", "EpisodeRecord", "Simulation", "World"]
