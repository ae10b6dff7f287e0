"""The ecosystem accepts a textbook baseline like any thesis method (``--method q_learning``)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pyarrow.parquet as pq
import pytest

ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.slow
def test_ecosim_run_with_q_learning(tmp_path: Path) -> None:
    """`ecosim run calm.yaml --method q_learning` completes and tags its ethograms q_learning."""
    proc = subprocess.run(
        [sys.executable, "-m", "ecosim", "run", str(ROOT / "scenarios" / "calm.yaml"),
         "--method", "q_learning", "--duration", "6", "--out", str(tmp_path)],
        check=False, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    (run_dir,) = list(tmp_path.iterdir())
    assert json.loads((run_dir / "manifest.json").read_text())["status"] == "complete"
    files = sorted((run_dir / "ethograms").glob("*.parquet"))
    assert files
    meta = pq.read_metadata(files[0]).metadata
    assert json.loads(meta[b"method"]) == "q_learning"
    table = pq.read_table(files[0]).to_pandas()
    assert len(table) > 0 and table.q.notna().all()  # Q-learning fills the q column
