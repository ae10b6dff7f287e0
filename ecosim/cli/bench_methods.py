"""``ecosim bench-methods``: every learning method on the small problems with exact optima.

Runs each method registered in ``learning.make`` (the thesis's seven, the textbook
baselines, ``random``) on the problem suite of ``learning.problems``, several seeds each,
evaluating the greedy policy exactly at evenly spaced episodes (``learning.problems.compare``).
Writes to ``--out`` (default ``runs/bench-methods``, beside the other commands' output):

``summary.md``      one Markdown table per problem (mean greedy return ± 95% interval,
                    normalised score, seeds at and near the optimum, decisions per second)
``summary.csv``     the same numbers, one row per (problem, method)
``curves.csv``      every evaluation (problem, method, seed, episode, greedy_return, score)
``<problem>.png``   learning curves: mean greedy return across seeds with its 95% band
"""

from __future__ import annotations

import contextlib
import json
import sys
import time
from pathlib import Path
from typing import Annotated

import numpy as np
import pandas as pd
import typer

import learning
from ecosim import usercode
from learning.baselines import BASELINES
from learning.errors import ParameterError
from learning.problems import SUITE, make_problem
from learning.problems import compare as cmp
from learning.records import atomic_save_figure, atomic_write_text

__all__ = ["bench_methods", "plot_curves", "register"]

QUICK_SEEDS = 2
QUICK_EVALS = 4
QUICK_DIVISOR = 50


def _split(values: list[str] | None) -> list[str] | None:
    if not values:
        return None
    out = [v.strip() for item in values for v in item.split(",") if v.strip()]
    return out or None


