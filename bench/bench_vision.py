"""Benchmarks of the tracker (issue 4): motion pipeline speed, real-time lateness, learning.

Run from the repository root::

    python bench/bench_vision.py                      # everything (about 5-10 minutes)
    python bench/bench_vision.py --only motion        # the pipeline only (seconds)
    python bench/bench_vision.py --only lateness --lateness-seconds 30 --hog 0 1
    python bench/bench_vision.py --only learning --seeds 5 --methods irc toe

1. Motion pipeline (difference, threshold, count, centroid) in frames per second on one
   core (``cv2.setNumThreads(1)``), ``vision.motion.MotionDetector`` against two baselines
   measured in the same run: the plain OpenCV pipeline (absdiff + transform + threshold +
   countNonZero + moments) and a numpy one.  Best and median of repeats, and the ratios.
2. Lateness of the 30 Hz real-time loop: the tracker spawned in its own process
   (``vision.spawn_tracker``), lateness mean / p99 / max and missed deadlines from its
   manifest, with the load average before and after (the machine may be shared), beside
   0 or more CPU-bound processes (``--hog 0 1``: each run alone and beside one hog), with
   the default scheduling (SCHED_FIFO where permitted) and, with ``--scheduler-off``,
   plain time-sharing.
3. Learning: mean Eq. 21 reward over the last half of 5-minute runs (synthetic rig,
   faster than real time), each method against ``random`` on the same seeds; the paired
   difference per seed, its mean and standard deviation.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import cv2
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from vision.motion import MotionDetector


# -- 1. motion pipeline ----------------------------------------------------------------------
def _frames(w: int, h: int, n: int = 8) -> list[np.ndarray]:
    from vision.rig import Rig, RigSpec

    rig = Rig(RigSpec(width=w, height=h), rng=np.random.default_rng(0))
    return [rig.render(k / 30, 0.0) for k in range(n)]


def _plain_cv(w: int, h: int, thr: float = 20.0):
    M = np.full((1, 3), 1 / 3, np.float32)
    d = np.empty((h, w, 3), np.uint8)
    j = np.empty((h, w), np.uint8)
    jt = np.empty((h, w), np.uint8)

    def f(a, b):
        cv2.absdiff(a, b, d)
        cv2.transform(d, M, j)  # Eq. 19 as a colour transform
        cv2.threshold(j, thr, 0, cv2.THRESH_TOZERO, jt)
        n = cv2.countNonZero(jt)
        m = cv2.moments(jt)
        return n, (m["m10"] / m["m00"] if m["m00"] else float("nan"))

    return f


def _numpy(w: int, h: int, thr: float = 20.0):
    xs = np.arange(w, dtype=np.float64)

    def f(a, b):
        j = np.abs(a.astype(np.int16) - b.astype(np.int16)).sum(axis=2) / 3.0
        jt = np.where(j > thr, j, 0.0)
        n = int(np.count_nonzero(jt))
        s = jt.sum()
        return n, ((jt.sum(axis=0) * xs).sum() / s if s else float("nan"))

    return f


def bench_motion(chunks: int, per_chunk: int = 20) -> dict:
    """Frames/s of the three pipelines, timed in short interleaved chunks.

    The machine is shared: interleaving makes a burst of load hit all three alike, and the
    best chunk estimates the unloaded speed; the median chunk is reported beside it.
    """
    cv2.setNumThreads(1)
    out = {}
    for w, h in ((352, 288), (640, 480)):
        frames = _frames(w, h)
        det = MotionDetector(w, h)
        pipes = {"vision": det.measure, "plain_opencv": _plain_cv(w, h), "numpy": _numpy(w, h)}
        times: dict[str, list[float]] = {name: [] for name in pipes}
        n = len(frames)
        for c in range(chunks):
            for name, fn in pipes.items():
                k = per_chunk if name != "numpy" else max(per_chunk // 8, 1)
                t0 = time.perf_counter()
                for i in range(k):
                    fn(frames[(c + i) % n], frames[(c + i + 1) % n])
                times[name].append((time.perf_counter() - t0) / k)
        row = {
            name: {"best": 1 / min(v), "median": 1 / statistics.median(v)}
            for name, v in times.items()
        }
        for stat in ("best", "median"):
            row[f"ratio_vs_plain_opencv_{stat}"] = row["vision"][stat] / row["plain_opencv"][stat]
            row[f"ratio_vs_numpy_{stat}"] = row["vision"][stat] / row["numpy"][stat]
        out[f"{w}x{h}"] = row
    return out


# -- 2. real-time lateness -------------------------------------------------------------------
def _hog(stop) -> None:
    """A CPU-bound process (pure Python arithmetic) until ``stop`` is set."""
    x = 0
    while not stop.is_set():
        for i in range(100_000):
            x = (x * 31 + i) % 1_000_003


def bench_lateness(
    seconds: float, runs: int, priority: int | None, hogs: list[int], off: bool = False
) -> list[dict]:
    """Real-time runs of the spawned tracker: the config's default scheduling (SCHED_FIFO
    where permitted), ``priority`` if given, and with ``off`` the plain time-sharing
    scheduler (``realtime_priority: 0``); each beside 0 or more CPU hogs (``hogs``),
    interleaved run by run."""
    import multiprocessing as mp

    import vision
    from learning.records import read_manifest

    ctx = mp.get_context("spawn")
    prios: list[int | None] = [None] + ([priority] if priority else []) + ([0] if off else [])
    out = []
    for k in range(runs):
        for n_hog in hogs:
            for prio in prios:
                stop = ctx.Event()
                procs = [ctx.Process(target=_hog, args=(stop,), daemon=True) for _ in range(n_hog)]
                for p in procs:
                    p.start()
                try:
                    with tempfile.TemporaryDirectory() as d:
                        load0 = os.getloadavg()
                        section = {"method": "random"}
                        if prio is not None:
                            section["realtime_priority"] = prio
                        h = vision.spawn_tracker(section, d, duration=seconds, seed=k + 1)
                        status = h.wait()
                        m = read_manifest(d)
                finally:
                    stop.set()
                    for p in procs:
                        p.join(5)
                out.append(
                    {
                        "status": status,
                        "scheduler": m.get("scheduler"),
                        "hogs": n_hog,
                        **m["lateness"],
                        "load_before": load0,
                        "load_after": os.getloadavg(),
                    }
                )
    return out


# -- 3. learning against random --------------------------------------------------------------
def _one(args: tuple[str, int, float]) -> tuple[str, int, dict]:
    from vision.tracker import run_tracker

    method, seed, duration = args
    with tempfile.TemporaryDirectory() as d:
        s = run_tracker(
            {"method": method}, d, faster_than_real_time=True, duration=duration, seed=seed
        )
    return method, seed, s


def bench_learning(methods: list[str], seeds: int, duration: float, jobs: int) -> dict:
    """Each method and ``random`` on seeds 1..seeds; paired differences of the last-half reward.

    A run that observed no reward in its last half (the target lost for good) counts as 0,
    the Eq. 21 reward of a target at the edge of the view; such runs are counted.
    """
    tasks = [(m, s, duration) for s in range(1, seeds + 1) for m in ["random", *methods]]
    res: dict[str, dict[int, dict]] = {}
    t0 = time.perf_counter()
    with ProcessPoolExecutor(jobs) as ex:
        for m, s, summary in ex.map(_one, tasks):
            res.setdefault(m, {})[s] = summary
    out = {
        "duration_s": duration,
        "seeds": seeds,
        "wall_s": time.perf_counter() - t0,
        "methods": {},
    }

    def last(m: str) -> np.ndarray:
        return np.array([res[m][s]["mean_reward_last_half"] for s in sorted(res[m])], float)

    base = np.nan_to_num(last("random"), nan=0.0)
    for m in ["random", *methods]:
        raw = last(m)
        v = np.nan_to_num(raw, nan=0.0)
        truth = [res[m][s]["truth_mean_reward"] for s in sorted(res[m])]
        row = {
            "last_half_reward": v.tolist(),
            "mean": float(v.mean()),
            "runs_without_reward": int(np.isnan(raw).sum()),
            "truth_mean_reward": float(np.mean(truth)),
        }
        if m != "random":
            diff = v - base
            row["diff_vs_random"] = diff.tolist()
            row["diff_mean"] = float(diff.mean())
            row["diff_sd"] = float(diff.std(ddof=1)) if diff.size > 1 else float("nan")
            row["seeds_better"] = int((diff > 0).sum())
        out["methods"][m] = row
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--only", choices=["motion", "lateness", "learning"], action="append")
    ap.add_argument("--chunks", type=int, default=300, help="interleaved timing chunks per size")
    ap.add_argument("--lateness-seconds", type=float, default=20.0)
    ap.add_argument("--lateness-runs", type=int, default=2)
    ap.add_argument(
        "--realtime-priority",
        type=int,
        default=0,
        help="also measure with SCHED_FIFO at this priority (default 0: skip)",
    )
    ap.add_argument(
        "--hog",
        type=int,
        nargs="+",
        default=[0, 1],
        help="lateness beside this many CPU-bound processes (each count a run; default 0 1)",
    )
    ap.add_argument(
        "--scheduler-off", action="store_true",
        help="also measure with realtime_priority 0 (plain time-sharing, no priority change)",
    )
    ap.add_argument("--methods", nargs="+", default=["irc", "toe"])
    ap.add_argument("--seeds", type=int, default=5)
    ap.add_argument("--duration", type=float, default=300.0)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--json", type=Path, help="also write the results here")
    a = ap.parse_args()
    parts = a.only or ["motion", "lateness", "learning"]
    results: dict = {"cpus": os.cpu_count(), "load_start": os.getloadavg()}
    if "motion" in parts:
        r = results["motion"] = bench_motion(a.chunks)
        print("motion pipeline, frames/s on one core: best chunk (median chunk)")
        for size, row in r.items():
            print(
                f"  {size}: vision {row['vision']['best']:6.0f} ({row['vision']['median']:.0f})"
                f"   plain OpenCV {row['plain_opencv']['best']:6.0f}"
                f" ({row['plain_opencv']['median']:.0f})"
                f"   numpy {row['numpy']['best']:5.0f} ({row['numpy']['median']:.0f})"
                f"   ratio vs OpenCV {row['ratio_vs_plain_opencv_best']:.2f}"
                f" ({row['ratio_vs_plain_opencv_median']:.2f}),"
                f" vs numpy {row['ratio_vs_numpy_best']:.1f}"
            )
    if "lateness" in parts:
        r = results["lateness"] = bench_lateness(
            a.lateness_seconds, a.lateness_runs, a.realtime_priority or None, a.hog,
            a.scheduler_off,
        )
        print(f"real-time loop at 30 Hz, {a.lateness_seconds:.0f} s per run")
        for k, row in enumerate(r):
            print(
                f"  run {k + 1} [{row['scheduler']}; {row['hogs']} CPU hog(s)]: {row['status']}: "
                f"lateness mean {row['mean_ms']:.2f} ms, p99 "
                f"{row['p99_ms']:.2f} ms, max {row['max_ms']:.2f} ms,"
                f" missed {row['missed_deadlines']}/{row['ticks']};"
                f" load avg {row['load_before'][0]:.2f} -> {row['load_after'][0]:.2f}"
            )
    if "learning" in parts:
        r = results["learning"] = bench_learning(a.methods, a.seeds, a.duration, a.jobs)
        print(
            f"learning: mean Eq. 21 reward, last half of {a.duration:.0f} s, seeds 1..{a.seeds} "
            f"({r['wall_s']:.0f} s wall)"
        )
        for m, row in r["methods"].items():
            line = (
                f"  {m:8s} mean {row['mean']:.3f}  per seed "
                + " ".join(f"{x:.3f}" for x in row["last_half_reward"])
                + f"  (ground truth {row['truth_mean_reward']:.3f}; "
                f"{row['runs_without_reward']} runs lost the target)"
            )
            if "diff_mean" in row:
                line += (
                    f"  vs random {row['diff_mean']:+.3f} +- {row['diff_sd']:.3f} (sd), "
                    f"better on {row['seeds_better']}/{a.seeds} seeds"
                )
            print(line)
    results["load_end"] = os.getloadavg()
    print(
        f"load average {results['load_start'][0]:.2f} -> {results['load_end'][0]:.2f} on "
        f"{results['cpus']} cpus"
    )
    if a.json:
        a.json.write_text(json.dumps(results, indent=2))


if __name__ == "__main__":
    main()
