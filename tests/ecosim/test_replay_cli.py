"""``ecosim replay``: video read back with OpenCV, the page written, and bad input."""

from __future__ import annotations

import itertools
import os
import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest
import replay_fixtures as fx
from PIL import Image

from ecosim.cli import main
from ecosim.replay import load, write_video
from ecosim.replay.style import FRAME


@pytest.fixture
def run_dir(tmp_path: Path) -> Path:
    return fx.write_run(tmp_path / "run")


def test_mp4_read_back_with_opencv(run_dir: Path, tmp_path: Path) -> None:
    """The mp4 has floor(span * fps / speed) + 1 frames of the frame size, and they change."""
    out = tmp_path / "run.mp4"
    n = write_video(load(run_dir), out, fps=10, speed=5, start=10, stop=30)
    assert n == 41
    cap = cv2.VideoCapture(str(out))
    frames = []
    while True:
        ok, f = cap.read()
        if not ok:
            break
        frames.append(f)
    cap.release()
    assert len(frames) == 41
    assert frames[0].shape == (FRAME["height"], FRAME["width"], 3)
    diffs = [np.abs(a.astype(int) - b.astype(int)).mean() for a, b in itertools.pairwise(frames)]
    assert sum(d > 0.05 for d in diffs) >= 10  # the bots move every second of sim time
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]  # no temporaries left


def test_gif_written_with_pillow(run_dir: Path, tmp_path: Path) -> None:
    """A .gif gets the same frames (at half size)."""
    out = tmp_path / "run.gif"
    assert main([ "replay", str(run_dir), "--video", str(out), "--fps", "5", "--speed", "10",
                  "--from", "0", "--to", "20"]) == 0
    with Image.open(out) as im:
        assert im.n_frames == 11
        assert im.size == (FRAME["width"] // 2, FRAME["height"] // 2)


def test_default_is_a_page_beside_the_run(run_dir: Path, capsys) -> None:
    """Without --video/--html the page is RUN/replay.html, self-contained (no http)."""
    assert main(["replay", str(run_dir)]) == 0
    page = run_dir / "replay.html"
    text = page.read_text()
    assert "<canvas" in text and '"cols"' in text
    assert "http://" not in text and "https://" not in text
    assert "page:" in capsys.readouterr().out


def test_from_after_to_is_one_line(run_dir: Path, capsys) -> None:
    """--from after --to: exit 2 and one line naming both."""
    assert main(["replay", str(run_dir), "--from", "30", "--to", "10"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["error: --from 30 is after --to 10"]


def test_run_without_trajectory(tmp_path: Path, capsys) -> None:
    """A run without trajectories.parquet: one line saying so and why."""
    d = fx.write_run(tmp_path / "r", with_trajectory=False)
    assert main(["replay", str(d)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "no trajectories.parquet" in err[0]


def test_not_a_run_dir(tmp_path: Path, capsys) -> None:
    """A folder that is no run, and a path that does not exist: one line each."""
    assert main(["replay", str(tmp_path)]) == 2
    assert "no manifest.json" in capsys.readouterr().err
    assert main(["replay", str(tmp_path / "nope")]) == 2
    assert "no such run directory" in capsys.readouterr().err


def test_older_run_without_events_replays_with_a_note(tmp_path: Path, capsys) -> None:
    """A run from before events: the page is written and a note says what is missing."""
    d = fx.write_run(tmp_path / "r", with_events=False)
    assert main(["replay", str(d)]) == 0
    assert "note: no events.parquet" in capsys.readouterr().err
    assert (d / "replay.html").exists()


def test_interrupted_run_replays_what_it_recorded(tmp_path: Path, capsys) -> None:
    """An interrupted run replays up to its last sample, with a note."""
    d = fx.write_run(tmp_path / "r", status="interrupted", until=20)
    assert main(["replay", str(d), "--html", str(tmp_path / "p.html")]) == 0
    err = capsys.readouterr().err
    assert "note: the run is interrupted" in err and "20 s it recorded" in err


def test_killed_run_replays_with_a_note(tmp_path: Path, capsys) -> None:
    """A run whose manifest still says running (its process was killed): replayed, with a note."""
    d = fx.write_run(tmp_path / "r", status="running", until=10)
    assert main(["replay", str(d)]) == 0
    assert "still going or its process was killed" in capsys.readouterr().err


def test_unwritable_output(run_dir: Path, tmp_path: Path, capsys) -> None:
    """An output in a missing or read-only folder, or a bad suffix: one line, nothing left."""
    assert main(["replay", str(run_dir), "--video", str(tmp_path / "no" / "x.mp4")]) == 2
    assert "no folder" in capsys.readouterr().err
    assert main(["replay", str(run_dir), "--video", str(tmp_path / "x.avi")]) == 2
    assert "must end in .mp4 or .gif" in capsys.readouterr().err
    ro = tmp_path / "ro"
    ro.mkdir()
    os.chmod(ro, 0o500)
    try:  # root ignores the mode: /proc refuses new files even to root
        where = ro if not os.access(ro, os.W_OK) else Path("/proc")
        assert main(["replay", str(run_dir), "--html", str(where / "p.html")]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and "cannot write the page" in err[0]
        assert main(["replay", str(run_dir), "--video", str(where / "v.mp4")]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and "v.mp4" in err[0]
    finally:
        os.chmod(ro, 0o700)


def test_html_into_a_folder_is_refused(run_dir: Path, tmp_path: Path, capsys) -> None:
    """--html naming an existing folder: one line."""
    assert main(["replay", str(run_dir), "--html", str(tmp_path)]) == 2
    assert "it is a folder" in capsys.readouterr().err


@pytest.mark.slow
def test_real_command_no_traceback(run_dir: Path) -> None:
    """The installed `ecosim replay` prints one error line, no traceback, for --from after --to."""
    p = subprocess.run([sys.executable, "-m", "ecosim", "replay", str(run_dir), "--from", "9",
                        "--to", "1"], capture_output=True, text=True, timeout=120, check=False)
    assert p.returncode == 2
    assert "Traceback" not in p.stderr and p.stderr.strip() == "error: --from 9 is after --to 1"
