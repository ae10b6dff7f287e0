"""Run records shared by both testbeds: ethogram Parquet files and the run manifest.

The ecosystem (``ecosim run``) and the tracker (``ecosim track``) write the same records,
and neither may import the other, so the writer lives in the leaf package.  Every file is
written atomically (temporary file in the same directory, fsync, rename): a reader, or a
run killed half-way, never sees a half-written file.

Layout of a run directory::

    RUN/
      manifest.json          scenario, seed, versions, start/end, status, counts,
                             ethogram_schema
      ethograms/
        episode-000000.parquet   one file per episode, all agents, an ``agent`` column;
                                 every row also has run, scenario, method, seed
      trajectories.parquet   (ecosystem) sampled positions
"""

from __future__ import annotations

import datetime as _dt
import io
import json
import math
import os
import platform
import socket
import sys
from collections.abc import Mapping
from importlib import metadata as _md
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from learning.errors import EcosimError
from learning.ethogram import Ethogram

__all__ = [
    "ETHOGRAM_DIR",
    "ETHOGRAM_SCHEMA",
    "MANIFEST",
    "Manifest",
    "OutputDirError",
    "RUN_COLUMNS",
    "abandon_manifest",
    "atomic_save_figure",
    "atomic_write_bytes",
    "atomic_write_table",
    "atomic_write_text",
    "check_printable",
    "episodes_on_disk",
    "ethogram_file_metadata",
    "ethogram_run_values",
    "ethogram_path",
    "fsync_dir",
    "json_metadata",
    "json_safe",
    "new_run_dir",
    "package_versions",
    "pid_alive",
    "read_manifest",
    "run_state",
    "strict_json",
    "utc_now",
    "with_run_columns",
    "write_ethogram",
]

ETHOGRAM_DIR = "ethograms"
#: Version of the ethogram file layout, in each file's metadata and in the manifest.
#: 1: the ethogram columns only (method, seed in the metadata); 2: every row also carries
#: the dictionary-encoded ``run``, ``scenario``, ``method`` and ``seed`` columns.
ETHOGRAM_SCHEMA = 2
#: Columns every ethogram row carries since schema 2, in front of the ethogram's own.
RUN_COLUMNS = ("run", "scenario", "method", "seed")
MANIFEST = "manifest.json"
STATUSES = ("running", "complete", "interrupted", "failed")
_VERSION_PACKAGES = (
    "ecosim", "simpy", "numpy", "pandas", "pyarrow", "scipy", "opencv-python-headless",
    "pyserial", "pydantic", "PyYAML", "dask", "distributed",
)


def fsync_dir(path: Path) -> None:
    """Make a rename in ``path`` durable (best effort: some file systems refuse it)."""
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def atomic_write_bytes(path: str | Path, data: bytes) -> None:
    """Write ``data`` to ``path`` through a temporary file, fsync and rename."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        with open(tmp, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)  # a full disk leaves no half-written temporary behind
        raise
    fsync_dir(path.parent)


def atomic_write_text(path: str | Path, text: str) -> None:
    """Write ``text`` (UTF-8) to ``path`` atomically (see :func:`atomic_write_bytes`)."""
    atomic_write_bytes(path, text.encode("utf-8"))


def atomic_save_figure(fig: Any, path: str | Path, **savefig: Any) -> None:
    """Save a matplotlib figure to ``path`` atomically, in the format its suffix names.

    ``savefig`` is passed to ``fig.savefig`` (e.g. ``dpi=110``).
    """
    path = Path(path)
    buf = io.BytesIO()
    fig.savefig(buf, format=path.suffix.lstrip(".") or "png", **savefig)
    atomic_write_bytes(path, buf.getvalue())


def atomic_write_table(
    path: str | Path, table: pa.Table, metadata: Mapping[str, Any] | None = None
) -> None:
    """Write an Arrow table as Parquet atomically, with ``metadata`` as JSON in the schema.

    Each metadata value is stored JSON-encoded under its key, so
    ``pq.read_schema(path).metadata[b"seed"]`` gives back ``b"42"``.
    """
    if metadata:
        md = dict(table.schema.metadata or {})
        md.update(json_metadata(metadata))
        table = table.replace_schema_metadata(md)
    path = Path(path)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        with open(tmp, "wb") as fh:
            pq.write_table(table, fh)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    fsync_dir(path.parent)


def ethogram_path(run_dir: str | Path, episode: int) -> Path:
    """Where episode ``episode``'s ethogram lives in ``run_dir``."""
    return Path(run_dir) / ETHOGRAM_DIR / f"episode-{episode:06d}.parquet"


