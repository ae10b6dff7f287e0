"""The replay page in a real headless Chromium: play, slider, a bot's readout, a screenshot.

Chromium is Debian's ``chromium`` (``/usr/bin/chromium``), driven by Playwright for Python
with ``executable_path`` (Playwright's own browser downloads are never used).  Without a
browser the tests skip with the reason, except under CI (``CI=true``), where they fail.
"""

from __future__ import annotations

import io
import os
import shutil
from pathlib import Path

import numpy as np
import pytest
import replay_fixtures as fx

from ecosim.replay import Viewport, load, write_html
from ecosim.replay.style import swarm_colour

pytestmark = pytest.mark.slow

PAGE_SPEED = 20.0  # not one of the page's listed speeds (1, 5, 10, 30, 100)


def _chromium() -> str:
    exe = os.environ.get("ECOSIM_CHROMIUM") or shutil.which("chromium") or (
        "/usr/bin/chromium" if Path("/usr/bin/chromium").exists() else None)
    try:
        import playwright.sync_api  # noqa: F401
    except ImportError:
        exe, why = None, "playwright (the test extra) is not installed"
    else:
        why = "no Chromium found (apt-get install chromium, or set ECOSIM_CHROMIUM)"
    if exe is None:
        if os.environ.get("CI") == "true":
            pytest.fail(f"browser test cannot run under CI: {why}")
        pytest.skip(why)
    return exe


@pytest.fixture(scope="module")
def page(tmp_path_factory):
    exe = _chromium()
    from playwright.sync_api import sync_playwright

    root = tmp_path_factory.mktemp("browser")
    run = fx.write_run(root / "run")
    path = root / "replay.html"
    write_html(load(run), path, speed=PAGE_SPEED)
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=exe, headless=True,
                                    args=["--no-sandbox", "--disable-gpu"])
        pg = browser.new_page(viewport={"width": 1100, "height": 900})
        errors: list[str] = []
        pg.on("pageerror", lambda e: errors.append(str(e)))
        pg.on("request", lambda r: errors.append(f"request {r.url}")
              if not r.url.startswith(("file:", "data:")) else None)
        pg.goto(path.as_uri())
        pg.wait_for_function("window.replayReady === true", timeout=15000)
        yield pg, errors
        browser.close()


def _seek(pg, t: float) -> None:
    pg.locator("#time").evaluate(
        "(el, t) => { el.value = String(t); el.dispatchEvent(new Event('input')); }", t)


def test_page_loads_without_errors_or_network(page) -> None:
    """The page draws its first frame from the file system with no script error and no request."""
    pg, errors = page
    assert errors == []
    assert pg.evaluate("window.replay.state.frames") >= 1


def test_page_starts_at_the_speed_asked_for(page) -> None:
    """``--speed`` sets the page's starting speed, added to the selector when it is not listed."""
    pg, _ = page
    assert pg.evaluate("window.replay.state.speed") == PAGE_SPEED
    assert pg.input_value("#speed") == "20"
    assert pg.locator("#speed option:checked").text_content() == "20x"
    pg.select_option("#speed", "5")
    assert pg.evaluate("window.replay.state.speed") == 5


def test_play_advances_time_and_pause_stops_it(page) -> None:
    """Pressing play moves the clock and the slider; pressing it again pauses."""
    pg, _ = page
    _seek(pg, 0.0)
    pg.click("#play")
    pg.wait_for_function("window.replay.state.t > 1.0", timeout=10000)
    pg.click("#play")
    t1 = pg.evaluate("window.replay.state.t")
    assert not pg.evaluate("window.replay.state.playing")
    pg.wait_for_timeout(300)
    assert pg.evaluate("window.replay.state.t") == t1
    assert float(pg.input_value("#time")) == pytest.approx(t1)
    # JavaScript's toFixed rounds a half up (1.25 -> "1.3"), Python's format to even
    shown = pg.evaluate(f"({t1!r}).toFixed(1)")
    assert pg.text_content("#clock") == f"t = {shown} s"


def _wire_bot(pg, t: float) -> tuple[dict, float, float]:
    """Seek to ``t``; the wire bot's record and its page coordinates."""
    rec = load(_tmp_run())
    _seek(pg, t)
    bot = rec.bot_at(fx.WIRE_BOT, t)
    c, r = Viewport(rec.world.width, rec.world.height).px(bot["x"], bot["y"])
    box = pg.locator("#view").bounding_box()
    return bot, box["x"] + int(c), box["y"] + int(r)


def test_readout_of_a_bot_matches_the_records(page) -> None:
    """After moving the slider to t, hovering the wire bot reads out what the records say."""
    pg, _ = page
    t = 12.0
    bot, x, y = _wire_bot(pg, t)
    pg.mouse.move(x, y)
    pg.wait_for_function("document.getElementById('readout').dataset.bot === '1'", timeout=5000)
    data = pg.locator("#readout").evaluate("(el) => ({...el.dataset})")
    assert int(data["swarm"]) == bot["swarm"] == 3
    assert int(data["state"]) == bot["state"] and int(data["action"]) == bot["action"]
    assert float(data["charge"]) == pytest.approx(bot["charge"], abs=0.005)
    assert float(data["t"]) == pytest.approx(t)
    text = pg.text_content("#readout")
    assert "bot 1 · swarm 3 (leader)" in text and "action 3 search" in text and "wire" in text
    # moving the slider keeps the readout on the same bot, at the new time
    _seek(pg, 40.0)
    data = pg.locator("#readout").evaluate("(el) => ({...el.dataset})")
    assert data["t"] == "40" and data["bot"] == "1" and int(data["swarm"]) == 3


def test_click_tracks_the_swarm_and_screenshot_is_not_blank(page) -> None:
    """Clicking a bot selects its swarm's track; the canvas shows the swarm colour at the bot."""
    pg, _ = page
    from PIL import Image

    _, x, y = _wire_bot(pg, 12.0)
    pg.mouse.click(x, y)
    assert pg.input_value("#track") == "3"
    box = pg.locator("#view").bounding_box()
    c, r = int(x - box["x"]), int(y - box["y"])
    shot = np.asarray(Image.open(io.BytesIO(pg.locator("#view").screenshot())).convert("RGB"))
    assert shot.shape[:2] == (720, 960)
    assert shot.std() > 10 and len(np.unique(shot.reshape(-1, 3), axis=0)) > 50
    assert np.abs(shot[r, c].astype(int) - np.array(swarm_colour(3))).max() <= 8


_RUN: list[Path] = []


def _tmp_run() -> Path:
    if not _RUN:
        import tempfile

        _RUN.append(fx.write_run(Path(tempfile.mkdtemp(prefix="ecosim-replay-")) / "run"))
    return _RUN[0]
