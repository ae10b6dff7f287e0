"""A real `ecosim run`: events readable by pandas, DuckDB and polars, summary.png, then replay."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import cv2
import duckdb
import pandas as pd
import polars as pl
import pyarrow.parquet as pq
import pytest

from ecosim.replay import load

ROOT = Path(__file__).resolve().parents[2]
pytestmark = pytest.mark.slow


def _ecosim(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "ecosim", *args], capture_output=True,
                          text=True, timeout=600, check=False)


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("runs")
    p = _ecosim("run", str(ROOT / "scenarios" / "storm.yaml"), "--duration", "40", "--out",
                str(out), "-q")
    assert p.returncode == 0, p.stderr
    (d,) = list(out.iterdir())
    return d


def test_events_read_by_pandas_duckdb_polars(run_dir: Path) -> None:
    """events.parquet and trajectories.parquet open in all three, with the same counts."""
    ev = run_dir / "events.parquet"
    n_pd = pd.read_parquet(ev)["kind"].value_counts().sort_index()
    n_duck = duckdb.sql(f"SELECT kind, count(*) AS n FROM '{ev}' GROUP BY kind ORDER BY kind").df()
    n_pl = pl.read_parquet(ev).group_by("kind").len().sort("kind")
    assert n_pd.tolist() == n_duck["n"].tolist() == n_pl["len"].to_list()
    assert {"storm_start", "episode_end", "swarm_formed", "inspection"} <= set(n_pd.index)
    tr = run_dir / "trajectories.parquet"
    leaders = duckdb.sql(f"SELECT t, swarm, sum(leader::INT) AS k FROM '{tr}' "
                         "WHERE swarm IS NOT NULL GROUP BY t, swarm").df()
    assert (leaders["k"] == 1).all()
    assert pl.read_parquet(tr).filter(pl.col("kind") == "bot")["charge"].null_count() == 0


def test_summary_png_written(run_dir: Path) -> None:
    """`ecosim run` drew RUN/summary.png (a real PNG of a sensible size)."""
    img = cv2.imread(str(run_dir / "summary.png"))
    assert img is not None and img.shape[0] > 400 and img.shape[1] > 800 and img.std() > 10


def test_no_plots(tmp_path: Path) -> None:
    """--no-plots: no summary.png."""
    p = _ecosim("run", str(ROOT / "scenarios" / "calm.yaml"), "--duration", "4", "--out",
                str(tmp_path), "-q", "--no-plots")
    assert p.returncode == 0, p.stderr
    (d,) = list(tmp_path.iterdir())
    assert not (d / "summary.png").exists() and (d / "events.parquet").exists()


def test_replay_of_a_real_run(run_dir: Path, tmp_path: Path) -> None:
    """`ecosim replay` of the run: the mp4 has the frames asked for; the page is written."""
    p = _ecosim("replay", str(run_dir), "--video", str(tmp_path / "r.mp4"), "--html",
                str(tmp_path / "r.html"), "--from", "5", "--to", "25", "--fps", "10",
                "--speed", "4")
    assert p.returncode == 0, p.stderr
    cap = cv2.VideoCapture(str(tmp_path / "r.mp4"))
    assert int(cap.get(cv2.CAP_PROP_FRAME_COUNT)) == 51
    cap.release()
    assert (tmp_path / "r.html").stat().st_size < 5e6
    rec = load(run_dir)
    assert rec.has_events and not rec.notes and rec.end == pytest.approx(39.0)
    assert pq.read_table(run_dir / "events.parquet").num_rows == len(rec.ev_t)


def test_page_of_a_real_run_in_chromium(run_dir: Path, tmp_path: Path) -> None:
    """The page of a real storm run loads in headless Chromium with no script error, and its
    readout of a bot agrees with the trajectory."""
    from test_replay_browser import _chromium

    exe = _chromium()
    from playwright.sync_api import sync_playwright

    from ecosim.replay import Viewport, write_html

    rec = load(run_dir)
    page = tmp_path / "p.html"
    write_html(rec, page)
    t = 20.0
    r = rec.rows_at(t)
    bots = [i for i in range(r.start, r.stop) if rec.kind[i] == 0 and rec.swarm[i] >= 0]
    v = Viewport(rec.world.width, rec.world.height)
    cs, rs = v.px(rec.x[r], rec.y[r])
    # a swarm member with no other body within 12 px (the readout picks the nearest)
    pick = next(i for i in bots if sorted(((cs - cs[i - r.start]) ** 2 + (rs - rs[i - r.start])
                                           ** 2).tolist())[1] > 144)
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=exe, args=["--no-sandbox", "--disable-gpu"])
        pg = browser.new_page(viewport={"width": 1100, "height": 900})
        errors: list[str] = []
        pg.on("pageerror", lambda e: errors.append(str(e)))
        pg.goto(page.as_uri())
        pg.wait_for_function("window.replayReady === true", timeout=15000)
        pg.locator("#time").evaluate(
            "(el, t) => { el.value = String(t); el.dispatchEvent(new Event('input')); }", t)
        box = pg.locator("#view").bounding_box()
        pg.mouse.move(box["x"] + float(cs[pick - r.start]), box["y"] + float(rs[pick - r.start]))
        pg.wait_for_function(f"document.getElementById('readout').dataset.bot === "
                             f"'{int(rec.ids[pick])}'", timeout=5000)
        data = pg.locator("#readout").evaluate("(el) => ({...el.dataset})")
        browser.close()
    assert errors == []
    assert int(data["swarm"]) == rec.swarm[pick] and int(data["state"]) == rec.state[pick]
    assert int(data["action"]) == rec.action[pick]
    assert float(data["charge"]) == pytest.approx(float(rec.charge[pick]), abs=0.005)
