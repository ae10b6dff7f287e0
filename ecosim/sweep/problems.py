"""The ``problem`` run kind: a learning method on one of ``learning.problems``.

A cheap, exactly-understood run kind beside the ecosystem and the tracker: the method
plays ``episodes`` episodes of a small discrete problem with a known optimum (bandit,
maze, cliff, cards, mdp18x8) and the run directory is the same as the testbeds' (manifest
plus one ethogram file per episode), so sweeps, ``analysis`` and ``ecosim report`` work on
it unchanged.  Useful to check a comparison end to end in seconds before paying for the
ecosystem, and for the benchmarks.

Sweep file::

    kind: problem
    overrides: {problem: maze, episodes: 200}
    methods: {irc: {}, rcrc: {}}
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError

from ecosim.sweep.kinds import KindProblem, deep_merge, register_kind
from learning import seeding
from learning.records import Manifest, write_ethogram

__all__ = ["ProblemRun", "prepare_problem", "run_problem"]


class ProblemRun(BaseModel):
    """The configuration of one ``problem`` run."""

    model_config = ConfigDict(extra="forbid")

    name: str = Field("problem", description="Run name (in the manifest).")
    problem: str = Field("mdp18x8", description="Name known to learning.problems.make_problem.")
    episodes: int = Field(100, ge=1, description="Episodes to play.")
    seed: int = Field(0, ge=0, description="Seed of the controller's and the problem's streams.")
    method: str = Field("random", description="Method name known to learning.make.")
    params: dict[str, Any] = Field(default_factory=dict, description="The method's parameters.")


def prepare_problem(base: str | None, overrides: Mapping[str, Any], *, method: str,
                    params: Mapping[str, Any], seed: int, duration: float | None) -> dict[str, Any]:
    """One run's configuration; ``duration``, if given, is the number of episodes."""
    import learning
    from learning.problems import problem_names

    data = deep_merge({}, overrides)
    data.update(method=method, params=dict(params), seed=seed)
    if duration is not None:
        data["episodes"] = int(duration)
    try:
        cfg = ProblemRun.model_validate(data)
    except ValidationError as exc:
        raise KindProblem([(tuple(e["loc"]), e["msg"]) for e in exc.errors()]) from None
    if cfg.problem not in problem_names():
        expected = f"expected one of {', '.join(problem_names())} (got {cfg.problem!r})"
        raise KindProblem([(("problem",), expected)])
    try:
        learning.make(cfg.method, seed=0, **cfg.params)
    except learning.EcosimError as exc:
        raise KindProblem([(("controller", "params"), str(exc))]) from None
    return cfg.model_dump(mode="json")


def run_problem(config: Mapping[str, Any], task_dir: Path) -> dict[str, Any]:
    """Play the episodes into ``task_dir/run`` (manifest + ethograms); return metadata."""
    import learning
    from learning.problems import make_problem, run_episode

    cfg = ProblemRun.model_validate(dict(config))
    run_dir = Path(task_dir) / "run"
    seqs = seeding.sequences(cfg.seed, ("controller", "problem"))
    rngs = seeding.generators(seqs)
    manifest = Manifest(run_dir, kind="problem", scenario=cfg.name, problem=cfg.problem,
                        seed=cfg.seed, method=cfg.method, params=cfg.params,
                        scenario_resolved=cfg.model_dump(mode="json"),
                        rng_streams=seeding.spawn_keys(seqs))
    ctl = learning.make(cfg.method, rng=rngs["controller"], **cfg.params)
    problem = make_problem(cfg.problem)
    rng = rngs["problem"]
    returns = []
    meta = {"scenario": cfg.name, "seed": cfg.seed, "method": cfg.method, "params": cfg.params}
    for e in range(cfg.episodes):
        ep = run_episode(ctl, problem, rng)
        returns.append(float(ep.ret))
        if ep.ethogram is not None and len(ep.ethogram):
            write_ethogram(run_dir, e, ep.ethogram, meta)
    optimum = float(problem.optimal_return())
    manifest.finish("complete", counts={"episodes": cfg.episodes, "optimal_return": optimum,
                                        "mean_return": float(np.mean(returns))},
                    returns=returns)
    return {"status": "complete", "run_dir": str(run_dir), "episodes": cfg.episodes}


register_kind("problem", prepare="ecosim.sweep.problems:prepare_problem",
              run="ecosim.sweep.problems:run_problem")
