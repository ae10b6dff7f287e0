"""Saved runs into pandas: one run, a sweep, or any directory of runs as one DataFrame.

A *run directory* is what ``ecosim run``, ``ecosim track`` and every task of ``ecosim sweep``
write (``learning/records.py``): ``manifest.json`` plus ``ethograms/episode-NNNNNN.parquet``.
A *sweep directory* holds ``sweep.json`` and its runs under ``runs/``.  Any other directory
is searched recursively for run directories.

Reading goes through :mod:`pyarrow.dataset`: the run-level filters (method, parameters,
seed) choose which runs are opened at all, the episode filter chooses which files are
opened, and any remaining filter is pushed down to the Parquet scan, so a filtered read
never pays for the rows it drops.

Example::

    >>> import analysis
    >>> rs = analysis.runs("runs/sweeps/thesis-rc")          # nothing read yet but manifests
    >>> rs.runs[["run", "method", "beta", "alpha", "seed"]]   # one row per run
    >>> df = rs.where(method="rcrc", beta=0.1).episodes(0, 100).to_pandas()
    >>> df.groupby(["seed", "episode"]).r.sum()

Columns of the result: ``run``, ``kind``, ``method``, ``seed``, one column per method
parameter (``beta``, ``alpha``, ``gamma``, ...; a parameter whose name clashes with an
ethogram column is prefixed ``param_``), then the ethogram columns.  ``episode`` is the
run's episode number, taken from the file (``episode-NNNNNN``); the controller's own
counter, when it differs, is kept as ``agent_episode``.

Facts a run declares in its ethogram files' metadata for the analysis (today
``danger_states``: the testbed's danger states, Table 4 for the ecosystem) travel with the
result: ``DataFrame.attrs["danger_states"]`` maps each run id to its list (and the Arrow
table's schema metadata holds the same as JSON); runs whose files do not declare it
(older runs) are not in the map.
"""

from __future__ import annotations

import json
import os
import re
import warnings
from collections.abc import Iterable, Iterator, Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.dataset as ds
import pyarrow.parquet as pq

from learning.errors import EcosimError
from learning.ethogram import CORE_COLUMNS
from learning.records import ETHOGRAM_DIR, MANIFEST, run_state

__all__ = ["AnalysisError", "AnalysisWarning", "RunSet", "find_runs", "load", "read_json",
           "read_runs", "runs"]

SWEEP_MANIFEST = "sweep.json"
TASK_FILE = "task.json"
_EPISODE_RE = re.compile(r"episode-(\d+)\.parquet$")  # hidden .tmp files never match
RUN_COLUMNS = ("run", "kind", "method", "seed")
#: Ethogram file metadata keys carried per run into the result (``DataFrame.attrs``).
DECLARED = ("danger_states",)


class AnalysisError(EcosimError):
    """Runs could not be found or read (names the path and what was expected)."""


class AnalysisWarning(UserWarning):
    """Something under the path was skipped or looks incomplete (the message says what and why)."""


class Declared(Mapping[str, Any]):
    """Run id -> the value the run's ethogram files declare under one key; read-only.

    pandas deep-copies ``DataFrame.attrs`` on nearly every operation; this map is shared
    instead (copying returns it), so a frame of hundreds of runs pays nothing per operation.
    """

    __slots__ = ("_data",)

    def __init__(self, data: Mapping[str, Any]) -> None:
        self._data = dict(data)

    def __getitem__(self, run: str) -> Any:
        return self._data[run]

    def __iter__(self) -> Iterator[str]:
        return iter(self._data)

    def __len__(self) -> int:
        return len(self._data)

    def __repr__(self) -> str:
        return f"Declared({self._data!r})"

    def __copy__(self) -> Declared:
        return self

    def __deepcopy__(self, memo: dict) -> Declared:
        return self


def read_json(path: str | Path, what: str) -> dict[str, Any]:
    """The JSON object in ``path``, or an :class:`AnalysisError` naming the file and the fault."""
    path = Path(path)
    try:
        data = json.loads(path.read_text())
    except FileNotFoundError:
        raise AnalysisError(f"{path}: no such file (expected the {what})") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise AnalysisError(f"{path}: cannot read the {what} ({exc})") from None
    except json.JSONDecodeError as exc:
        raise AnalysisError(f"{path}:{exc.lineno}:{exc.colno}: the {what} is not valid JSON "
                            f"({exc.msg})") from None
    if not isinstance(data, dict):
        raise AnalysisError(f"{path}: the {what} must be a JSON object "
                            f"(got {type(data).__name__})")
    return data


