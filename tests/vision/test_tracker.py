"""The tracker loop faster than real time: records, reproducibility, learning rules, faults."""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np
import pandas as pd
import pyarrow.parquet as pq

from learning.records import read_manifest
from vision.tracker import Tracker, run_tracker


def _episodes(run_dir: Path) -> list[Path]:
    return sorted((run_dir / "ethograms").glob("episode-*.parquet"))


def test_a_run_writes_one_ethogram_per_episode_and_a_manifest(tmp_path: Path) -> None:
    """Every episode has a Parquet ethogram with the core columns; the manifest is complete."""
    s = run_tracker({"method": "random"}, tmp_path, duration=12, seed=3)
    files = _episodes(tmp_path)
    assert s["status"] == "complete" and len(files) == s["episodes"] >= 3
    table = pq.read_table(files[0])
    assert {"episode", "t", "agent", "s", "a", "p", "r", "d", "r_ref", "x_bar", "pan"} <= set(
        table.column_names
    )
    meta = table.schema.metadata
    assert json.loads(meta[b"method"]) == "random" and json.loads(meta[b"seed"]) == 3
    m = read_manifest(tmp_path)
    assert m["status"] == "complete" and m["counts"]["frames"] == 12 * 30
    assert m["summary"]["decisions"] == s["decisions"] > 0


def test_ethogram_rows_follow_the_action_set(tmp_path: Path) -> None:
    """Each decision adds one row per pan step size, exactly one with d = 1."""
    run_tracker({"method": "random", "actions_deg": [0, 2, 5]}, tmp_path, duration=4, seed=1)
    df = pq.read_table(_episodes(tmp_path)[0]).to_pandas()
    per_step = df.groupby("t")
    assert set(per_step.size()) == {3}
    assert set(per_step["d"].sum()) == {1}
    assert set(df["a"]) == {0, 2, 5}
    assert df["s"].between(0, 351).all()


def test_same_seed_same_run(tmp_path: Path) -> None:
    """A run is fully determined by its configuration and seed."""
    a = run_tracker({"method": "random"}, tmp_path / "a", duration=6, seed=11)
    b = run_tracker({"method": "random"}, tmp_path / "b", duration=6, seed=11)
    c = run_tracker({"method": "random"}, tmp_path / "c", duration=6, seed=12)
    ta = pq.read_table(_episodes(tmp_path / "a")[0]).to_pandas().drop(columns="run")
    tb = pq.read_table(_episodes(tmp_path / "b")[0]).to_pandas().drop(columns="run")
    pd.testing.assert_frame_equal(ta, tb)
    assert a["mean_reward"] == b["mean_reward"]
    assert c["mean_reward"] != a["mean_reward"]


def test_learning_only_when_motion_is_seen_and_the_camera_is_still(tmp_path: Path) -> None:
    """With the metronome stopped there is nothing to learn from: no decisions at all."""
    s = run_tracker({"method": "random", "rig": {"swing_deg": 0.0}}, tmp_path, duration=4, seed=1)
    assert s["status"] == "complete" and s["decisions"] == 0 and s["motion_frames"] == 0


def test_commands_stay_inside_the_clamp(tmp_path: Path) -> None:
    """Huge pan steps are clamped: the emulated controller never receives a pulse outside."""
    cfg = {
        "method": "random",
        "actions_deg": [30.0, 60.0],
        "servo": {"min_us": 1250.0, "max_us": 1700.0},
    }
    tr = Tracker(cfg, tmp_path, seed=2, faster_than_real_time=True)
    tr.run(8)
    sent = [us for _, _, us in tr.emulator.commands]
    assert len(sent) > 5 and min(sent) >= 1250.0 and max(sent) <= 1700.0
    assert {1250.0, 1700.0} <= set(sent)


def test_lost_target_penalty_punishes_losing_it(tmp_path: Path) -> None:
    """§14: with a lost-target penalty, actions that lose the target earn -penalty."""
    cfg = {
        "method": "random",
        "actions_deg": [0.0, 25.0],
        "reward": {"lost_penalty": 0.5, "lost_after_s": 0.3},
    }
    s = run_tracker(cfg, tmp_path, duration=20, seed=4)
    r = np.concatenate([pq.read_table(p).column("r").to_numpy() for p in _episodes(tmp_path)])
    assert s["lost"] > 0 and (r == -0.5).sum() == s["lost"]


def test_exponential_reward_is_used_when_asked(tmp_path: Path) -> None:
    """The exponential reward changes the rewards of the same trajectory."""
    a = run_tracker({"method": "random"}, tmp_path / "a", duration=4, seed=5)
    b = run_tracker(
        {"method": "random", "reward": {"kind": "exponential"}}, tmp_path / "b", duration=4, seed=5
    )
    assert a["decisions"] == b["decisions"] and b["mean_reward"] < a["mean_reward"]


