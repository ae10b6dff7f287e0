"""Hand-built run directories in the real on-disk format (learning.records + ethogram)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

from learning.ethogram import Ethogram, EthogramRecorder
from learning.records import Manifest, write_ethogram

# One decision step: (agent, t, s, actions, chosen index, q per action or None, reward, extra)
Step = tuple[Any, float, int, Sequence[int], int, Sequence[float] | None, float, dict | None]


def write_run(run_dir: Path, episodes: Sequence[Sequence[Step]], *, method: str = "irc",
              params: dict | None = None, seed: int = 0, kind: str | None = None,
              decide_by_reward: bool = False, status: str = "complete",
              danger_states: Sequence[int] | None = None) -> Path:
    """Write a run directory whose episode e holds exactly the steps ``episodes[e]``.

    ``danger_states`` is declared in each file's metadata, as ``ecosim run`` does; None
    writes files without the key, as runs made before it did.
    """
    fields: dict[str, Any] = {"method": method, "params": params or {}, "seed": seed}
    file_meta: dict[str, Any] = {"method": method, "seed": seed}
    if danger_states is not None:
        file_meta["danger_states"] = list(danger_states)
    if kind:
        fields["kind"] = kind
    manifest = Manifest(run_dir, **fields)
    recorders: dict[Any, EthogramRecorder] = {}
    for e, steps in enumerate(episodes):
        for agent, t, s, actions, chosen, q, r, extra in steps:
            rec = recorders.setdefault(agent, EthogramRecorder(agent,
                                                               decide_by_reward=decide_by_reward))
            rec.record(t, s, None, list(actions), chosen, [0.0] * len(actions), q, r, 0.5, extra)
        parts = [rec.finish() for rec in recorders.values()]
        write_ethogram(run_dir, e, Ethogram.concat(parts), file_meta)
    manifest.finish(status, counts={"episodes": len(episodes), "towers_inspected": 3})
    return run_dir