def _orphans(root: Path, found: list[Path]) -> list[Path]:
    """Directories that look like runs (ethograms/ or task.json) but have no manifest."""
    known = set(found)
    out = []
    for marker in (ETHOGRAM_DIR, TASK_FILE):
        for p in root.rglob(marker):
            d = p.parent
            if d in known or d.parent in known or any(
                    part.startswith(".") for part in d.relative_to(root).parts):
                continue
            if marker == TASK_FILE and any(q.parent in known for q in d.glob(f"*/{MANIFEST}")):
                continue  # a sweep task folder whose run sits one level down
            if d not in out and not (d / MANIFEST).exists():
                out.append(d)
    return sorted(out)


def find_runs(path: str | Path) -> list[Path]:
    """Run directories under ``path``: itself if it is one, else every one below it.

    Args:
        path: a run directory, a sweep directory or any directory holding runs.

    Raises:
        AnalysisError: the path does not exist or holds no run directory.
    """
    root = Path(path)
    if not root.exists():
        raise AnalysisError(
            f"{root}: no such file or directory (expected a run or sweep directory)")
    if (root / MANIFEST).is_file():
        return [root]
    found = sorted(p.parent for p in root.rglob(MANIFEST) if not any(
        part.startswith(".") for part in p.relative_to(root).parts))
    skipped = _orphans(root, found)
    if skipped:
        listed = ", ".join(str(p) for p in skipped[:10]) + (" ..." if len(skipped) > 10 else "")
        warnings.warn(f"{root}: skipped {len(skipped)} folder(s) that look like runs but have no "
                      f"{MANIFEST} (deleted or never written): {listed}", AnalysisWarning,
                      stacklevel=2)
    if not found:
        raise AnalysisError(
            f"{root}: no run directory found (expected {MANIFEST} in it or below it)")
    return found


def _params_of(manifest: Mapping[str, Any], task: Mapping[str, Any]
               ) -> tuple[str | None, dict, Any, str]:
    """(method, params, seed, kind) of a run from its task file, manifest or scenario."""
    scen = manifest.get("scenario")
    ctl = scen.get("controller", {}) if isinstance(scen, Mapping) else {}
    method = task.get("method") or manifest.get("method") or ctl.get("method")
    params = task.get("params")
    if params is None:
        params = manifest.get("params")
    if params is None:
        params = ctl.get("params", {})
    seed = task.get("seed", manifest.get("seed"))
    if seed is None and isinstance(scen, Mapping):
        seed = scen.get("seed")
    kind = task.get("kind") or manifest.get("kind") or "ecosystem"
    return method, dict(params or {}), seed, kind


def read_runs(path: str | Path) -> pd.DataFrame:
    """One row per run under ``path``: run id, kind, method, seed, parameters, status, dir.

    Only the small JSON files are read.  ``run`` is the run directory's path relative to
    ``path`` (its name when ``path`` is the run itself).
    """
    root = Path(path)
    rows = []
    hollow = []
    for run_dir in find_runs(root):
        manifest = read_json(run_dir / MANIFEST, "run manifest")
        task: dict[str, Any] = {}
        for task_path in (run_dir / TASK_FILE, run_dir.parent / TASK_FILE):
            if task_path.is_file():  # a sweep task: the run directory or its parent
                task = read_json(task_path, "sweep task file")
                break
        status = run_state(manifest)  # "dead": a running manifest whose process is gone
        counts = manifest.get("counts")
        recorded = counts.get("episodes") if isinstance(counts, dict) else None
        if (isinstance(recorded, int) and recorded > 0
                and not (run_dir / ETHOGRAM_DIR).is_dir()):
            status = "missing ethograms"
            hollow.append(run_dir)
        method, params, seed, kind = _params_of(manifest, task)
        rel = run_dir.name if run_dir == root else run_dir.relative_to(root).as_posix()
        row = {"run": task.get("run_id", rel), "kind": kind, "method": method, "seed": seed,
               "status": status, "dir": str(run_dir),
               "label": task.get("label") or (method.upper() if method else None),
               "cell": json.dumps(task.get("cell", {}), sort_keys=True),
               "panels": json.dumps(task.get("panels", []), sort_keys=True)}
        for k, v in params.items():
            name = f"param_{k}" if (k in CORE_COLUMNS or k in row) else k
            row[name] = v
        rows.append(row)
    if hollow:
        warnings.warn(f"{root}: {len(hollow)} run(s) whose manifest counts episodes but whose "
                      f"{ETHOGRAM_DIR}/ is gone (status 'missing ethograms', not complete): "
                      + ", ".join(str(p) for p in hollow[:10]), AnalysisWarning, stacklevel=2)
    return pd.DataFrame(rows)