def plot_curves(curves: pd.DataFrame, problem: str, path: Path) -> None:
    """Draw the learning curves of one problem to ``path`` (PNG, Agg backend)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    prob = make_problem(problem)
    df = curves[curves.problem == problem]
    methods = list(dict.fromkeys(df.method))
    cmap = plt.get_cmap("tab20")
    fig, ax = plt.subplots(figsize=(9, 5.2), dpi=110)
    baselines = set(BASELINES)
    for k, m in enumerate(methods):
        g = df[df.method == m].groupby("episode").greedy_return
        mean, n = g.mean(), g.count()
        sd = g.std(ddof=1).fillna(0.0)
        t = np.array([cmp.t_quantile(int(c) - 1) if c > 1 else 0.0 for c in n])
        half = t * sd / np.sqrt(n)
        style = "-" if m in baselines or m == "random" else "--"
        color = cmap(k % 20)
        ax.plot(mean.index, mean.values, style, color=color, label=m, lw=1.6)
        ax.fill_between(mean.index, mean - half, mean + half, color=color, alpha=0.12, lw=0)
    ax.axhline(prob.optimal_return(), color="black", lw=1, ls=":", label="optimum")
    ax.axhline(prob.random_return(), color="grey", lw=1, ls="-.", label="uniform random")
    ax.set_xlabel("training episodes")
    ax.set_ylabel("greedy return (exact)")
    ax.set_title(f"{problem}: greedy return, mean and 95% interval across seeds "
                 "(dashed: thesis methods)", fontsize=10)
    ax.legend(loc="center left", bbox_to_anchor=(1.01, 0.5), fontsize=8, frameon=False)
    fig.tight_layout()
    atomic_save_figure(fig, path)
    plt.close(fig)


def _progress(total: int):
    """A rich progress bar on a terminal; a line per (problem, method) otherwise."""
    from rich.console import Console

    console = Console(stderr=True)
    if console.is_terminal:
        from rich.progress import (
            BarColumn,
            MofNCompleteColumn,
            Progress,
            TextColumn,
            TimeElapsedColumn,
        )

        bar = Progress(TextColumn("{task.description:<24}"), BarColumn(), MofNCompleteColumn(),
                       TimeElapsedColumn(), console=console)
        task = bar.add_task("bench-methods", total=total)

        def update(tr: cmp.Trial) -> None:
            bar.update(task, advance=1, description=f"{tr.problem} {tr.method}")

        return bar, update
    seen: set[tuple[str, str]] = set()

    def line(tr: cmp.Trial) -> None:
        key = (tr.problem, tr.method)
        if key not in seen:
            seen.add(key)
            print(f"bench-methods: {tr.problem} {tr.method}", file=sys.stderr, flush=True)

    return None, line


def bench_methods(
    problems: Annotated[list[str] | None, typer.Option(
        "--problems", "-p",
        help=f"Problems to run, comma-separated or repeated (default: {','.join(SUITE)}).")] = None,
    methods: Annotated[list[str] | None, typer.Option(
        "--methods", "-m",
        help="Methods to run (default: every method learning.make knows).")] = None,
    seeds: Annotated[int | None, typer.Option(
        help="Seeds per method and problem (default 5; --quick 2).", min=1)] = None,
    episodes: Annotated[int | None, typer.Option(
        help="Training episodes on every problem (default: per problem, see "
             "learning.problems.compare.EPISODES).",
        min=1)] = None,
    evals: Annotated[int | None, typer.Option(
        help="Greedy evaluations per run (default 20; --quick 4).", min=1)] = None,
    out: Annotated[Path, typer.Option(
        help="Directory for summary.md, summary.csv, curves.csv, <problem>.png.")
    ] = Path("runs/bench-methods"),
    quick: Annotated[bool, typer.Option(
        "--quick", help=f"A smoke run: {QUICK_SEEDS} seeds, 1/{QUICK_DIVISOR} of the episodes, "
                        f"{QUICK_EVALS} evaluations.")] = False,
    quiet: Annotated[bool, typer.Option(
        "--quiet", "-q",
        help="No progress bar or progress lines (the final summary line stays).")] = False,
) -> None:
    """Compare every learning method on small problems with exactly computed optima."""
    problem_list = _split(problems) or list(SUITE)
    for p in problem_list:
        make_problem(p)  # UnknownProblemError (exit 2) before any work
    usercode.add_search_paths()  # a user's module:Class in the current folder
    method_list = _split(methods) or cmp.default_methods()
    for m in method_list:
        learning.method_class(m)
    n_seeds = seeds if seeds is not None else (QUICK_SEEDS if quick else 5)
    n_evals = evals if evals is not None else (QUICK_EVALS if quick else 20)
    budget = _budget(problem_list, episodes, quick)
    if out.exists() and not out.is_dir():
        raise ParameterError(f"--out: {out} exists and is not a directory")
    out.mkdir(parents=True, exist_ok=True)

    total = len(problem_list) * len(method_list) * n_seeds
    bar, update = (None, None) if quiet else _progress(total)
    t0 = time.perf_counter()
    with bar if bar is not None else contextlib.nullcontext():
        curves, trials = cmp.compare(method_list, problem_list, seeds=n_seeds,
                                     episodes=budget, evals=n_evals, progress=update)
    _write(out, curves, trials, problem_list, n_seeds=n_seeds, n_evals=n_evals)
    failed = sorted({f"{t.method} on {t.problem}" for t in trials if t.error})
    elapsed = time.perf_counter() - t0
    print(f"bench-methods: {len(trials)} runs in {elapsed:.1f} s; wrote {out}/summary.md, "
          f"summary.csv, curves.csv and {len(problem_list)} PNG file(s)")
    if failed:
        print(f"bench-methods: {len(failed)} method/problem pair(s) failed: {', '.join(failed)}",
              file=sys.stderr)


def _budget(problem_list: list[str], episodes: int | None, quick: bool) -> int | dict[str, int]:
    """Training episodes: ``--episodes`` on every problem, else each problem's own."""
    if episodes is not None:
        return episodes
    if quick:
        return {p: max(10, cmp.EPISODES.get(p, 1000) // QUICK_DIVISOR) for p in problem_list}
    return {p: cmp.EPISODES.get(p, 1000) for p in problem_list}


def _write(out: Path, curves: pd.DataFrame, trials: list[cmp.Trial], problem_list: list[str],
           *, n_seeds: int, n_evals: int) -> None:
    """Write curves.csv, summary.csv, summary.md and one PNG per problem into ``out``."""
    summary = cmp.summarise(trials)
    atomic_write_text(out / "curves.csv", curves.to_csv(index=False))
    atomic_write_text(out / "summary.csv", summary.to_csv(index=False))
    header = (
        "# ecosim bench-methods\n\n"
        f"{n_seeds} seeds per (problem, method); greedy policy evaluated exactly "
        f"{n_evals} times per run; parameters: each method's defaults, overridden by "
        f"`learning.problems.compare.BENCH_PARAMS` {json.dumps(cmp.BENCH_PARAMS)}, and gamma = "
        "the problem's discount for every method that has one. Score: (J - J_random) / "
        "(J* - J_random). Decisions/s: the whole training loop (act, problem step, observe, "
        "end_episode) on one core. `random` has no estimation policy: its greedy action is "
        "the first of A(s), so its row is the untrained greedy policy of every method.\n\n"
    )
    atomic_write_text(out / "summary.md", header + cmp.summary_markdown(summary))
    for p in problem_list:
        plot_curves(curves, p, out / f"{p}.png")


def register(app: typer.Typer) -> None:
    """Add ``ecosim bench-methods`` to the ``ecosim`` command."""
    app.command("bench-methods")(bench_methods)
