"""Seeing a run: drawing speed, page size and load time, and what the records cost a run.

Figures (issue 10), each against a baseline measured in the same run:

* replay of storm.yaml's default run (300 s) to MP4: frames per second of drawing on one
  core (OpenCV threads = 1; CPU time of the drawing thread), target >= 200; also the whole
  MP4 write (drawing + encoding) and, as the floor, copying the background alone;
* the HTML page of that run: size (target <= 5 MB) and time from navigation start to the
  first frame drawn (target <= 1 s) in headless Chromium (Debian's ``chromium`` through
  Playwright), median of ``--loads`` loads, beside the load time of an empty page; the
  same for a 1,000-bot 60 s run (storm.yaml with ``bots.count: 1000``);
* what the records (trajectory + events) add to ``ecosim run``: the same run with records
  on and off (``output.trajectory_interval: 0``, ``output.events: false``), interleaved
  ``--repeat`` times; the simulation's wall and CPU time from each run's manifest
  (``timing.wall_s``, ``cpu_s``): the ratio on/off of the medians and of the best runs
  (target <= 1.05; on a shared machine the best-of ratio is the steadier figure).

Usage:  python bench/bench_replay.py [--repeat 5] [--loads 5] [--skip-browser]
The machine may be shared: the load average is printed first; CPU times are printed
beside wall times (on a loaded machine wall time overstates the cost).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import cv2
import yaml

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from ecosim.replay import load, write_html, write_video
from ecosim.replay.draw import Drawer, frame_times

STORM = ROOT / "scenarios" / "storm.yaml"


def _scenario(tmp: Path, name: str, bots: dict | None = None, **output) -> Path:
    d = yaml.safe_load(STORM.read_text())
    d["output"] = {**d.get("output", {}), **output}
    d["bots"].update(bots or {})
    p = tmp / f"{name}.yaml"
    p.write_text(yaml.safe_dump(d))
    return p


def _run(scenario: Path, out: Path, *extra: str) -> tuple[Path, dict]:
    before = set(out.glob("*")) if out.exists() else set()
    subprocess.run([sys.executable, "-m", "ecosim", "run", str(scenario), "--out", str(out),
                    "-q", "--no-plots", *extra], check=True, capture_output=True, text=True)
    (run_dir,) = set(out.glob("*")) - before
    return run_dir, json.loads((run_dir / "manifest.json").read_text())


def bench_drawing(run_dir: Path) -> dict:
    cv2.setNumThreads(1)
    rec = load(run_dir)
    times = frame_times(rec.start, rec.end, 20.0, 10.0)
    d = Drawer(rec)
    d.draw(times[0])  # warm
    c0, w0 = time.thread_time(), time.perf_counter()
    for t in times.tolist():
        d.draw(t)
    draw_cpu, draw_wall = time.thread_time() - c0, time.perf_counter() - w0
    bg = d.backgrounds["background"]
    c0 = time.thread_time()
    for _ in times.tolist():
        bg.copy()
    copy_cpu = time.thread_time() - c0
    with tempfile.TemporaryDirectory() as tmp:
        c0, w0 = time.process_time(), time.perf_counter()
        n = write_video(rec, Path(tmp) / "storm.mp4", fps=20, speed=10)
        mp4_cpu, mp4_wall = time.process_time() - c0, time.perf_counter() - w0
    return {"frames": len(times), "draw_fps_cpu": len(times) / draw_cpu,
            "draw_fps_wall": len(times) / draw_wall, "copy_fps_cpu": len(times) / copy_cpu,
            "mp4_frames": n, "mp4_fps_cpu": n / mp4_cpu, "mp4_fps_wall": n / mp4_wall}


def bench_page(run_dir: Path, loads: int, exe: str) -> dict:
    from playwright.sync_api import sync_playwright

    with tempfile.TemporaryDirectory() as tmp:
        page = Path(tmp) / "replay.html"
        size = write_html(load(run_dir), page)
        blank = Path(tmp) / "blank.html"
        blank.write_text("<!DOCTYPE html><html><body><canvas></canvas><script>"
                         "window.replayFirstFrame = performance.now()</script></body></html>")
        first, base = [], []
        with sync_playwright() as p:
            browser = p.chromium.launch(executable_path=exe, headless=True,
                                        args=["--no-sandbox", "--disable-gpu"])
            for _ in range(loads):
                for target, sink in ((page, first), (blank, base)):
                    pg = browser.new_page()
                    pg.goto(target.as_uri())
                    pg.wait_for_function("window.replayFirstFrame !== undefined", timeout=30000)
                    sink.append(pg.evaluate("window.replayFirstFrame") / 1000.0)
                    pg.close()
            browser.close()
    return {"bytes": size, "first_frame_s": statistics.median(first),
            "first_frame_max_s": max(first), "blank_s": statistics.median(base)}


def bench_records(tmp: Path, repeat: int) -> dict:
    on = _scenario(tmp, "storm-on")
    off = _scenario(tmp, "storm-off", trajectory_interval=0, events=False)
    res: dict[str, list] = {"on": [], "off": []}
    for _ in range(repeat):
        for name, sc in (("on", on), ("off", off)):
            _, m = _run(sc, tmp / "runs")
            res[name].append((m["timing"]["wall_s"], m["timing"]["cpu_s"]))
    med = {k: (statistics.median(w for w, _ in v), statistics.median(c for _, c in v))
           for k, v in res.items()}
    best = {k: (min(w for w, _ in v), min(c for _, c in v)) for k, v in res.items()}
    return {"wall_on": med["on"][0], "wall_off": med["off"][0], "cpu_on": med["on"][1],
            "cpu_off": med["off"][1], "wall_ratio": med["on"][0] / med["off"][0],
            "cpu_ratio": med["on"][1] / med["off"][1],
            "best_wall_ratio": best["on"][0] / best["off"][0],
            "best_cpu_ratio": best["on"][1] / best["off"][1], "runs": res}


def bench_records_share() -> dict:
    """CPU time spent inside the recording code of one in-process storm run, and the run's."""
    from ecosim.scenario import load as load_scenario
    from ecosim.world import Simulation
    from ecosim.world import records as R

    spent = [0.0]
    originals = []

    def timed(cls, name):
        fn = getattr(cls, name)
        originals.append((cls, name, fn))

        def wrapper(*a, **k):
            c0 = time.thread_time()
            try:
                return fn(*a, **k)
            finally:
                spent[0] += time.thread_time() - c0

        setattr(cls, name, wrapper)

    for cls, name in ((R.EventLog, "emit"), (R.EventLog, "take"), (R.TrajectorySampler, "sample"),
                      (R.TrajectorySampler, "decided"), (R.TrajectorySampler, "take")):
        timed(cls, name)
    try:
        sim = Simulation(load_scenario(STORM))
        c0 = time.thread_time()
        sim.run(on_episode=lambda rec: None)
        sim.take_records()
        sim.take_trajectory()
        total = time.thread_time() - c0
    finally:
        for cls, name, fn in originals:
            setattr(cls, name, fn)
    return {"records_cpu": spent[0], "run_cpu": total, "share": spent[0] / total}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--loads", type=int, default=5)
    ap.add_argument("--skip-browser", action="store_true")
    ap.add_argument("--only-records", action="store_true", help="only the records on/off figure")
    args = ap.parse_args()
    print(f"load average {os.getloadavg()}, {os.cpu_count()} cores")
    with tempfile.TemporaryDirectory() as t:
        tmp = Path(t)
        if not args.only_records:
            _figures(tmp, args)
        sh = bench_records_share()
        print(f"recording code's own CPU in one storm.yaml run: {sh['records_cpu']:.3f} s of "
              f"{sh['run_cpu']:.2f} s = {100 * sh['share']:.1f} % (timers around emit, take, "
              f"sample, decided)")
        r = bench_records(tmp, args.repeat)
        print(f"records on/off, storm.yaml 300 s, {args.repeat} interleaved runs each: "
              f"wall {r['wall_on']:.2f} s vs {r['wall_off']:.2f} s = {r['wall_ratio']:.3f}x, "
              f"CPU {r['cpu_on']:.2f} s vs {r['cpu_off']:.2f} s = {r['cpu_ratio']:.3f}x "
              f"(medians); best of each: wall {r['best_wall_ratio']:.3f}x, CPU "
              f"{r['best_cpu_ratio']:.3f}x [<= 1.05]")
    print(f"load average {os.getloadavg()}")


