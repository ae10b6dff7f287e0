"""``ecosim replay RUN_DIR``: a run as a video (.mp4/.gif) and as a self-contained web page.

Without ``--video`` or ``--html`` it writes ``RUN_DIR/replay.html``.  Problems (no such
run, no trajectory, ``--from`` after ``--to``, an output that cannot be written) are one
line on stderr and exit status 2; an interrupted run or one from before events were
recorded replays what it has, with a note.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path
from typing import Annotated

import typer

__all__ = ["register", "replay"]

DEFAULT_PAGE = "replay.html"


def replay(
    run_dir: Annotated[Path, typer.Argument(help="A run directory written by `ecosim run`.")],
    video: Annotated[Path | None, typer.Option(
        help="Write a video: FILE.mp4 (OpenCV) or FILE.gif (Pillow).")] = None,
    html: Annotated[Path | None, typer.Option(
        help="Write one self-contained HTML page (default: RUN_DIR/replay.html when no "
             "--video is given).")] = None,
    speed: Annotated[float, typer.Option(
        help="Simulated seconds per second of video, and the page's starting speed (> 0).")
    ] = 10.0,
    start: Annotated[float | None, typer.Option(
        "--from", help="Start at this simulated time (s; default: the first sample).")] = None,
    stop: Annotated[float | None, typer.Option(
        "--to", help="End at this simulated time (s; default: the last sample).")] = None,
    fps: Annotated[float, typer.Option(help="Video frames per second (> 0).")] = 20.0,
    summary: Annotated[Path | None, typer.Option(
        help="Also draw the run's summary picture to this PNG file.")] = None,
) -> None:
    """Replay a run: video and/or an HTML page drawn from its trajectory and events."""
    from ecosim.replay import (  # OpenCV and the drawing code only for this command
        ReplayError,
        load,
        write_html,
        write_summary,
        write_video,
    )

    for name, value in (("--speed", speed), ("--fps", fps)):
        if not value > 0 or value == float("inf"):
            raise ReplayError(f"{name} must be a positive number (got {value:g})")
    if start is not None and stop is not None and start > stop:
        raise ReplayError(f"--from {start:g} is after --to {stop:g}")
    t0 = time.perf_counter()
    rec = load(run_dir)
    for note in rec.notes:
        print(f"note: {note}", file=sys.stderr)
    lo = rec.start if start is None else start
    hi = rec.end if stop is None else stop
    if lo > rec.end:
        raise ReplayError(f"--from {lo:g} is after the end of the records ({rec.end:g} s)")
    if hi < rec.start:
        raise ReplayError(f"--to {hi:g} is before the first sample ({rec.start:g} s)")
    hi = min(hi, rec.end) if stop is None else hi
    if html is None and video is None:
        html = run_dir / DEFAULT_PAGE
    if video is not None:
        n = write_video(rec, video, fps=fps, speed=speed, start=lo, stop=hi)
        print(f"video: {video} ({n} frames, {n / fps:.1f} s at {fps:g} fps, "
              f"{speed:g} sim s per s)")
    if html is not None:
        size = write_html(rec, html, start=lo, stop=hi, speed=speed)
        print(f"page: {html} ({size / 1e6:.2f} MB; open it in a browser)")
    if summary is not None:
        print(f"summary: {write_summary(run_dir, summary)}")
    print(f"replayed {lo:g}-{hi:g} s of {run_dir} in {time.perf_counter() - t0:.1f} s",
          file=sys.stderr)


def register(app: typer.Typer) -> None:
    """Add ``replay`` to the ``ecosim`` command."""
    app.command("replay")(replay)