def _match(series: pd.Series, want: Any) -> pd.Series:
    if isinstance(want, (list, tuple, set, frozenset, np.ndarray)):
        vals = list(want)
        if all(isinstance(v, (int, float, np.number)) for v in vals):
            num = pd.to_numeric(series, errors="coerce")
            return np.isclose(num.to_numpy(float)[:, None],
                              np.asarray(vals, float)[None, :]).any(axis=1)
        return series.isin(vals)
    if isinstance(want, (int, float, np.number)) and not isinstance(want, bool):
        num = pd.to_numeric(series, errors="coerce").to_numpy(float)
        return pd.Series(np.isclose(num, float(want)), index=series.index)
    return series == want


def _episode_set(spec: Any) -> tuple[int | None, int | None, set[int] | None]:
    """(lo, hi_exclusive, explicit set) from an int, slice, range, (lo, hi) or list."""
    if spec is None:
        return None, None, None
    if isinstance(spec, (int, np.integer)):
        return int(spec), int(spec) + 1, None
    if isinstance(spec, slice):
        if spec.step not in (None, 1):
            return None, None, set(range(spec.start or 0, spec.stop, spec.step))
        return spec.start, spec.stop, None
    if isinstance(spec, range):
        return (spec.start, spec.stop, None) if spec.step == 1 else (None, None, set(spec))
    if isinstance(spec, tuple) and len(spec) == 2:
        return spec[0], spec[1], None
    if isinstance(spec, Iterable):
        return None, None, {int(e) for e in spec}
    raise AnalysisError(f"episodes must be an int, slice, range, (lo, hi) or list (got {spec!r})")


