"""The one frame drawer, checked against the records it draws."""

from __future__ import annotations

import numpy as np
import pytest
import replay_fixtures as fx

from ecosim.replay import RunRecords, Viewport, draw_frame
from ecosim.replay.draw import Drawer, _symbol
from ecosim.replay.style import FRAME, STYLE, swarm_colour


@pytest.fixture(scope="module")
def rec() -> RunRecords:
    return fx.records()


def _patch(img: np.ndarray, c: int, r: int, h: int = 7) -> np.ndarray:
    return img[r - h:r + h + 1, c - h:c + h + 1].astype(int)


def test_frame_size_and_type(rec: RunRecords) -> None:
    """A frame is an RGB uint8 image of the frame layout's size."""
    img = draw_frame(rec, 12.0)
    assert img.shape == (FRAME["height"], FRAME["width"], 3)
    assert img.dtype == np.uint8


def test_wire_bot_drawn_at_its_pixel_with_the_wire_symbol(rec: RunRecords) -> None:
    """A bot known to be at (x, y) on a wire is drawn there, as a diamond in its swarm's colour."""
    t = 12.0
    bot = rec.bot_at(fx.WIRE_BOT, t)
    assert bot["support"] == "wire" and bot["x"] == pytest.approx(260.0)
    v = Viewport(rec.world.width, rec.world.height)
    c, r = (int(q) for q in v.px(bot["x"], bot["y"]))
    img = draw_frame(rec, t)
    assert fx.rgb_at(img, c, r) == swarm_colour(3)
    # which symbol: redraw each candidate on the frame's own background around that pixel
    bg = Drawer(rec).backgrounds["background"]
    errors = {}
    for support in (0, 1, 2):
        cand = bg.copy()
        _symbol(cand, c, r, support, swarm_colour(3))
        cv_ring = cand  # the leader ring is drawn the same way on all candidates
        import cv2
        cv2.circle(cv_ring, (c, r), 7, STYLE["leader_ring"], 1, cv2.LINE_AA)
        errors[support] = np.abs(_patch(img, c, r, 5) - _patch(cand, c, r, 5)).sum()
    assert min(errors, key=errors.get) == 2, errors
    assert errors[2] < errors[0] / 4


def test_bot_moves_with_the_records(rec: RunRecords) -> None:
    """Ten seconds later the wire bot is drawn 50 m further east, not where it was."""
    v = Viewport(rec.world.width, rec.world.height)
    c0, r0 = (int(q) for q in v.px(260.0, 500.0))
    c1, r1 = (int(q) for q in v.px(310.0, 500.0))
    img = draw_frame(rec, 22.0)
    assert fx.rgb_at(img, c1, r1) == swarm_colour(3)
    assert fx.rgb_at(img, c0, r0) != swarm_colour(3)


def test_strike_flashes_at_its_time_and_not_long_after(rec: RunRecords) -> None:
    """A strike at t is drawn at its position in frames at t and shortly after, not before or
    later."""
    ts, x, y = fx.STRIKE
    v = Viewport(rec.world.width, rec.world.height)
    c, r = (int(q) for q in v.px(x, y))
    core = STYLE["strike_core"]
    assert fx.rgb_at(draw_frame(rec, ts), c, r) == core
    assert fx.rgb_at(draw_frame(rec, ts + 1.0), c, r) == core
    assert fx.rgb_at(draw_frame(rec, ts - 0.1), c, r) != core
    later = draw_frame(rec, ts + STYLE["strike_flash"] + 0.1)
    assert fx.rgb_at(later, c, r) not in (core, STYLE["strike"])


def test_storm_shading_only_during_the_storm(rec: RunRecords) -> None:
    """The map's background is the storm colour from storm_start to storm_end only."""
    corner = (FRAME["margin"] + 3, FRAME["margin"] + 3)
    assert fx.rgb_at(draw_frame(rec, 25.0), *corner) == STYLE["storm_background"]
    assert fx.rgb_at(draw_frame(rec, 45.0), *corner) != STYLE["storm_background"]
    assert fx.rgb_at(draw_frame(rec, 15.0), *corner) != STYLE["storm_background"]


def test_emf_fault_shown_until_reported(rec: RunRecords) -> None:
    """An EMF fault is drawn at its position from its start until it is reported."""
    v = Viewport(rec.world.width, rec.world.height)
    c, r = (int(q) for q in v.px(650.0, 500.0))
    ring = (c + 7, r)  # on the fault's ring

    def magenta(img):
        return bool((np.abs(_patch(img, *ring, 1) - np.array(STYLE["emf"])).sum(axis=2) < 60).any())

    assert magenta(draw_frame(rec, 15.0))
    assert not magenta(draw_frame(rec, 5.0))
    assert not magenta(draw_frame(rec, 26.0))


def test_towers_coloured_by_inspection(rec: RunRecords) -> None:
    """Last inspected at -50, -10, -70 s (interval 60 s): due after 60 s, overdue after 90 s."""
    d = Drawer(rec)
    assert d.tower_status(0.0).tolist() == [0, 0, 1]
    assert d.tower_status(25.0).tolist() == [1, 0, 2]
    assert d.tower_status(55.0).tolist() == [2, 1, 2]


def test_lone_and_dormant_bots_are_distinguishable(rec: RunRecords) -> None:
    """A lone bot is a hollow grey symbol, a shut-down bot a dark cross; neither in a swarm
    colour."""
    v = Viewport(rec.world.width, rec.world.height)
    img = draw_frame(rec, 10.0)
    c, r = (int(q) for q in v.px(300.0, 200.0))
    assert fx.rgb_at(img, c, r) == STYLE["background"]  # hollow
    assert fx.rgb_at(img, c + STYLE["bot_radius"], r) != STYLE["background"]
    c, r = (int(q) for q in v.px(700.0, 800.0))
    assert fx.rgb_at(img, c, r) == STYLE["dormant"]  # the cross goes through the centre


def test_records_without_events_still_draw() -> None:
    """An older run (no events) draws bots and towers, with a note saying what is missing."""
    rec = RunRecords.from_tables(fx.world(), fx.trajectory(), None)
    assert any("no events.parquet" in n for n in rec.notes)
    img = draw_frame(rec, 5.0)
    assert img.std() > 0
