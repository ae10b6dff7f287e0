"""The method comparison behind ``ecosim bench-methods``: train, evaluate greedily, summarise.

Every method registered in :func:`learning.make` is trained on each problem of the suite
for a fixed number of episodes, several seeds each; at evenly spaced episodes its greedy
policy (``act(..., explore=False)`` in every state) is evaluated *exactly* with
:meth:`Problem.policy_return`, so the curves carry no evaluation noise, only the spread
between seeds.  Plain numpy/pandas: the CLI adds the files, the figure and the progress bar.

Parameters: each method runs with its own defaults, except the overrides in
:data:`BENCH_PARAMS` (the same on every problem), and ``gamma`` set to the problem's
discount for every method that has a ``gamma`` parameter.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd

from learning import seeding
from learning.controller import make, method_class, method_names, param_names, params_for
from learning.problems import make_problem
from learning.problems.base import Problem, greedy_policy, run_episode

__all__ = [
    "BENCH_PARAMS",
    "EPISODES",
    "THESIS_METHODS",
    "Trial",
    "compare",
    "default_methods",
    "method_params",
    "summarise",
    "summary_markdown",
    "t_quantile",
]

#: training episodes per problem (``--episodes`` overrides; ``--quick`` divides).
EPISODES: dict[str, int] = {
    "bandit": 1000, "maze": 1000, "cliff": 5000, "cards": 20000, "mdp18x8": 2000,
}

#: overrides of a method's defaults in the comparison, the same on every problem.
#: The TD baselines start optimistic (q0 = 1, the largest reward of the grid problems;
#: Sutton & Barto §2.6) so that epsilon-greedy explores a reward-only-at-the-goal maze,
#: with alpha = 0.5 so that the optimism washes out within a few hundred episodes.
BENCH_PARAMS: dict[str, dict[str, Any]] = {
    "q_learning": {"alpha": 0.5, "epsilon": 0.1, "q0": 1.0},
    "sarsa": {"alpha": 0.5, "epsilon": 0.1, "q0": 1.0},
    "ac_td": {"alpha": 0.2, "alpha_v": 0.2},
    "mc_wis": {"epsilon": 0.1},
    "gradient_bandit": {"alpha": 0.1},
}

# two-sided 95% Student t quantiles t_{0.975, df}, df = 1..30
_T975 = (12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228, 2.201,
         2.179, 2.160, 2.145, 2.131, 2.120, 2.110, 2.101, 2.093, 2.086, 2.080, 2.074,
         2.069, 2.064, 2.060, 2.056, 2.052, 2.048, 2.045, 2.042)


def t_quantile(df: int) -> float:
    """t_{0.975, df}: half-width factor of a two-sided 95% interval (1.96 beyond df 30)."""
    if df < 1:
        return math.nan
    return _T975[df - 1] if df <= len(_T975) else 1.96


#: the thesis's methods in the thesis's order (listed first in tables when registered).
THESIS_METHODS: tuple[str, ...] = ("irc", "rcrc", "ac", "acrc", "mc", "toe", "eoe")


def default_methods() -> list[str]:
    """Every registered method: the thesis's first, then the baselines, ``random``, others."""
    from learning.baselines import BASELINES

    known = method_names()
    first = [m for m in (*THESIS_METHODS, *BASELINES, "random") if m in known]
    return first + sorted(set(known) - set(first))


def method_params(name: str, problem: Problem) -> dict[str, Any]:
    """The parameters ``name`` runs with on ``problem`` (see the module docstring)."""
    fields = param_names(name)
    params, _ = params_for(name, BENCH_PARAMS.get(name, {}))
    if "gamma" in fields:
        params["gamma"] = problem.gamma
    return params


@dataclass
class Trial:
    """One method, one problem, one seed.

    Attributes:
        episodes: the episodes after which the greedy policy was evaluated (0 = untrained).
        returns: J(greedy policy) at those episodes (exact).
        decisions: decision steps taken in training.
        seconds: wall time of training (act, step, observe, end_episode; no evaluation).
        error: the message of an exception that stopped the run, else ``None``.
    """

    method: str
    problem: str
    seed: int
    episodes: list[int]
    returns: list[float]
    decisions: int
    seconds: float
    error: str | None = None


def run_trial(
    method: str, problem: Problem, seed: int, episodes: int, evals: int, *, label: str | None = None
) -> Trial:
    """Train ``method`` on ``problem`` for ``episodes`` episodes; evaluate ``evals`` + 1 times.

    ``label`` is the problem's name in :data:`learning.problems.PROBLEMS` (default its ``name``).
    """
    rngs = seeding.streams(seed, ("controller", "problem"))
    ctl = make(method, rng=rngs["controller"], **method_params(method, problem))
    rng = rngs["problem"]
    marks = sorted({round(episodes * k / evals) for k in range(evals + 1)})
    trial = Trial(method, label or problem.name, seed, [], [], 0, 0.0)
    done = 0
    try:
        for mark in marks:
            t0 = time.perf_counter()
            while done < mark:
                trial.decisions += run_episode(ctl, problem, rng).steps
                done += 1
            trial.seconds += time.perf_counter() - t0
            trial.episodes.append(mark)
            trial.returns.append(problem.policy_return(greedy_policy(ctl, problem)))
    except Exception as exc:  # noqa: BLE001 - a benchmark reports a failing method, it does not stop
        trial.error = f"{type(exc).__name__}: {exc}"
    return trial


