"""``ecosim sweep``: run a sweep file on Dask distributed (a local cluster by default)."""

from __future__ import annotations

import math
import signal
import sys
from pathlib import Path
from typing import Annotated, Any

import typer

from ecosim import usercode
from ecosim.cli import _tracker_kind  # noqa: F401  (registers the "tracker" run kind)
from ecosim.cli.run import SetOption, refuse
from ecosim.errors import ScenarioError
from ecosim.sweep import Plan, SweepResult, load_plan, run_sweep
from ecosim.sweep.engine import CONNECT_TIMEOUT

__all__ = ["register", "sweep"]


def sweep(
    file: Annotated[Path, typer.Argument(help="Sweep YAML file (scenarios/sweeps/*.yaml).")],
    scheduler: Annotated[str | None, typer.Option(
        help="Address of a running Dask scheduler (tcp://host:8786); "
             "default: a local cluster.")] = None,
    workers: Annotated[int | None, typer.Option(
        min=1, help="Worker processes of the local cluster (default: one per core).")] = None,
    out: Annotated[Path | None, typer.Option(
        help="Output folder (default: the file's `out`, else runs/sweeps/<name>).")] = None,
    dashboard: Annotated[str | None, typer.Option(
        help="Serve the local cluster's dashboard at this address (e.g. :8787); "
             "default none.")] = None,
    seeds: Annotated[int | None, typer.Option(
        min=1, help="Run only the first N seeds of every cell (a reduced sweep).")] = None,
    duration: Annotated[float | None, typer.Option(
        help="Replace the file's duration of every run (s, > 0).")] = None,
    dry_run: Annotated[bool, typer.Option(
        "--dry-run", help="Validate and list the runs; run nothing.")] = False,
    quiet: Annotated[bool, typer.Option("--quiet", "-q", help="No progress bar.")] = False,
    connect_timeout: Annotated[float, typer.Option(
        min=0.1, max=600, help="Seconds to reach --scheduler before giving up.")] = CONNECT_TIMEOUT,
    sets: SetOption = None,
) -> None:
    """Run every run of a sweep that is not complete yet; resumable, one task per run."""
    if duration is not None and not (math.isfinite(duration) and duration > 0):
        print(f"--duration: expected a finite number > 0 (got {duration:g})", file=sys.stderr)
        raise typer.Exit(2)
    usercode.add_search_paths(file)  # a user's module:Class beside the sweep file, or here
    try:
        plan = load_plan(file, seeds=seeds, duration=duration, sets=sets or ())
    except ScenarioError as exc:
        raise refuse(exc, str(file)) from None
    target = out if out is not None else plan.sweep.output_dir()
    if dry_run:
        for spec in plan.runs:
            print(f"{spec.run_id}\t{spec.method}\t{spec.params}\tseed {spec.seed}")
        print(f"{len(plan.runs)} runs -> {target}")
        raise typer.Exit(0)
    result = _run(plan, target, scheduler=scheduler, workers=workers, dashboard=dashboard,
                  progress=not quiet and sys.stderr.isatty(), connect_timeout=connect_timeout)
    _report(plan, result)
    raise typer.Exit(0 if result.complete == result.total else 1)


def _run(plan: Plan, target: Path, **options: Any) -> SweepResult:
    """Run the sweep; a Ctrl-C or SIGTERM exits with status 130, the sweep resumable."""
    def _terminate(signum, frame):  # SIGTERM as Ctrl-C: mark queued runs pending, close the cluster
        raise KeyboardInterrupt

    previous = signal.signal(signal.SIGTERM, _terminate)
    try:
        return run_sweep(plan, target, **options)
    except KeyboardInterrupt:
        print(f"sweep {plan.sweep.name}: interrupted; run the same command again to resume "
              f"({target}/sweep.json)", file=sys.stderr)
        raise typer.Exit(130) from None
    finally:
        signal.signal(signal.SIGTERM, previous)


def _report(plan: Plan, result: SweepResult) -> None:
    """The sweep's counts on stdout, each run that did not complete on stderr."""
    ran = result.total - result.skipped
    print(f"sweep {plan.sweep.name}: {result.complete}/{result.total} runs complete "
          f"({result.skipped} already done, {ran} run now, {result.failed} failed) "
          f"in {result.seconds:.1f} s -> {result.out}/sweep.json")
    for e in result.runs:
        if e["status"] != "complete":
            print(f"  {e['status']}: {e['run_id']}: {e.get('reason') or ''}", file=sys.stderr)


def register(app: typer.Typer) -> None:
    """Add the ``sweep`` command to the CLI."""
    app.command("sweep")(sweep)
