"""``ecosim track``: the camera tracker (§8-10) in its own process, with a live progress line."""

from __future__ import annotations

import math
import queue
import signal
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

import typer

from ecosim import usercode
from ecosim.cli.run import SetOption
from ecosim.errors import ScenarioError
from ecosim.scenario import read_text
from ecosim.scenario.overrides import load_with_overrides
from learning.records import new_run_dir

if TYPE_CHECKING:  # the tracker's modules (OpenCV, pyserial) load only for this command
    from vision.config import TrackerScenario
    from vision.process import TrackerProcess

__all__ = ["register", "track"]

EXIT_STATUS = {"complete": 0, "failed": 1, "interrupted": 130}


def _line(p: dict[str, Any]) -> str:
    mr = p.get("mean_reward", math.nan)
    return (
        f"t {p['t']:6.1f}/{p['duration']:.0f} s  frames {p['frames']}  motion {p['motion_frames']}"
        f"  decisions {p['decisions']}  episodes {p['episodes']}  mean reward "
        f"{'n/a' if math.isnan(mr) else f'{mr:.3f}'}"
    )


def _fmt(v: Any, spec: str = ".3f") -> str:
    return "n/a" if v is None or (isinstance(v, float) and math.isnan(v)) else format(v, spec)


def summary_text(s: dict[str, Any]) -> str:
    """The end-of-run summary printed by ``ecosim track``."""
    rows = [
        ("frames", str(s["frames"])),
        ("motion frames", f"{s['motion_frames']} (camera moving in {s['camera_moving_frames']})"),
        ("decisions", str(s["decisions"])),
        ("episodes", str(s["episodes"])),
        (
            "mean reward",
            f"{_fmt(s['mean_reward'])} (Eq. 21; last half {_fmt(s['mean_reward_last_half'])})",
        ),
        (
            "time on target",
            f"{_fmt(100 * s['time_on_target'], '.1f')} % of frames with the target seen",
        ),
    ]
    if s.get("truth_in_view") is not None:
        rows.append(
            (
                "ground truth",
                f"target in view {100 * s['truth_in_view']:.1f} %, "
                f"mean Eq. 21 of its true position {s['truth_mean_reward']:.3f}",
            )
        )
    lat = s.get("lateness")
    if lat:
        rows.append(
            (
                "loop lateness",
                f"mean {lat['mean_ms']:.2f} ms, p99 {lat['p99_ms']:.2f} ms, "
                f"max {lat['max_ms']:.2f} ms, {lat['missed_deadlines']} missed deadlines "
                f"(load {lat['loadavg_start'][0]:.2f})",
            )
        )
    rows.append(("files", f"{s['run_dir']}/  (manifest.json, ethograms/)"))
    if s.get("record"):
        rows.append(("video", f"{s['record']['file']} ({s['record']['frames']} frames)"))
    head = f"track {s['status']}: method {s['method']}, seed {s['seed']}"
    if s.get("reason"):
        head += f": {s['reason']}"
    width = max(len(k) for k, _ in rows)
    return "\n".join([head, *(f"  {k:<{width}}  {v}" for k, v in rows)])


