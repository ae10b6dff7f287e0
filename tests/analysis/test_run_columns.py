"""Ethogram rows carry run, scenario, method and seed (schema 2): a query engine groups runs."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import duckdb
import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

import analysis
from learning.ethogram import CORE_COLUMNS, Ethogram
from learning.records import ETHOGRAM_SCHEMA, RUN_COLUMNS, Manifest, write_ethogram

ROOT = Path(__file__).resolve().parents[2]


def _ethogram(n: int = 6) -> Ethogram:
    rng = np.random.default_rng(0)
    cols = {"episode": np.zeros(n, np.int64), "t": np.arange(n, dtype=float),
            "agent": np.zeros(n, np.int64), "s": rng.integers(0, 3, n), "pc": np.full(n, -1),
            "a": np.arange(n) % 2, "p": rng.random(n), "q": np.full(n, np.nan),
            "r": rng.random(n), "d": (np.arange(n) % 2).astype(np.int8), "r_ref": np.zeros(n)}
    return Ethogram(cols)


def test_rows_carry_dictionary_encoded_run_columns(tmp_path: Path) -> None:
    """write_ethogram puts the four columns in front, dictionary-encoded, and the version."""
    run = tmp_path / "storm-seed3-x"
    path = write_ethogram(run, 0, _ethogram(), {"scenario": "storm", "seed": 3, "method": "irc"})
    table = pq.read_table(path)
    assert table.column_names[:4] == list(RUN_COLUMNS)
    assert table.column_names[4:] == list(CORE_COLUMNS)
    assert table.column("run").to_pylist() == ["storm-seed3-x"] * 6
    assert table.column("method").to_pylist() == ["irc"] * 6
    assert table.column("seed").to_pylist() == [3] * 6
    for name in ("run", "scenario", "method"):
        assert pa.types.is_dictionary(table.schema.field(name).type)
    meta = pq.ParquetFile(path).metadata
    encodings = {meta.row_group(0).column(i).path_in_schema: meta.row_group(0).column(i).encodings
                 for i in range(meta.num_columns)}
    assert all("RLE_DICTIONARY" in encodings[c] for c in RUN_COLUMNS)
    assert json.loads(pq.read_schema(path).metadata[b"schema_version"]) == ETHOGRAM_SCHEMA
    assert Manifest(run).data["ethogram_schema"] == ETHOGRAM_SCHEMA


def test_analysis_reads_old_format_files_beside_new_ones(tmp_path: Path) -> None:
    """A schema-1 run (no run columns, method in the manifest only) still loads, with new ones."""
    old = tmp_path / "old-run"
    (old / "ethograms").mkdir(parents=True)
    (old / "manifest.json").write_text(json.dumps(
        {"status": "complete", "method": "mc", "seed": 1, "params": {}}))
    pq.write_table(_ethogram().to_arrow().replace_schema_metadata(
        {b"method": b'"mc"', b"seed": b"1"}), old / "ethograms" / "episode-000000.parquet")
    assert "method" not in pq.read_schema(old / "ethograms" / "episode-000000.parquet").names
    new = tmp_path / "new-run"
    Manifest(new, method="irc", seed=2, params={}).finish("complete")
    write_ethogram(new, 0, _ethogram(), {"scenario": "calm", "seed": 2, "method": "irc"})
    df = analysis.load(tmp_path)
    assert len(df) == 12
    assert df.groupby("method", observed=True).size().to_dict() == {"irc": 6, "mc": 6}
    assert sorted(df["seed"].unique().tolist()) == [1, 2]
    assert df.loc[df.method == "irc", "scenario"].unique().tolist() == ["calm"]
    assert df.loc[df.method == "mc", "scenario"].isna().all()
    assert list(df.columns[:4]) == ["run", "kind", "method", "seed"]  # no duplicates
    assert df.columns.is_unique


@pytest.mark.slow
def test_duckdb_groups_two_real_runs(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """The issue's query over `runs/*/ethograms/*.parquet` of two `ecosim run`s."""
    storm = str(ROOT / "scenarios" / "storm.yaml")
    for method, seed in (("irc", 1), ("mc", 2)):
        proc = subprocess.run(
            [sys.executable, "-m", "ecosim", "run", storm, "--duration", "20", "--quiet",
             "--method", method, "--seed", str(seed), "--out", "runs"],
            cwd=tmp_path, capture_output=True, text=True, timeout=300, check=False)
        assert proc.returncode == 0, proc.stderr
    monkeypatch.chdir(tmp_path)  # the query as a user types it, in the folder of runs/
    con = duckdb.connect()
    got = con.sql("select method, seed, avg(r) as r, count(*) as n from "
                  "'runs/*/ethograms/*.parquet' where d = 1 group by all order by method"
                  ).fetchall()
    assert [(m, s) for m, s, _, _ in got] == [("irc", 1), ("mc", 2)]
    df = analysis.load(tmp_path / "runs")
    for method, seed, r, n in got:
        chosen = df[(df.method == method) & (df.d == 1)]
        assert n == len(chosen) and r == pytest.approx(chosen.r.mean())
        assert chosen.seed.unique().tolist() == [seed]
    runs = con.sql("select distinct run from 'runs/*/ethograms/*.parquet'").fetchall()
    assert sorted(r for (r,) in runs) == sorted(p.name for p in (tmp_path / "runs").iterdir())
