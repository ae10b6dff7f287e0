"""Golden test: the shipped scenarios' ethograms at a fixed seed stay exactly the same.

A refactor keeps every result.  When an output change is intended, regenerate the
golden tables in a commit of its own: ``python tests/golden/regenerate.py``.
"""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pandas as pd
import pytest

_spec = importlib.util.spec_from_file_location(
    "golden_regenerate", Path(__file__).parent / "golden" / "regenerate.py"
)
golden = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(golden)


@pytest.mark.parametrize("name", golden.SCENARIOS)
def test_ethograms_match_golden(name: str, tmp_path: Path) -> None:
    """The scenario's ethograms equal the stored golden table, row for row."""
    want = pd.read_parquet(golden.golden_path(name))
    got = golden.ethograms(name, tmp_path)
    assert len(got) > 0
    pd.testing.assert_frame_equal(got, want, check_exact=True)
