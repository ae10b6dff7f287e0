"""Golden ethograms: every shipped ecosystem scenario at a fixed seed, short, as tables.

``tests/test_golden.py`` runs each scenario below through the real run path
(:class:`ecosim.run.Run`, inline writer) and compares its ethograms, read back with
pandas as one table, with ``tests/golden/<scenario>.parquet`` exactly.  A refactor of
the world must keep them; an *intended* change of output (a new default, a fixed bug)
regenerates them in a commit of its own, with the reason in its message::

    python tests/golden/regenerate.py            # all scenarios
    python tests/golden/regenerate.py storm      # one

(run it from the repository root, in the project's virtual environment).
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

import pandas as pd

ROOT = Path(__file__).resolve().parents[2]
HERE = Path(__file__).resolve().parent
#: The shipped ecosystem scenarios (metronome is the tracker's).
SCENARIOS = ("storm", "calm", "predators", "thesis")
SEED = 1
DURATION = 120.0
#: Columns that identify a run rather than describe its behaviour (never compared; the
#: scenario, method and seed are fixed above).
RUN_IDENTITY = ("run", "scenario", "method", "seed")


def golden_path(name: str) -> Path:
    """Where the golden table of scenario ``name`` is stored."""
    return HERE / f"{name}.parquet"


def ethograms(name: str, out: Path) -> pd.DataFrame:
    """Run scenario ``name`` (seed :data:`SEED`, :data:`DURATION` s) into ``out``; its
    ethograms as one table, episode files in order."""
    from ecosim.run import Run
    from ecosim.scenario import load, override

    sc = override(load(ROOT / "scenarios" / f"{name}.yaml"), seed=SEED, duration=DURATION)
    result = Run(sc, out=out, writer="inline").execute()
    if result.status != "complete":
        raise RuntimeError(f"{name}: run {result.status}: {result.reason}")
    files = sorted((result.run_dir / "ethograms").glob("episode-*.parquet"))
    df = pd.concat([pd.read_parquet(f) for f in files], ignore_index=True)
    return df.drop(columns=[c for c in RUN_IDENTITY if c in df.columns])


def main(names: list[str]) -> None:
    for name in names or SCENARIOS:
        if name not in SCENARIOS:
            raise SystemExit(f"unknown scenario {name!r}; expected one of {', '.join(SCENARIOS)}")
        with tempfile.TemporaryDirectory() as tmp:
            df = ethograms(name, Path(tmp))
        df.to_parquet(golden_path(name), index=False)
        print(f"{golden_path(name).relative_to(ROOT)}: {len(df)} rows")


if __name__ == "__main__":
    sys.path.insert(0, str(ROOT))
    main(sys.argv[1:])
