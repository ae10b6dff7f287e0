"""A run as one self-contained HTML page: canvas, controls, data, all inline.

The page needs no network and no server: it opens from the file system.  Its script
(``page.js``) draws the same symbols as :mod:`ecosim.replay.draw` from the same style
table; the static part of the picture (wires, the places of the towers, the legend) is
drawn by the Python drawer itself and embedded as PNG images (day, night, storm).

Data are compact typed arrays, base64-encoded (decoded into ``Uint16Array``,
``Int32Array``, ... in the browser), one array per column, struct-of-arrays:

========== ========== ====================================================
column     type       meaning
========== ========== ====================================================
kind       Uint8      0 bot, 1 + adversary population
id         Int32      bot uid / adversary index
x, y       Uint16     position, quantised to 1/65535 of the world's extent
flags      Uint8      support (bits 0-1), leader (bit 2), dormant (bit 3)
swarm      Int32      swarm id, -1 none
charge     Uint8      round(250 x charge); 255 unknown
state      Int8       Table 4 state, -1 unknown
action     Int8       Table 5 action, -1 unknown
========== ========== ====================================================

That is 17 bytes per body per sample (23 in base64): storm.yaml's default run (300 s,
~50 bodies, 1 sample/s) is about 0.4 MB, a 1,000-bot 60 s run about 1.4 MB.  Longer or
larger runs are decimated: when the trajectory has more than ``max_rows`` rows, only every
k-th sample is kept (k the smallest that fits; the page says so), so the page stays
within a few megabytes whatever the run; events are never decimated.
"""

from __future__ import annotations

import base64
import json
import math
import os
from importlib import resources
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from ecosim.replay.data import ReplayError, RunRecords
from ecosim.replay.draw import ACTION_NAMES, Drawer
from ecosim.replay.style import FRAME, STYLE
from learning.records import atomic_write_bytes

__all__ = ["MAX_ROWS", "page_data", "write_html"]

#: Trajectory rows kept in a page before samples are decimated (~4 MB of page).
MAX_ROWS = 180_000


def _b64(a: np.ndarray) -> str:
    return base64.b64encode(np.ascontiguousarray(a).tobytes()).decode("ascii")


def _png(img: np.ndarray) -> str:
    ok, buf = cv2.imencode(".png", cv2.cvtColor(img, cv2.COLOR_RGB2BGR))
    if not ok:  # pragma: no cover - OpenCV always encodes an RGB array
        raise ReplayError("could not encode the page's background")
    return "data:image/png;base64," + base64.b64encode(buf.tobytes()).decode("ascii")


