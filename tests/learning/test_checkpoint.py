"""Checkpoints that cannot run code (issue 11, class 13): JSON header + .npz, no pickle."""

from __future__ import annotations

import os
import pickle
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest

import learning
from learning import CheckpointError, Controller
from learning.checkpoint import PICKLE_FORMAT, read_checkpoint


def _trained(name: str) -> Controller:
    ctl = learning.make(name, seed=1)
    for _ in range(3):
        s: object = 0
        for t in range(10):
            acts = [1, 2, 3] if t % 2 else ["x", ("y", 2)]
            a = ctl.act(s, acts)
            nxt = (t + 1) % 4 if t % 3 else ("pair", t % 2)
            ctl.observe(s, a, float(t % 3) / 2, nxt)
            s = nxt
        ctl.end_episode()
    return ctl


@pytest.mark.parametrize("name", learning.method_names())
def test_every_method_round_trips_without_pickle(name: str, tmp_path: Path) -> None:
    """Labels of every kind (int, str, tuple) and -inf log weights come back exactly."""
    ctl = _trained(name)
    path = tmp_path / "c.npz"
    ctl.save(path)
    with zipfile.ZipFile(path) as z:  # only .npy arrays inside, none of dtype object
        assert sorted(z.namelist())[:2] == ["floats.npy", "header.npy"]
    with np.load(path, allow_pickle=False) as npz:
        assert all(npz[k].dtype != object for k in npz.files)
    back = Controller.load(path, rng=np.random.default_rng(0))
    assert type(back) is type(ctl) and back.params == ctl.params
    assert back.knowledge() == ctl.knowledge()
    assert back.ethogram.episode == ctl.ethogram.episode


class _Evil:
    def __init__(self, marker: Path) -> None:
        self.marker = marker

    def __reduce__(self):
        return (os.system, (f"touch {self.marker}",))


@pytest.mark.slow
def test_a_malicious_pickle_is_never_run(tmp_path: Path) -> None:
    """A pickle whose loading would `touch` a file is refused before it is unpickled."""
    marker = tmp_path / "pwned"
    path = tmp_path / "evil.ckpt"
    path.write_bytes(pickle.dumps({"format": PICKLE_FORMAT, "x": _Evil(marker)}, protocol=4))
    with pytest.raises(CheckpointError, match=r"old pickle checkpoint.*trust=True"):
        Controller.load(path)
    # and in a fresh interpreter, through the public call only
    code = ("import learning, sys\ntry:\n    learning.Controller.load(sys.argv[1])\n"
            "except learning.CheckpointError as e:\n    print(e)\n")
    proc = subprocess.run([sys.executable, "-c", code, str(path)], capture_output=True,
                          text=True, timeout=60, check=True)
    assert str(path) in proc.stdout
    assert not marker.exists()
    pickle.loads(path.read_bytes())  # noqa: S301 - proof that the payload is real
    assert marker.exists()


def test_an_old_pickle_loads_only_when_trusted(tmp_path: Path) -> None:
    """The first format still reads, behind trust=True."""
    ctl = _trained("irc")
    import dataclasses
    old = {"format": PICKLE_FORMAT, "method": "irc", "params": dataclasses.asdict(ctl.params),
           "knowledge": ctl.knowledge(), "episode": ctl.ethogram.episode}
    path = tmp_path / "old.ckpt"
    path.write_bytes(pickle.dumps(old))
    with pytest.raises(CheckpointError):
        Controller.load(path)
    loaded = Controller.load(path, trust=True, rng=np.random.default_rng(0))
    assert loaded.knowledge() == ctl.knowledge()


def _bad_files(tmp_path: Path) -> dict[str, Path]:
    good = tmp_path / "good.npz"
    _trained("mc").save(good)
    raw = good.read_bytes()
    files = {
        "empty": b"",
        "truncated": raw[: len(raw) // 2],
        "random": np.random.default_rng(0).bytes(4096),
        "text": b"hello\n",
    }
    out = {}
    for k, data in files.items():
        out[k] = tmp_path / f"{k}.ckpt"
        out[k].write_bytes(data)
    only_format = tmp_path / "only_format.npz"
    np.savez(only_format, header=np.frombuffer(b'{"format": "ecosim-controller/2"}', np.uint8),
             floats=np.zeros(0))
    out["only format"] = only_format
    pickled = tmp_path / "pickled_format.ckpt"
    pickled.write_bytes(pickle.dumps({"format": PICKLE_FORMAT}))
    out["pickle with only format"] = pickled
    obj = tmp_path / "object.npz"
    np.savez(obj, header=np.array([{"format": 1}], dtype=object))
    out["object array"] = obj
    unknown = tmp_path / "unknown.npz"
    np.savez(unknown, header=np.frombuffer(
        b'{"format": "ecosim-controller/2", "method": "nope", "params": {"d": []}, '
        b'"episode": 0, "labels": [], "knowledge": {}}', np.uint8), floats=np.zeros(0))
    out["unknown method"] = unknown
    out["missing"] = tmp_path / "no-such-file"
    return out


def test_every_bad_file_is_a_learning_error_naming_it(tmp_path: Path) -> None:
    """Empty, truncated, random, text, only a format, object arrays, unknown method, missing."""
    for what, path in _bad_files(tmp_path).items():
        for trust in (False, True):
            with pytest.raises(CheckpointError) as info:
                Controller.load(path, trust=trust)
            assert str(path) in str(info.value), (what, info.value)
            assert isinstance(info.value, learning.EcosimError)


def test_read_checkpoint_is_plain_data(tmp_path: Path) -> None:
    """What read_checkpoint returns is plain dicts, lists and numbers."""
    path = tmp_path / "c.npz"
    _trained("toe").save(path)
    blob = read_checkpoint(path)
    assert blob["method"] == "toe" and isinstance(blob["knowledge"]["Q"], dict)