def compare(
    methods: Sequence[str] | None = None,
    problems: Sequence[str] | None = None,
    *,
    seeds: int = 5,
    episodes: int | dict[str, int] | None = None,
    evals: int = 20,
    progress: Callable[[Trial], None] | None = None,
) -> tuple[pd.DataFrame, list[Trial]]:
    """Run every method on every problem for seeds 0..seeds-1.

    Args:
        methods: method names (default: every registered one, :func:`default_methods`).
        problems: problem names (default: the suite, ``learning.problems.SUITE``).
        seeds: number of seeds per (method, problem).
        episodes: training episodes, one number for all or per problem (default
            :data:`EPISODES`).
        evals: greedy evaluations per run (plus one before training).
        progress: called with each finished :class:`Trial`.

    Returns:
        The learning curves (problem, method, seed, episode, greedy_return, score) and the
        trials.
    """
    from learning.problems import SUITE

    methods = list(default_methods() if methods is None else methods)
    for m in methods:
        method_class(m)  # unknown names fail before any work
    problems = list(SUITE if problems is None else problems)
    insts = {p: make_problem(p) for p in problems}
    rows: list[dict[str, Any]] = []
    trials: list[Trial] = []
    for pname, prob in insts.items():
        n_ep = (EPISODES.get(pname, 1000) if episodes is None else
                episodes.get(pname, EPISODES.get(pname, 1000)) if isinstance(episodes, dict) else
                int(episodes))
        for m in methods:
            for seed in range(seeds):
                tr = run_trial(m, prob, seed, n_ep, evals, label=pname)
                trials.append(tr)
                rows.extend(
                    {"problem": pname, "method": m, "seed": seed, "episode": e,
                     "greedy_return": r, "score": prob.score(r)}
                    for e, r in zip(tr.episodes, tr.returns)
                )
                if progress is not None:
                    progress(tr)
    return pd.DataFrame(rows, columns=["problem", "method", "seed", "episode",
                                       "greedy_return", "score"]), trials


def summarise(trials: Iterable[Trial]) -> pd.DataFrame:
    """One row per (problem, method): final greedy return across seeds and its 95% interval.

    Columns: problem, method, seeds, episodes, mean, ci95 (half-width, Student t), optimum,
    random, myopic (J of the best immediate-reward policy, :meth:`Problem.myopic_return`),
    score (0 = uniform random policy, 1 = optimum), at_optimum and within_5pct (seeds
    whose final greedy return is optimal up to 1e-9, or within 5% of |optimum|),
    decisions_per_s (training loop), errors.
    """
    by: dict[tuple[str, str], list[Trial]] = {}
    for tr in trials:
        by.setdefault((tr.problem, tr.method), []).append(tr)
    out = []
    for (pname, m), trs in by.items():
        prob = make_problem(pname)
        opt, rnd = prob.optimal_return(), prob.random_return()
        ok = [t for t in trs if t.error is None and t.returns]
        final = np.array([t.returns[-1] for t in ok])
        n = len(final)
        mean = float(final.mean()) if n else math.nan
        ci = float(t_quantile(n - 1) * final.std(ddof=1) / math.sqrt(n)) if n > 1 else math.nan
        secs = sum(t.seconds for t in ok)
        tol = 1e-9 * max(1.0, abs(opt))
        out.append({
            "problem": pname, "method": m, "seeds": n,
            "episodes": ok[0].episodes[-1] if ok else 0,
            "mean": mean, "ci95": ci, "optimum": opt, "random": rnd,
            "myopic": prob.myopic_return(),
            "score": prob.score(mean) if n else math.nan,
            "at_optimum": int((final >= opt - tol).sum()),
            "within_5pct": int((final >= opt - 0.05 * abs(opt) - tol).sum()),
            "decisions_per_s": sum(t.decisions for t in ok) / secs if secs > 0 else math.nan,
            "errors": "; ".join(sorted({t.error for t in trs if t.error})),
        })
    return pd.DataFrame(out)


def summary_markdown(summary: pd.DataFrame) -> str:
    """The summary as Markdown tables, one per problem (no extra dependency)."""
    lines: list[str] = []
    for pname, df in summary.groupby("problem", sort=False):
        first = df.iloc[0]
        lines += [
            f"### {pname}",
            "",
            (f"optimum {first.optimum:.4f}; best immediate-reward (myopic) policy "
             f"{first.myopic:.4f}; uniform random policy {first.random:.4f}; "
             f"{int(first.episodes)} training episodes, {int(df.seeds.max())} seeds"),
            "",
            ("| method | greedy return (mean ± 95% CI) | score (0 random, 1 optimal) "
             "| seeds optimal | seeds within 5% | decisions/s |"),
            "|---|---|---|---|---|---|",
        ]
        for r in df.itertuples():
            if r.errors and not r.seeds:
                lines.append(f"| {r.method} | failed: {r.errors} | | | | |")
                continue
            ci = "" if math.isnan(r.ci95) else f" ± {r.ci95:.4f}"
            lines.append(
                f"| {r.method} | {r.mean:.4f}{ci} | {r.score:.3f} | {r.at_optimum}/{r.seeds} "
                f"| {r.within_5pct}/{r.seeds} | {r.decisions_per_s:,.0f} |"
            )
        lines.append("")
    return "\n".join(lines)