def with_run_columns(table: pa.Table, *, run: str, scenario: Any, method: Any,
                     seed: Any) -> pa.Table:
    """``table`` with the :data:`RUN_COLUMNS` in front, each one dictionary-encoded.

    Every row of a run carries the same four values, so each column is one dictionary
    entry plus int32 indices (and Parquet stores it as a run of one value): a query engine
    can group files of many runs (``select method, seed, avg(r) from
    'runs/*/ethograms/*.parquet' group by all``) without reading file names or metadata.
    Columns of those names already in ``table`` are replaced.
    """
    n = table.num_rows
    given = {"run": (str(run), pa.string()),
             "scenario": (None if scenario is None else str(scenario), pa.string()),
             "method": (None if method is None else str(method), pa.string()),
             "seed": (None if seed is None else int(seed), pa.int64())}
    for name in RUN_COLUMNS:
        if name in table.column_names:
            table = table.remove_column(table.column_names.index(name))
    for pos, name in enumerate(RUN_COLUMNS):
        value, kind = given[name]
        if value is None:  # unknown (a writer that gives no such metadata): null rows
            col = pa.DictionaryArray.from_arrays(pa.nulls(n, pa.int32()), pa.array([], kind))
        else:
            col = pa.DictionaryArray.from_arrays(pa.array(np.zeros(n, np.int32)),
                                                 pa.array([value], kind))
        table = table.add_column(pos, name, col)
    return table


def write_ethogram(
    run_dir: str | Path, episode: int, ethogram: Ethogram | pa.Table, metadata: Mapping[str, Any]
) -> Path:
    """Write one episode's ethogram (all agents stacked) atomically; return its path.

    ``metadata`` should carry at least ``scenario``, ``seed``, ``method`` and ``params``;
    the rows get the :data:`RUN_COLUMNS` (``run`` is the run directory's name unless
    ``metadata["run"]`` says otherwise) and the file's metadata the
    :data:`ETHOGRAM_SCHEMA` version.
    """
    path = ethogram_path(run_dir, episode)
    path.parent.mkdir(parents=True, exist_ok=True)
    table = ethogram.to_arrow() if isinstance(ethogram, Ethogram) else ethogram
    table = with_run_columns(table, **ethogram_run_values(run_dir, metadata))
    atomic_write_table(path, table, ethogram_file_metadata(episode, metadata))
    return path


#: The encoder of metadata values: ``json.dumps(v, default=str)`` would build a new one for
#: every value (11 values an episode file; half the time of encoding them).
_METADATA_JSON = json.JSONEncoder(default=str)


def json_metadata(metadata: Mapping[str, Any]) -> dict[bytes, bytes]:
    """Parquet schema metadata as this module stores it: each value JSON-encoded."""
    encode = _METADATA_JSON.encode
    return {str(k).encode(): encode(v).encode() for k, v in metadata.items()}


def ethogram_run_values(run_dir: str | Path, metadata: Mapping[str, Any]) -> dict[str, Any]:
    """The :data:`RUN_COLUMNS` values of an episode's rows: ``run`` (the run directory's
    name unless ``metadata["run"]`` says otherwise), ``scenario``, ``method``, ``seed``."""
    return {"run": metadata.get("run", Path(run_dir).name),
            "scenario": metadata.get("scenario"), "method": metadata.get("method"),
            "seed": metadata.get("seed")}