def test_a_learning_method_from_the_registry_runs(tmp_path: Path) -> None:
    """Any name learning.make knows drives the tracker (irc here)."""
    s = run_tracker({"method": "irc", "params": {"beta": 0.5}}, tmp_path, duration=5, seed=1)
    assert s["status"] == "complete" and s["method"] == "irc" and s["decisions"] > 0


def test_file_camera_drives_the_tracker(tmp_path: Path) -> None:
    """A recorded lossless video (HuffYUV) is tracked through file:; its end is a failure."""
    from vision.rig import Rig, RigSpec

    rig = Rig(RigSpec(), rng=np.random.default_rng(1))
    path = tmp_path / "metronome.avi"  # HFYU: lossless and several times faster than FFV1 here
    w = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"HFYU"), 30, (352, 288))
    for k in range(60):
        w.write(rig.render(k / 30, 0.0))
    w.release()
    ok = run_tracker(
        {"method": "random", "camera": {"source": f"file:{path}"}},
        tmp_path / "a",
        duration=2,
        seed=1,
    )
    assert ok["status"] == "complete" and ok["decisions"] > 0
    short = run_tracker(
        {"method": "random", "camera": {"source": f"file:{path}"}},
        tmp_path / "b",
        duration=5,
        seed=1,
    )
    assert (
        short["status"] == "failed"
        and "stopped delivering frames after 60 frames" in short["reason"]
    )


def test_missing_port_fails_the_run_with_the_reason(tmp_path: Path) -> None:
    """A servo port that does not exist: manifest failed, reason names the port."""
    s = run_tracker(
        {"servo": {"port": "/dev/ttyNOPE7"}, "camera": {"source": "synthetic"}},
        tmp_path,
        faster_than_real_time=False,
        duration=1,
        seed=1,
    )
    m = read_manifest(tmp_path)
    assert s["status"] == m["status"] == "failed"
    assert "cannot open servo controller on serial port '/dev/ttyNOPE7'" in m["reason"]


def test_camera_that_stops_keeps_finished_episodes_and_centres_the_servo(tmp_path: Path) -> None:
    """A camera fault mid-run: failed with the reason, episodes kept, servo sent to neutral."""
    tr = Tracker(
        {"method": "random", "rig": {"fail_after_frames": 200}},
        tmp_path,
        seed=1,
        faster_than_real_time=True,
    )
    s = tr.run(20)
    assert s["status"] == "failed" and "stopped delivering frames after 200 frames" in s["reason"]
    assert s["episodes"] >= 1 and len(_episodes(tmp_path)) == s["episodes"]
    assert tr.emulator.commands[-1][2] == 1500.0
    assert read_manifest(tmp_path)["reason"] == s["reason"]


def test_serial_line_that_disconnects_fails_the_run_and_keeps_episodes(tmp_path: Path) -> None:
    """The line pulled at 7 s: failed with the serial error, earlier ethograms kept."""
    s = run_tracker(
        {"method": "random", "servo": {"disconnect_after_s": 7.0}}, tmp_path, duration=20, seed=1
    )
    assert s["status"] == "failed" and "to the servo controller failed" in s["reason"]
    assert s["episodes"] >= 1 and len(_episodes(tmp_path)) == s["episodes"]
    assert read_manifest(tmp_path)["status"] == "failed"


def test_bad_method_fails_with_the_known_names(tmp_path: Path) -> None:
    """An unknown method name is reported with the list of known ones."""
    s = run_tracker({"method": "nope"}, tmp_path, duration=1, seed=1)
    assert s["status"] == "failed" and "unknown learning method 'nope'" in s["reason"]


def test_faster_than_real_time_refuses_real_hardware(tmp_path: Path) -> None:
    """A device camera or real port cannot run faster than real time."""
    s = run_tracker({"servo": {"port": "/dev/ttyUSB0"}}, tmp_path, duration=1, seed=1)
    assert s["status"] == "failed" and "--faster-than-real-time needs" in s["reason"]


def test_search_recentres_when_nothing_can_be_tracked(tmp_path: Path) -> None:
    """After pan steps that throw the target out of view, the camera returns to neutral."""
    tr = Tracker(
        {"method": "random", "actions_deg": [40.0]}, tmp_path, seed=1, faster_than_real_time=True
    )
    s = tr.run(15)
    sent = [us for _, _, us in tr.emulator.commands]
    assert s["searches"] > 0
    neutral_after_edge = [b for a, b in zip(sent, sent[1:]) if a in (1100.0, 1900.0)]
    assert 1500.0 in neutral_after_edge
    assert s["decisions"] > s["searches"]  # tracking resumes after each search
