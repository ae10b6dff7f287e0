"""Controller checkpoints in a format that cannot run code: a JSON header and numpy arrays.

A checkpoint is one ``.npz`` file (a zip of ``.npy`` arrays, read with
``allow_pickle=False``) holding:

``header``  the JSON document as bytes: ``format``, ``method``, ``params``, ``episode``,
            ``labels`` (every state and action label used as a key, each tagged with its
            type: ``{"i": 3}``, ``{"s": "x"}``, ``{"t": [...]}`` for a tuple, ...) and
            ``knowledge``: each field as a tree in which a mapping is a list of
            ``[label index, value]`` pairs and a float is an index into ``floats``;
``floats``  every float of the knowledge, float64, so values (``-inf`` log weights
            included) come back bit for bit;
``a<k>``    numeric arrays held in the knowledge, as they are.

Nothing in such a file is executed on reading.  Checkpoints of the first format were
pickles, which run whatever code the file names; they are read only with
``trust=True`` (for files you wrote yourself).  Every file that is not a whole checkpoint
raises :class:`CheckpointError` naming it.
"""

from __future__ import annotations

import io
import json
import pickle
from collections.abc import Hashable, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from learning.errors import EcosimError
from learning.records import atomic_write_bytes

__all__ = ["FORMAT", "PICKLE_FORMAT", "CheckpointError", "read_checkpoint", "write_checkpoint"]

FORMAT = "ecosim-controller/2"
#: the first format: a pickle, read only with ``trust=True``
PICKLE_FORMAT = "ecosim-controller/1"
_KEYS = ("format", "method", "params", "knowledge", "episode")


class CheckpointError(EcosimError, ValueError):
    """A checkpoint file is missing, damaged, of an unknown format or untrusted."""


class _Encoder:
    def __init__(self) -> None:
        self.labels: list[Any] = []
        self._index: dict[Any, int] = {}
        self.floats: list[float] = []
        self.arrays: dict[str, np.ndarray] = {}

    def label(self, key: Hashable, where: str) -> int:
        tagged = _tag_label(key, where)
        text = json.dumps(tagged, sort_keys=True)
        if text not in self._index:
            self._index[text] = len(self.labels)
            self.labels.append(tagged)
        return self._index[text]

    def value(self, v: Any, where: str) -> Any:
        if v is None:
            return None
        if isinstance(v, (bool, np.bool_)):
            return {"b": bool(v)}
        if isinstance(v, (int, np.integer)):
            return {"i": int(v)}
        if isinstance(v, (float, np.floating)):
            self.floats.append(float(v))
            return {"f": len(self.floats) - 1}
        if isinstance(v, str):
            return {"s": v}
        if isinstance(v, Mapping):
            return {"d": [[self.label(k, where), self.value(x, f"{where}[{k!r}]")]
                          for k, x in v.items()]}
        if isinstance(v, (list, tuple)):
            tag = "l" if isinstance(v, list) else "t"
            return {tag: [self.value(x, f"{where}[{i}]") for i, x in enumerate(v)]}
        if isinstance(v, np.ndarray) and v.dtype.kind in "biuf":
            name = f"a{len(self.arrays)}"
            self.arrays[name] = v
            return {"a": name}
        raise CheckpointError(f"{where}: cannot checkpoint a {type(v).__name__} "
                              "(numbers, strings, labels, mappings, lists and numeric arrays only)")


def _tag_label(key: Any, where: str) -> Any:
    if key is None:
        return {"n": None}
    if isinstance(key, (bool, np.bool_)):
        return {"b": bool(key)}
    if isinstance(key, (int, np.integer)):
        return {"i": int(key)}
    if isinstance(key, (float, np.floating)):
        return {"x": float(key).hex()}
    if isinstance(key, str):
        return {"s": key}
    if isinstance(key, tuple):
        return {"t": [_tag_label(k, where) for k in key]}
    raise CheckpointError(f"{where}: a label must be a number, string, bool, None or tuple "
                          f"of those (got a {type(key).__name__})")


def _untag_label(tagged: Any) -> Hashable:
    (tag, v), = tagged.items()
    if tag == "n":
        return None
    if tag == "b":
        return bool(v)
    if tag == "i":
        return int(v)
    if tag == "x":
        return float.fromhex(v)
    if tag == "s":
        return str(v)
    if tag == "t":
        return tuple(_untag_label(k) for k in v)
    raise ValueError(f"unknown label tag {tag!r}")


