"""The symbols of a replay frame (after Fig. 6a and Table 3 of the thesis), in one table.

The thesis's testbed shows a bot as a tiny disk with its charge beside it, a swarm as a
cluster of tiny disks with the average swarm charge beside it, the sensor range as a
circle around an agent or swarm, an adversary as a larger solid disk inside a circle, a
power line as a line and a tower as a solid square on it.  We keep those and add what
Fig. 6a leaves out: the symbol of a bot says where it is (disk on the ground, triangle on
a tower, diamond on a wire), its colour says which swarm it is in (hollow grey: lone;
dark cross: shut down), a black ring marks a leader; towers are coloured by inspection
(due: ``inspection_interval`` since the last one; overdue: half an interval more).

The Python drawer (:mod:`ecosim.replay.draw`) and the HTML page's script read this same
table (it is embedded in the page as JSON), so the two pictures agree.  Colours are RGB.
"""

from __future__ import annotations

__all__ = ["FRAME", "STYLE", "swarm_colour"]

#: Frame layout in pixels: the map (square area on the left) and the side panel.
FRAME = {"width": 960, "height": 720, "map": 720, "margin": 16}

STYLE: dict = {
    "background": (246, 244, 238),
    "storm_background": (200, 205, 218),
    "night_background": (226, 226, 232),
    "panel": (255, 255, 255),
    "text": (20, 20, 20),
    "wire": (90, 90, 90),
    "wire_width": 2,
    "tower_size": 5,  # half side of the square (px)
    "tower_ok": (40, 40, 40),
    "tower_due": (235, 150, 20),
    "tower_overdue": (210, 30, 30),
    "overdue_after": 0.5,  # overdue: due for this many inspection intervals
    "bot_radius": 4,
    "lone": (130, 130, 130),
    "dormant": (60, 60, 60),
    "leader_ring": (0, 0, 0),
    "sensor": (60, 170, 60),
    "adversary_radius": 7,
    "adversary": {"fox": (170, 90, 20)},
    "adversary_other": (120, 60, 140),
    "adversary_sensor": (200, 120, 120),
    "strike": (255, 215, 0),
    "strike_core": (255, 255, 200),
    "strike_flash": 1.5,  # seconds a strike stays drawn after it lands
    "emf": (200, 0, 200),
    "attack": (220, 0, 0),
    "attack_flash": 1.0,
    "death": (0, 0, 0),
    "death_flash": 3.0,
    "track": (30, 30, 200),
    "palette": [
        (31, 119, 180), (44, 160, 44), (214, 39, 40), (148, 103, 189), (23, 190, 207),
        (227, 119, 194), (188, 189, 34), (140, 86, 75), (255, 127, 14), (0, 90, 60),
    ],
    "max_labels": 150,  # no charge numbers when more bots than this are shown
}


def swarm_colour(swarm: int) -> tuple[int, int, int]:
    """The colour of swarm ``swarm`` (the palette, cycled)."""
    pal = STYLE["palette"]
    return pal[int(swarm) % len(pal)]