def _figures(tmp: Path, args: argparse.Namespace) -> None:
    storm_dir, _ = _run(STORM, tmp / "default")
    d = bench_drawing(storm_dir)
    print(f"drawing storm.yaml's default run ({d['frames']} frames, 20 fps, 10 sim s/s): "
          f"{d['draw_fps_cpu']:.0f} frames/s of drawing on one core (CPU; wall "
          f"{d['draw_fps_wall']:.0f}) [target >= 200]; background copy alone "
          f"{d['copy_fps_cpu']:.0f}/s; whole MP4 (draw + encode) {d['mp4_fps_cpu']:.0f}/s "
          f"CPU, {d['mp4_fps_wall']:.0f}/s wall")
    exe = os.environ.get("ECOSIM_CHROMIUM", "/usr/bin/chromium")
    if not args.skip_browser and Path(exe).exists():
        big = _scenario(tmp, "storm-1000", bots={"count": 1000})
        big_dir, _ = _run(big, tmp / "big", "--duration", "60")
        for label, run_dir in (("storm.yaml 300 s", storm_dir),
                               ("1,000 bots 60 s", big_dir)):
            p = bench_page(run_dir, args.loads, exe)
            print(f"page of {label}: {p['bytes'] / 1e6:.2f} MB [<= 5]; load to first frame "
                  f"{p['first_frame_s']:.3f} s median, {p['first_frame_max_s']:.3f} s max "
                  f"[<= 1] (empty page {p['blank_s']:.3f} s)")


if __name__ == "__main__":
    main()