class _Decoder:
    def __init__(self, labels: list[Any], floats: np.ndarray, arrays: Mapping[str, np.ndarray]):
        self.labels = [_untag_label(t) for t in labels]
        self.floats = floats
        self.arrays = arrays

    def value(self, node: Any) -> Any:
        if node is None:
            return None
        (tag, v), = node.items()
        if tag == "b":
            return bool(v)
        if tag == "i":
            return int(v)
        if tag == "f":
            return float(self.floats[int(v)])
        if tag == "s":
            return str(v)
        if tag == "d":
            return {self.labels[int(k)]: self.value(x) for k, x in v}
        if tag == "l":
            return [self.value(x) for x in v]
        if tag == "t":
            return tuple(self.value(x) for x in v)
        if tag == "a":
            return np.array(self.arrays[str(v)])
        raise ValueError(f"unknown value tag {tag!r}")


def write_checkpoint(path: str | Path, blob: Mapping[str, Any]) -> None:
    """Write ``blob`` (format, method, params, knowledge, episode) to ``path`` atomically."""
    path = Path(path)
    enc = _Encoder()
    knowledge = {f: enc.value(v, f"knowledge.{f}") for f, v in blob["knowledge"].items()}
    header = {"format": FORMAT, "method": blob["method"],
              "params": enc.value(dict(blob["params"]), "params"),
              "episode": int(blob["episode"]), "labels": enc.labels, "knowledge": knowledge}
    text = json.dumps(header, allow_nan=False).encode()
    arrays: dict[str, Any] = {"header": np.frombuffer(text, dtype=np.uint8),
                              "floats": np.asarray(enc.floats, dtype=np.float64), **enc.arrays}
    buf = io.BytesIO()
    np.savez(buf, **arrays)
    atomic_write_bytes(path, buf.getvalue())  # temporary file, fsync, rename


def read_checkpoint(path: str | Path, *, trust: bool = False) -> dict[str, Any]:
    """The checkpoint in ``path`` as a dict with ``method``, ``params``, ``knowledge``, ``episode``.

    Args:
        path: a file written by :func:`write_checkpoint` (or an old pickle with ``trust``).
        trust: also read checkpoints of the old pickle format.  A pickle can run any code
            when it is read: only for files you wrote yourself.

    Raises:
        CheckpointError: naming ``path`` and what is wrong with it.
    """
    path = Path(path)
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise CheckpointError(
            f"{path}: cannot read the checkpoint ({exc.strerror or exc})"
        ) from None
    if raw[:1] == b"\x80":  # a pickle (protocol 2 and later start with PROTO)
        if not trust:
            raise CheckpointError(
                f"{path}: an old pickle checkpoint ({PICKLE_FORMAT}); reading a pickle can run "
                "code, so it is refused: load it with trust=True only if you wrote it, then "
                "save it again in the safe format")
        try:
            blob = pickle.loads(raw)  # noqa: S301 - the caller vouched for the file
        except Exception as exc:  # noqa: BLE001 - any unpickling failure
            raise CheckpointError(f"{path}: not a readable checkpoint "
                                  f"({type(exc).__name__}: {exc})") from None
        return _checked(path, blob, PICKLE_FORMAT)
    if not raw.startswith(b"PK"):
        what = "an empty file" if not raw else "neither an .npz archive nor an old pickle"
        raise CheckpointError(f"{path}: not an ecosim controller checkpoint ({what})")
    try:
        with np.load(io.BytesIO(raw), allow_pickle=False) as npz:
            arrays = {k: npz[k] for k in npz.files}
        header = json.loads(arrays.pop("header").tobytes().decode())
        floats = arrays.pop("floats")
        if not isinstance(header, dict):
            raise ValueError("the header is not a JSON object")
        dec = _Decoder(header.get("labels", []), floats, arrays)
        blob = {k: header[k] for k in ("format", "method", "episode") if k in header}
        if "params" in header:
            blob["params"] = dec.value(header["params"])
        if "knowledge" in header:
            blob["knowledge"] = {f: dec.value(v) for f, v in header["knowledge"].items()}
    except CheckpointError:
        raise
    except Exception as exc:  # noqa: BLE001 - truncated zip, bad JSON, bad tags, missing arrays
        raise CheckpointError(f"{path}: not a readable checkpoint "
                              f"({type(exc).__name__}: {exc})") from None
    return _checked(path, blob, FORMAT)


def _checked(path: Path, blob: Any, fmt: str) -> dict[str, Any]:
    if not isinstance(blob, dict) or blob.get("format") != fmt:
        got = blob.get("format") if isinstance(blob, dict) else type(blob).__name__
        raise CheckpointError(f"{path}: not an ecosim controller checkpoint "
                              f"(expected format {fmt!r}, got {got!r})")
    missing = [k for k in _KEYS if k not in blob]
    if missing:
        raise CheckpointError(f"{path}: damaged checkpoint: missing {', '.join(missing)}")
    if not isinstance(blob["method"], str) or not isinstance(blob["params"], dict) or not \
            isinstance(blob["knowledge"], dict) or not isinstance(blob["episode"], int):
        raise CheckpointError(f"{path}: damaged checkpoint: method, params, knowledge or "
                              "episode has the wrong type")
    return blob