def track(
    file: Annotated[Path, typer.Argument(help="Scenario YAML with a `vision:` section.")],
    camera: Annotated[
        str | None,
        typer.Option(help="synthetic | file:PATH | device:N (overrides vision.camera.source)."),
    ] = None,
    servo: Annotated[
        str | None,
        typer.Option(
            help="emulated | a serial port or pyserial URL (overrides vision.servo.port)."
        ),
    ] = None,
    method: Annotated[
        str | None, typer.Option(
            help="Learning method: a name learning.make knows, an installed "
                 "ecosim.controllers entry point, or module:Class.")
    ] = None,
    duration: Annotated[float | None, typer.Option(help="Seconds to track (> 0).")] = None,
    faster_than_real_time: Annotated[
        bool,
        typer.Option(
            "--faster-than-real-time",
            help="Plain SimPy Environment (synthetic rig, emulated servo).",
        ),
    ] = False,
    out: Annotated[Path, typer.Option(help="Parent folder of the run directory.")] = Path("runs"),
    seed: Annotated[int | None, typer.Option(min=0, help="Override the scenario's seed.")] = None,
    quiet: Annotated[bool, typer.Option("--quiet", "-q", help="No live progress line.")] = False,
    record: Annotated[Path | None, typer.Option(
        help="Write the camera frames to FILE.mp4 with the motion image, centroid, "
             "direction and servo angle drawn over them.")] = None,
    sets: SetOption = None,
) -> None:
    """Track the metronome (or any moving target) with a camera on a servo, learning as it goes."""
    from vision.config import with_options
    from vision.process import check_start, spawn_tracker

    usercode.add_search_paths(file)
    sc = _load(file, sets)
    cfg = with_options(sc.vision, camera=camera, servo=servo, method=method, duration=duration)
    check_start(cfg, faster_than_real_time=faster_than_real_time, record=record)
    seed_ = sc.seed if seed is None else seed
    run_dir = new_run_dir(out, f"{sc.name}-track-seed{seed_}", fallback="tracker")
    handle = spawn_tracker(
        cfg.model_dump(),
        run_dir,
        duration=cfg.duration,
        seed=seed_,
        faster_than_real_time=faster_than_real_time,
        scenario=sc.name,
        scenario_text=read_text(file),
        progress=True,
        record=record,
    )
    final, status = _follow(handle, live=not quiet and sys.stderr.isatty())
    _finish(final or handle.final, status, run_dir)


def _load(file: Path, sets: list[str] | None) -> TrackerScenario:
    """The scenario with its ``--set`` overrides; its problems printed, exit status 2."""
    from vision.config import TrackerScenario

    try:
        return load_with_overrides(file, TrackerScenario, sets or ())
    except ScenarioError as exc:
        for line in exc.problems:
            print(line, file=sys.stderr)
        raise typer.Exit(2) from None


def _follow(handle: TrackerProcess, *, live: bool) -> tuple[dict[str, Any] | None, str]:
    """Show the tracker's progress until it ends: (its final summary or None, its status).

    Ctrl-C or SIGTERM stops the tracker (servo to neutral); a second one stops waiting.
    """

    def _terminate(signum: int, frame: Any) -> None:  # SIGTERM as Ctrl-C: stop the tracker
        raise KeyboardInterrupt

    final: dict[str, Any] | None = None
    previous = signal.signal(signal.SIGTERM, _terminate)
    try:
        try:
            final = _progress_until_final(handle, live)
        except KeyboardInterrupt:
            handle.stop()
        if live:
            print(file=sys.stderr)
        status = handle.wait()
    except KeyboardInterrupt:  # a second signal: the tracker is stopped, not waited for
        handle.stop(timeout=2.0)
        status = handle.wait(0)
    finally:
        signal.signal(signal.SIGTERM, previous)
    return final, status


def _progress_until_final(handle: TrackerProcess, live: bool) -> dict[str, Any] | None:
    """Progress lines (when ``live``) until the final summary comes or the process ends."""
    while True:
        try:
            p = handle.progress.get(timeout=0.2)
        except queue.Empty:
            if not handle.alive():
                return None
            continue
        if p.get("final"):
            return p
        if live:
            print("\r" + _line(p), end="", file=sys.stderr, flush=True)


def _finish(final: dict[str, Any] | None, status: str, run_dir: Path) -> None:
    """Print the summary (from the manifest if the process sent none) and exit with its status."""
    if final is None:
        from learning.records import read_manifest

        final = read_manifest(run_dir).get("summary")
    if final is None:
        print(
            f"error: the tracker process ended without a summary (status {status}); see "
            f"{run_dir}/manifest.json",
            file=sys.stderr,
        )
        raise typer.Exit(1)
    print(summary_text(final))
    if final["status"] == "failed":
        print(f"error: tracking failed: {final['reason']}", file=sys.stderr)
    raise typer.Exit(EXIT_STATUS.get(final["status"], 1))


def register(app: typer.Typer) -> None:
    """Add ``ecosim track`` to the command-line app."""
    app.command("track")(track)