def page_data(records: RunRecords, *, start: float | None = None, stop: float | None = None,
              speed: float = 10.0, max_rows: int = MAX_ROWS) -> dict[str, Any]:
    """Everything the page's script reads, as a JSON-able dict.

    ``speed`` (simulated seconds per second) is the speed the page starts playing at.
    """
    rec = records
    start = rec.start if start is None else float(start)
    stop = rec.end if stop is None else float(stop)
    keep = np.flatnonzero((rec.times >= start - 1e-9) & (rec.times <= stop + 1e-9))
    if not len(keep):
        keep = np.array([rec.sample_at(start)])
    rows = int((rec.starts[keep + 1] - rec.starts[keep]).sum())
    stride = max(1, math.ceil(rows / max_rows))
    keep = keep[::stride]
    lo, hi = rec.starts[keep], rec.starts[keep + 1]
    idx = np.concatenate([np.arange(a, b) for a, b in zip(lo.tolist(), hi.tolist())]) \
        if len(keep) else np.zeros(0, np.int64)
    counts = hi - lo
    starts = np.concatenate([[0], np.cumsum(counts)]).astype(np.int32)
    w = rec.world
    qx = np.clip(np.rint(np.nan_to_num(rec.x[idx]) / w.width * 65535), 0, 65535).astype(np.uint16)
    qy = np.clip(np.rint(np.nan_to_num(rec.y[idx]) / w.height * 65535), 0, 65535).astype(np.uint16)
    flags = (rec.support[idx].astype(np.uint8) | (rec.leader[idx].astype(np.uint8) << 2)
             | (rec.dormant[idx].astype(np.uint8) << 3))
    q = rec.charge[idx]
    charge = np.where(np.isfinite(q), np.rint(np.clip(np.nan_to_num(q), 0, 1) * 250), 255)
    drawer = Drawer(rec)
    ev = _events(rec, drawer)
    return {
        "world": {
            "width": w.width, "height": w.height, "towers": np.column_stack(
                [w.tx, w.ty, w.tline]).tolist(), "interval": w.inspection_interval,
            "sensor": w.sensor_range, "danger": w.danger_radius,
            "adversaryKinds": w.adversary_kinds, "adversarySensor": w.adversary_sensor,
            "dayLength": w.day_length, "startPhase": w.start_phase, "duration": w.duration,
            "name": w.name, "seed": w.seed, "method": w.method,
        },
        "status": rec.status, "notes": rec.notes, "stride": stride,
        "view": {"scale": drawer.view.scale, "margin": drawer.view.margin, **FRAME},
        "style": STYLE, "actions": ACTION_NAMES,
        "start": start, "stop": stop, "speed": float(speed),
        "times": _b64(rec.times[keep].astype(np.float64)),
        "starts": _b64(starts),
        "cols": {
            "kind": _b64(rec.kind[idx].astype(np.uint8)), "id": _b64(rec.ids[idx].astype(np.int32)),
            "x": _b64(qx), "y": _b64(qy), "flags": _b64(flags.astype(np.uint8)),
            "swarm": _b64(rec.swarm[idx].astype(np.int32)),
            "charge": _b64(charge.astype(np.uint8)),
            "state": _b64(rec.state[idx].astype(np.int8)),
            "action": _b64(rec.action[idx].astype(np.int8)),
        },
        "events": ev,
        "backgrounds": {k: _png(v) for k, v in drawer.backgrounds.items()},
    }


def _events(rec: RunRecords, d: Drawer) -> dict[str, Any]:
    def pts(ix: np.ndarray) -> list:
        return np.column_stack([rec.ev_t[ix], np.nan_to_num(rec.ev_x[ix], nan=-1.0),
                                np.nan_to_num(rec.ev_y[ix], nan=-1.0)]).round(3).tolist()

    return {
        "storms": d.storms, "strikes": pts(d.strikes), "attacks": pts(d.attacks),
        "deaths": pts(d.deaths), "faults": [list(f) for f in d.faults],
        "inspections": [t.round(3).tolist() for t in d.inspections],
        "knownInspections": bool(d.known_inspections),
        "inspectedInRun": d.inspected_in_run.round(3).tolist(),
        "episodes": np.column_stack([d.ep_t, d.ep_reward, d.ep_steps]).round(4).tolist(),
    }


def write_html(records: RunRecords, path: str | Path, **kw: Any) -> int:
    """Write the page to ``path`` (atomically); return its size in bytes.

    Raises:
        ReplayError: the page cannot be written there.
    """
    path = Path(path)
    parent = path.parent if str(path.parent) else Path(".")
    if path.is_dir():
        raise ReplayError(f"{path}: cannot write the page: it is a folder")
    if not parent.is_dir() or not os.access(parent, os.W_OK):
        raise ReplayError(f"{path}: cannot write the page: folder {parent} "
                          f"{'is not writable' if parent.is_dir() else 'does not exist'}")
    data = json.dumps(page_data(records, **kw), separators=(",", ":"), allow_nan=False,
                      default=_json_default)
    files = resources.files("ecosim.replay")
    template = files.joinpath("page.html").read_text(encoding="utf-8")
    script = files.joinpath("page.js").read_text(encoding="utf-8")
    title = f"{records.world.name or 'run'} seed {records.world.seed}: replay"
    html = (template.replace("{{TITLE}}", _escape(title))
            .replace("{{DATA}}", data.replace("</", "<\\/"))
            .replace("{{SCRIPT}}", script))
    body = html.encode("utf-8")
    try:
        atomic_write_bytes(path, body)
    except OSError as exc:
        raise ReplayError(f"{path}: cannot write the page ({exc.strerror or exc})") from None
    return len(body)


def _json_default(v: Any) -> Any:
    if isinstance(v, np.generic):
        return v.item()
    if isinstance(v, np.ndarray):
        return v.tolist()
    raise TypeError(f"not JSON: {type(v).__name__}")


def _escape(s: str) -> str:
    return s.replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;")