@dataclass(frozen=True)
class RunSet:
    """A lazy selection of runs and episodes; nothing but manifests is read until asked.

    Build one with :func:`runs`; narrow it with :meth:`where` and :meth:`episodes` (each
    returns a new ``RunSet``); read it with :meth:`to_pandas`, :meth:`to_arrow` or
    :meth:`dataset`.

    Example::

        >>> rs = analysis.runs("runs/sweeps/thesis-ac").where(method=["ac", "acrc"], gamma=1)
        >>> len(rs)                     # number of runs selected
        >>> rs.episodes((50, 100)).to_pandas(columns=["r", "d"])
    """

    root: Path
    runs: pd.DataFrame
    episode_range: tuple[int | None, int | None, frozenset[int] | None] = (None, None, None)
    filters: tuple[Any, ...] = field(default=())

    def __len__(self) -> int:
        return len(self.runs)

    def where(self, *, method: Any = None, seed: Any = None, run: Any = None,
              status: Any = None, **params: Any) -> RunSet:
        """Keep the runs whose method / seed / run id / parameters match.

        Each argument is a value or a list of values; numbers match within float tolerance
        (``beta=0.1`` matches 0.1 written as 0.1000000001).  A parameter absent from a run
        never matches.
        """
        keep = pd.Series(True, index=self.runs.index)
        for name, want in (("method", method), ("seed", seed), ("run", run), ("status", status),
                           *params.items()):
            if want is None:
                continue
            col = name if name in self.runs else f"param_{name}"
            if col not in self.runs:
                keep &= False
                continue
            keep &= _match(self.runs[col], want)
        return replace(self, runs=self.runs[keep.to_numpy(bool)])

    def episodes(self, spec: Any = None, stop: int | None = None) -> RunSet:
        """Keep the episodes named by ``spec``.

        ``episodes(10)`` one, ``episodes(0, 100)`` or ``episodes((0, 100))`` a half-open
        range, ``episodes([1, 5, 9])`` a list, ``episodes(slice(None, None, 10))``.
        """
        if stop is not None:
            spec = (spec, stop)
        lo, hi, explicit = _episode_set(spec)
        chosen = None if explicit is None else frozenset(explicit)
        return replace(self, episode_range=(lo, hi, chosen))

    def filter(self, expression: ds.Expression) -> RunSet:
        """Add a pyarrow filter on ethogram columns, pushed down to the scan.

        For example ``pyarrow.dataset.field("d") == 1``.
        """
        return replace(self, filters=self.filters + (expression,))

    # -- reading -------------------------------------------------------------------
    def files(self) -> list[tuple[int, int, str]]:
        """(run index, episode, path) of every ethogram file selected."""
        lo, hi, explicit = self.episode_range
        out = []
        for i, run_dir in enumerate(self.runs["dir"]):
            edir = Path(run_dir) / ETHOGRAM_DIR
            if not edir.is_dir():
                continue
            base = str(edir)
            for name in sorted(os.listdir(base)):
                m = _EPISODE_RE.match(name)
                if m is None:
                    continue
                e = int(m.group(1))
                if (lo is not None and e < lo) or (hi is not None and e >= hi) or (
                        explicit is not None and e not in explicit):
                    continue
                out.append((i, e, os.path.join(base, name)))
        return out

    def dataset(self) -> tuple[ds.Dataset, list[tuple[int, int, str]]]:
        """The :class:`pyarrow.dataset.Dataset` over the selected files (unified schema)."""
        dset, files, _ = self._dataset()
        return dset, files

    def _dataset(self) -> tuple[ds.Dataset, list[tuple[int, int, str]], dict[str, Any]]:
        """The dataset, its files, and the :data:`DECLARED` keys by run id (first file)."""
        files = self.files()
        paths = [f[2] for f in files]
        if not paths:
            return ds.dataset([], schema=pa.schema([])), files, {}
        # A run writes one schema for all its episodes (learning.records), so the first,
        # middle and last file of each run stand for it; other files' missing columns
        # read as nulls.
        sample: dict[int, list[str]] = {}
        for i, _, p in files:
            sample.setdefault(i, []).append(p)
        picks = sorted({p for ps in sample.values() for p in (ps[0], ps[len(ps) // 2], ps[-1])})
        schemas = {}
        for p in picks:
            try:
                schemas[p] = pq.read_schema(p)
            except (OSError, pa.ArrowInvalid) as exc:
                raise AnalysisError(f"{p}: not a readable Parquet file ({exc})") from None
        declared = self._declared({i: schemas[ps[0]] for i, ps in sample.items()})
        try:
            schema = pa.unify_schemas(list(schemas.values()), promote_options="permissive")
        except (pa.ArrowInvalid, pa.ArrowTypeError) as exc:
            raise AnalysisError(
                f"{self.root}: ethogram files disagree on column types ({exc})") from None
        schema = pa.schema([f for f in schema], metadata=None)
        return ds.dataset(paths, format="parquet", schema=schema), files, declared

    def _declared(self, first: Mapping[int, pa.Schema]) -> dict[str, Any]:
        """``{key: {run id: value}}`` of the :data:`DECLARED` keys each run's files carry."""
        out: dict[str, Any] = {}
        run_ids = self.runs["run"].astype(str).to_numpy()
        for i, schema in first.items():
            md = schema.metadata or {}
            for key in DECLARED:
                raw = md.get(key.encode())
                if raw is None:
                    continue
                try:
                    out.setdefault(key, {})[run_ids[i]] = json.loads(raw)
                except ValueError:
                    raise AnalysisError(f"{self.runs['dir'].iloc[i]}: the ethogram metadata "
                                        f"{key!r} is not JSON (got {raw[:40]!r})") from None
        return out

    def to_arrow(self, columns: list[str] | None = None) -> pa.Table:
        """The selection as one Arrow table (run columns first, then ethogram columns);
        what the runs' files declare (:data:`DECLARED`) is in its schema metadata (JSON)."""
        table, declared = self._table(columns)
        if declared:
            table = table.replace_schema_metadata(
                {k.encode(): json.dumps(v).encode() for k, v in declared.items()})
        return table

    def _table(self, columns: list[str] | None) -> tuple[pa.Table, dict[str, Any]]:
        """The selection's table, and what its runs' files declare (by key, then run)."""
        dset, files, declared = self._dataset()
        if not files:
            return pa.table({c: pa.array([], pa.string()) for c in ("run", "episode")}), {}
        by_path = {p: (i, e) for i, e, p in files}
        # the run columns of schema-2 files (learning.records) come from the manifests here,
        # as they do for older files, so that every run reads alike
        names = [n for n in dset.schema.names if n not in RUN_COLUMNS
                 and (columns is None or n in columns or n == "episode")]
        filt = None
        for f in self.filters:
            filt = f if filt is None else (filt & f)
        run_idx, ep, batches = [], [], []
        try:
            for tagged in dset.scanner(columns=names, filter=filt).scan_batches():
                b = tagged.record_batch
                if b.num_rows == 0:
                    continue
                i, e = by_path[tagged.fragment.path]
                batches.append(b)
                run_idx.append(np.full(b.num_rows, i, np.int32))
                ep.append(np.full(b.num_rows, e, np.int64))
        except (OSError, pa.ArrowInvalid) as exc:  # pyarrow's message names the file
            raise AnalysisError(
                f"{self.root}: an ethogram file could not be read ({exc})") from None
        schema = pa.schema([dset.schema.field(n) for n in names])
        table = pa.Table.from_batches(batches, schema=schema) if batches else schema.empty_table()
        idx = np.concatenate(run_idx) if run_idx else np.zeros(0, np.int32)
        episode = np.concatenate(ep) if ep else np.zeros(0, np.int64)
        if "episode" in table.column_names:
            own = table.column("episode")
            i_ep = table.column_names.index("episode")
            same = bool(np.array_equal(
                own.to_numpy(zero_copy_only=False).astype(float), episode.astype(float)))
            if same:
                table = table.remove_column(i_ep)
            else:
                table = table.set_column(i_ep, "agent_episode", own)
        table = table.add_column(0, "episode", pa.array(episode))
        meta = self.runs.reset_index(drop=True)
        run_cols = [c for c in meta.columns
                    if c not in ("dir", "status", "cell", "panels", "label")]
        take = pa.array(idx)
        for pos, c in enumerate(run_cols):
            if c in ("run", "kind", "method"):  # categorical: codes per run, unique dictionary
                codes, uniques = pd.factorize(meta[c].astype(str))
                col = pa.DictionaryArray.from_arrays(
                    pa.array(codes.astype(np.int32)).take(take), pa.array(list(uniques)))
            else:
                col = pa.array(list(meta[c].to_numpy(object)), from_pandas=True).take(take)
            table = table.add_column(pos, c, col)
        return table, declared

    def to_pandas(self, columns: list[str] | None = None) -> pd.DataFrame:
        """The selection as one DataFrame (``run``, ``kind``, ``method`` categorical).

        ``attrs`` holds what the runs' files declare (:data:`DECLARED`), by run id (a
        read-only :class:`Declared` map).
        """
        table, declared = self._table(columns)
        df = table.to_pandas()
        for key in DECLARED:
            if key in declared:
                df.attrs[key] = Declared(declared[key])
        return df


def runs(path: str | Path) -> RunSet:
    """A lazy :class:`RunSet` over the runs under ``path`` (reads manifests only).

    Example::

        >>> rs = analysis.runs("runs/sweeps/thesis-mc")
        >>> rs.runs.groupby("method").size()
    """
    table = read_runs(path)
    return RunSet(Path(path), table)


def load(path: str | Path, *, method: Any = None, seed: Any = None, episodes: Any = None,
         columns: list[str] | None = None, **params: Any) -> pd.DataFrame:
    """Read one run, a sweep or a directory of runs into one DataFrame.

    Args:
        path: a run directory, a sweep directory or any directory holding runs.
        method: keep only this method (or list of methods).
        seed: keep only this seed (or list).
        episodes: an int, a half-open ``(lo, hi)``, a ``range``/``slice`` or a list.
        columns: ethogram columns to read (run columns and ``episode`` always come).
        **params: parameter filters, e.g. ``beta=0.1`` or ``alpha=[0.1, 0.9]``.

    Returns:
        One row per ethogram row, with ``run``, ``kind``, ``method``, ``seed``, one column
        per parameter and ``episode`` in front.

    Example::

        >>> df = analysis.load("runs/sweeps/thesis-rc", method="irc", beta=0.5, episodes=(0, 50))
        >>> df.groupby(["run", "episode"]).r.mean().head()
    """
    rs = runs(path).where(method=method, seed=seed, **params)
    if episodes is not None:
        rs = rs.episodes(episodes)
    return rs.to_pandas(columns)