def ethogram_file_metadata(episode: int, metadata: Mapping[str, Any]) -> dict[str, Any]:
    """What an episode's ethogram file carries in its schema metadata (JSON values).

    The one definition for every writer of ethogram files (:func:`write_ethogram`, the
    run's writer process).
    """
    return {"episode": episode, **metadata, "schema_version": ETHOGRAM_SCHEMA}


def episodes_on_disk(run_dir: str | Path) -> set[int]:
    """The episode numbers whose ethogram file exists in ``run_dir`` (never a temporary)."""
    out: set[int] = set()
    try:
        entries = os.scandir(Path(run_dir) / ETHOGRAM_DIR)
    except OSError:
        return out
    with entries:
        for e in entries:
            name = e.name
            if name.startswith("episode-") and name.endswith(".parquet"):
                try:
                    out.add(int(name[len("episode-"):-len(".parquet")]))
                except ValueError:
                    pass
    return out


class OutputDirError(EcosimError):
    """The output folder cannot hold a run directory (a file, under a file, read-only)."""


def _why_not_a_dir(parent: Path, exc: OSError) -> str:
    """One line saying why no run directory can be made under ``parent``."""
    for p in (parent, *parent.parents):
        if p.exists() and not p.is_dir():
            where = "is a file" if p == parent else f"is under {p}, which is a file"
            return f"output folder {parent} {where}; give --out a directory"
    reason = exc.strerror or str(exc)
    return f"output folder {parent}: cannot create a run directory there ({reason})"


def check_printable(text: str) -> str:
    """``text`` if every character is printable, else ValueError naming the first one.

    Names (scenario, sweep, tracker) are echoed to terminals and written in file names:
    a terminal escape sequence in one must be refused, not printed raw.
    """
    bad = next((c for c in text if not c.isprintable()), None)
    if bad is not None:
        raise ValueError(f"expected printable characters only (got U+{ord(bad):04X} at "
                         f"position {text.index(bad) + 1})")
    return text


def _slug(text: str, fallback: str) -> str:
    out = "".join(c if c.isalnum() or c in "-_." else "-" for c in text.strip())
    return out.strip("-") or fallback


def new_run_dir(
    parent: str | Path, name: str, *, now: _dt.datetime | None = None, fallback: str = "run"
) -> Path:
    """Create and return a fresh run directory ``<parent>/<name>-<UTC time>``.

    ``name`` is made safe for a file name (``fallback`` if nothing is left).  A counter
    suffix (``-2``, ``-3``, ...) keeps two runs started in the same second apart; each
    candidate is created with ``mkdir`` (no ``exist_ok``), so concurrent runs never share one.
    """
    parent = Path(parent)
    try:
        parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OutputDirError(_why_not_a_dir(parent, exc)) from None
    now = now or utc_now()
    base = f"{_slug(name, fallback)}-{now:%Y%m%dT%H%M%SZ}"
    for k in range(1, 10_000):
        path = parent / (base if k == 1 else f"{base}-{k}")
        try:
            path.mkdir()
        except FileExistsError:
            continue
        except OSError as exc:
            raise OutputDirError(_why_not_a_dir(parent, exc)) from None
        return path
    raise FileExistsError(f"no free run directory name under {parent} for {base}")


def package_versions() -> dict[str, str]:
    """Versions of Python and of the packages a run depends on (for the manifest)."""
    out = {"python": sys.version.split()[0], "platform": platform.platform()}
    for name in _VERSION_PACKAGES:
        try:
            out[name] = _md.version(name)
        except _md.PackageNotFoundError:
            pass
    return out


def utc_now() -> _dt.datetime:
    """The current time, timezone-aware in UTC (every timestamp the records carry)."""
    return _dt.datetime.now(_dt.UTC)


def _now() -> str:
    return utc_now().isoformat(timespec="milliseconds")


def json_safe(value: Any) -> Any:
    """``value`` with every non-finite float replaced by None (strict JSON has no NaN)."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, Mapping):
        return {k: json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_safe(v) for v in value]
    item = getattr(value, "item", None)  # numpy scalars
    if callable(item) and getattr(value, "shape", None) == ():
        return json_safe(item())
    return value


def strict_json(value: Any, **kwargs: Any) -> str:
    """JSON any strict parser reads: ``null`` for a missing (NaN/inf) number, never ``NaN``."""
    return json.dumps(json_safe(value), allow_nan=False, default=str, **kwargs)


def pid_alive(pid: int) -> bool:
    """Whether process ``pid`` exists on this machine (a zombie counts as gone)."""
    try:
        os.kill(int(pid), 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    except (OSError, ValueError, OverflowError):
        return False
    try:  # a zombie (killed, not yet reaped) is not running
        with open(f"/proc/{int(pid)}/stat") as fh:
            return fh.read().rsplit(")", 1)[1].split()[0] != "Z"
    except (OSError, IndexError):
        return True


def run_state(manifest: Mapping[str, Any]) -> str:
    """The manifest's status, or ``dead`` for a ``running`` run whose process is gone.

    Only a run started on this host can be checked; elsewhere ``running`` is believed.
    """
    status = str(manifest.get("status", "unknown"))
    if status != "running":
        return status
    pid, host = manifest.get("pid"), manifest.get("host")
    if isinstance(pid, int) and host == socket.gethostname() and not pid_alive(pid):
        return "dead"
    return status


def abandon_manifest(run_dir: str | Path, reason: str) -> bool:
    """Close a ``running`` manifest whose runner died: ``interrupted``, counts from disk.

    Called by a helper (the writer process) that outlived its runner; returns whether it
    changed anything.  Never raises.
    """
    path = Path(run_dir) / MANIFEST
    try:
        data = json.loads(path.read_text())
        if not isinstance(data, dict) or data.get("status") != "running":
            return False
        on_disk = episodes_on_disk(run_dir)
        counts: dict[str, Any] = data["counts"] if isinstance(data.get("counts"), dict) else {}
        data.update(status="interrupted", ended=_now(), reason=reason,
                    counts={**counts, "episodes": len(on_disk)})
        atomic_write_bytes(path, strict_json(data, indent=2).encode())
    except (OSError, ValueError):
        return False
    return True


class Manifest:
    """``manifest.json`` of a run, rewritten atomically on every change.

    Args:
        run_dir: the run directory (created if missing).
        **fields: initial content (``scenario``, ``scenario_text``, ``seed``, ``method``,
            ``params``, ``rng_streams``, ...).  ``status`` starts as ``running``.
    """

    def __init__(self, run_dir: str | Path, **fields: Any) -> None:
        self.run_dir = Path(run_dir)
        self.run_dir.mkdir(parents=True, exist_ok=True)
        self.data: dict[str, Any] = {
            "status": "running",
            "started": _now(),
            "ended": None,
            "pid": os.getpid(),
            "host": socket.gethostname(),
            "versions": package_versions(),
            "ethogram_schema": ETHOGRAM_SCHEMA,
            "counts": {},
        }
        self.data.update(fields)
        self.write()

    @property
    def path(self) -> Path:
        return self.run_dir / MANIFEST

    def write(self) -> None:
        atomic_write_bytes(self.path, strict_json(self.data, indent=2).encode())

    def update(self, **fields: Any) -> None:
        """Merge ``fields`` into the manifest and rewrite it."""
        self.data.update(fields)
        self.write()

    def finish(self, status: str, *, reason: str | None = None, **fields: Any) -> None:
        """Close the run with ``status`` (``complete``, ``interrupted`` or ``failed``)."""
        if status not in STATUSES:
            raise ValueError(f"status must be one of {STATUSES} (got {status!r})")
        self.data.update(fields)
        self.data["status"] = status
        self.data["ended"] = _now()
        if reason is not None:
            self.data["reason"] = reason
        self.write()


def read_manifest(run_dir: str | Path) -> dict[str, Any]:
    """The manifest of ``run_dir`` as a dict."""
    return json.loads((Path(run_dir) / MANIFEST).read_text())
