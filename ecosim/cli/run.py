"""``ecosim run`` and ``ecosim validate``: a scenario file to a run directory.

Everything a user can get wrong is checked before anything is written: the YAML, the
schema, ``--method`` against the names ``learning.make`` knows, and the controller's
parameters (one controller is built as a check).  Problems print as
``file:line:col: key.path: what was expected (got what)`` and exit with status 2.
"""

from __future__ import annotations

import inspect
import math
import sys
from pathlib import Path
from typing import Annotated, Any

import typer

from ecosim import usercode
from learning.controller import params_for
from ecosim.errors import ScenarioError
from ecosim.run import Run, RunResult
from ecosim.scenario import (
    Scenario,
    check_controller,
    check_method,
    controller_problems,
    override,
)
from ecosim.scenario import overrides as ov
from ecosim.scenario.loader import load_model_text, read_text, section_problems
from ecosim.scenario.yamlpos import Located, format_path

__all__ = ["register"]

#: ``--set KEY.PATH=VALUE``, repeatable (run, validate, sweep, track).
SetOption = Annotated[list[str] | None, typer.Option(
    "--set", metavar="KEY.PATH=VALUE",
    help="Override a scenario key, value parsed as YAML (repeatable): "
         "--set bots.count=20 --set controller.params.beta=0.5.")]

EXIT_STATUS = {"complete": 0, "failed": 1, "interrupted": 130}
#: Subdirectory of the run directory where the tracker (a scenario's vision section) writes.
TRACKER_DIR = "tracker"


def refuse(exc: ScenarioError, filename: str) -> typer.Exit:
    """Print every problem of ``exc`` and a count on stderr; the exit (status 2) to raise."""
    for line in exc.problems:
        print(line, file=sys.stderr)
    n = len(exc.problems)
    print(f"error: {filename}: {n} problem{'s' if n != 1 else ''}; nothing was run",
          file=sys.stderr)
    return typer.Exit(2)


def prepare(
    file: Path, *, seed: int | None = None, duration: float | None = None,
    method: str | None = None, sets: list[str] | tuple[str, ...] = (),
) -> tuple[Scenario, str]:
    """Load ``file`` and apply the command-line overrides; raise on any problem.

    ``sets`` are ``--set KEY.PATH=VALUE`` items (:mod:`ecosim.scenario.overrides`),
    applied after the file and before ``--seed``/``--duration``/``--method``.  Every
    problem of the file and of the overrides is raised at once.

    A ``--method`` different from the file's keeps only the file's parameters the new
    method knows (the others are named on stderr), so ``--method random`` works on any
    scenario.
    """
    text = read_text(file)
    usercode.add_search_paths(file)  # a user's module:Class next to the scenario, or here
    scenario, located, overrides = _load(file, text, sets, method)
    scenario = _options(scenario, seed=seed, duration=duration, method=method)
    _check_sections(scenario, located, overrides, str(file))
    return scenario, text


def _load(file: Path, text: str, sets: list[str] | tuple[str, ...],
          method: str | None) -> tuple[Scenario, Located, list[ov.Override]]:
    """The scenario of ``text`` with the ``--set`` items applied, its positions, the items.

    Raises:
        ScenarioError: every problem of the file (its sections too) and of the items.
    """
    overrides, problems = ov.parse_all(sets)
    good, more = ov.checked(overrides, Scenario)
    problems += more
    try:
        scenario, located = load_model_text(text, Scenario, filename=str(file), strict=True)
    except ScenarioError as exc:  # also report the sections checked after the schema
        if method is not None:
            try:
                check_method(method, where="--method")
            except ScenarioError as bad:
                problems += bad.problems
        raise ScenarioError([*exc.problems, *_section_problems(text, str(file)),
                             *problems]) from None
    try:
        scenario = ov.override_model(scenario, good, strict=True)
    except ScenarioError as exc:
        problems += exc.problems
    if problems:
        raise ScenarioError(list(dict.fromkeys(problems)))
    return scenario, located, overrides


def _options(scenario: Scenario, *, seed: int | None, duration: float | None,
             method: str | None) -> Scenario:
    """``scenario`` with ``--seed``, ``--duration`` and ``--method`` applied."""
    changes: dict[str, Any] = {}
    if seed is not None:
        changes["seed"] = seed
    if duration is not None:
        changes["duration"] = duration
    if method is not None and method != scenario.controller.method:
        check_method(method, where="--method")
        kept, dropped = params_for(method, scenario.controller.params)
        if dropped:
            print(f"note: --method {method} ignores the file's parameter(s) "
                  f"{', '.join(dropped)}", file=sys.stderr)
        changes["controller.method"] = method
        changes["controller.params"] = kept
    if not changes:
        return scenario
    try:
        return override(scenario, **changes)
    except ScenarioError as exc:  # name the option, not the key it overrides
        flags = {"seed": "--seed", "duration": "--duration"}
        raise ScenarioError([
            next((f"{flag}:{p[len(key) + 1:]}" for key, flag in flags.items()
                  if p.startswith(f"{key}:")), f"command line: {p}")
            for p in exc.problems]) from None


def _check_sections(scenario: Scenario, located: Located, overrides: list[ov.Override],
                    filename: str) -> None:
    """The checks after the schema: the controller, the memory, the vision section.

    A section a ``--set`` changed is blamed on that ``--set``: the file's positions would
    point at the wrong value.
    """
    touched = {o.path[0] for o in overrides}
    if "controller" in touched:
        mine = [o for o in overrides if o.path[0] == "controller"]
        bad = controller_problems(scenario.controller, None)
        if bad:
            raise ScenarioError([ov.blame(mine, p.path, p.message) for p in bad])
    else:
        check_controller(scenario, filename=filename, located=located)
    from ecosim.scenario.limits import memory_problems

    too_big = memory_problems(scenario, located)
    if too_big:
        raise ScenarioError([p.format(filename) for p in too_big])
    if scenario.vision is not None:
        if "vision" in touched:
            _check_vision(scenario.vision, Located(), "--set " + next(
                o.text for o in reversed(overrides) if o.path[0] == "vision"), positions=False)
        else:
            _check_vision(scenario.vision, located, filename)


def _section_problems(text: str, filename: str) -> list[str]:
    """Problems of the controller and vision sections of a file the schema refused.

    These sections are checked by building a controller and with the tracker's model,
    which normally happens after the schema accepts the file; here they are checked on
    their own so that a bad ``method`` is reported with the other problems.
    """
    from pydantic import ValidationError

    from ecosim.scenario.schema import ControllerSpec
    from ecosim.scenario.yamlpos import parse

    located = parse(text)
    data = located.data if isinstance(located.data, dict) else {}
    out: list[str] = []
    section = data.get("controller")
    if isinstance(section, dict):
        try:
            spec = ControllerSpec.model_validate(section, strict=True)
        except ValidationError:
            spec = None  # the schema's own problems already name it
        if spec is not None:
            out += [p.format(filename) for p in controller_problems(spec, located)]
    if isinstance(data.get("vision"), dict):
        try:
            _check_vision(data["vision"], located, filename)
        except ScenarioError as exc:
            out += exc.problems
    return out


def _check_vision(section: dict[str, Any], located: Any, filename: str, *,
                  positions: bool = True) -> None:
    """A scenario's ``vision:`` section is checked with the tracker's own model, in place."""
    try:
        from vision.config import VisionConfig
    except ImportError:  # pragma: no cover - an older vision package: the tracker checks it
        return
    problems = section_problems(section, VisionConfig, located, ("vision",))
    if problems:
        raise ScenarioError([p.format(filename) if positions else
                             f"{filename}: {format_path(p.path)}: {p.message}" for p in problems])


_HAZARDS = (("storms", "storms"), ("lightning_strikes", "lightning strikes"),
            ("emf_faults", "EMF faults"), ("adversary_attacks", "adversary attacks"))


def _stat_lines(stats: dict[str, Any]) -> list[tuple[str, str]]:
    """The headline counters (every counter is in the manifest)."""
    rows = []
    if "swarms_formed" in stats:
        rows.append(("swarms formed", str(stats["swarms_formed"])))
    lost = stats.get("bots_lost")
    if isinstance(lost, dict):
        total = sum(lost.values())
        detail = ", ".join(f"{k} {v}" for k, v in sorted(lost.items()) if v)
        rows.append(("bots lost", f"{total}" + (f" ({detail})" if detail else "")))
    elif lost is not None:
        rows.append(("bots lost", str(lost)))
    if "towers_inspected" in stats:
        rows.append(("towers inspected", str(stats["towers_inspected"])))
    hazards = [(label, stats[key]) for key, label in _HAZARDS if key in stats]
    if hazards:
        rows.append(("hazards", ", ".join(f"{label} {v}" for label, v in hazards)))
    return rows


def _state_lines(steps: dict[int, int]) -> list[tuple[str, str]]:
    """State occupancy: the share of decision steps in each Table 4 state, and what is missing."""
    total = sum(steps.values())
    if not total:
        return []
    share = " ".join(f"{k}:{100 * v / total:.1f}%" for k, v in sorted(steps.items()))
    swarm = list(range(17))  # Table 4's swarm states 0-16 (17: not in a swarm)
    missing = [k for k in swarm if not steps.get(k)]
    seen = f"{len(swarm) - len(missing)} of 17 swarm states (0-16) occur"
    if missing:
        seen += f"; never: {', '.join(map(str, missing))}"
    return [("states", f"{share} of {total} decision steps"), ("", seen)]


def _listing(run_dir: Path) -> list[str]:
    return [p.name + ("/" if p.is_dir() else "") for p in sorted(run_dir.iterdir())
            if not p.name.startswith(".")]


def _mean_reward_text(mr: float, without: int) -> str:
    text = "n/a" if math.isnan(mr) else f"{mr:.4f} per episode"
    if without:
        text += f" ({without} episode{'s' if without != 1 else ''} without a decision left out)"
    return text


def summary(result: RunResult, scenario: Scenario) -> str:
    """The few lines printed when a run ends."""
    mr = result.mean_reward
    rows = [
        ("episodes", str(len(result.episodes))),
        ("sim time", f"{result.sim_time:.1f} s"),
        ("wall time", f"{result.wall_time:.2f} s"),
        ("speed", f"{result.speed:.1f} sim s per wall s"),
        *_stat_lines(result.stats),
        ("mean reward", _mean_reward_text(mr, result.episodes_without_reward)),
        *_state_lines(result.state_steps),
        ("files", f"{result.run_dir}/  ({', '.join(_listing(result.run_dir))})"),
    ]
    for name, status in result.companions.items():
        rows.append((name, status))
    head = (f"run {result.status}: {scenario.name} (seed {scenario.seed}, "
            f"method {scenario.controller.method})")
    if result.reason:
        head += f": {result.reason}"
    width = max(len(k) for k, _ in rows)
    return "\n".join([head, *(f"  {k:<{width}}  {v}" for k, v in rows)])


def _companions(scenario: Scenario, text: str) -> dict[str, Any]:
    if scenario.vision is None:
        return {}
    try:
        import vision
    except ImportError:  # pragma: no cover - vision is part of the distribution
        spawn = None
    else:
        spawn = getattr(vision, "spawn_tracker", None)
    if spawn is None:
        print("warning: the scenario has a vision section but this build has no tracker "
              "(vision.spawn_tracker); running the ecosystem only", file=sys.stderr)
        return {}
    section = dict(scenario.vision)
    extras = {"scenario": scenario.name, "scenario_text": text}
    accepted = inspect.signature(spawn).parameters
    extras = {k: v for k, v in extras.items() if k in accepted}

    def start(run_dir: Path):
        # the tracker keeps its own records (manifest, ethograms) in a subdirectory
        return spawn(section, run_dir / TRACKER_DIR, duration=scenario.duration,
                     seed=scenario.seed, **extras)

    return {"tracker": start}


class _Bar:
    """A rich progress bar on stderr over simulated time."""

    def __init__(self, total: float) -> None:
        from rich.console import Console
        from rich.progress import (
            BarColumn,
            Progress,
            TextColumn,
            TimeElapsedColumn,
            TimeRemainingColumn,
        )

        self.progress = Progress(
            TextColumn("[bold]simulating"), BarColumn(),
            TextColumn("{task.completed:.1f}/{task.total:.0f} sim s"),
            TimeElapsedColumn(), TimeRemainingColumn(),
            console=Console(file=sys.stderr), transient=True)
        self.task = self.progress.add_task("sim", total=total)

    def __enter__(self) -> _Bar:
        self.progress.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.progress.stop()

    def __call__(self, t: float) -> None:
        self.progress.update(self.task, completed=t)


def run(
    file: Annotated[Path, typer.Argument(help="Scenario YAML file.")],
    seed: Annotated[int | None, typer.Option(min=0, help="Override the scenario's seed.")] = None,
    duration: Annotated[float | None, typer.Option(
        help="Override the simulated duration (s, > 0).")] = None,
    out: Annotated[Path | None, typer.Option(
        help="Parent folder of the run directory (default: the scenario's output.dir).")] = None,
    method: Annotated[str | None, typer.Option(
        help="Learning method: a name learning.make knows, an installed ecosim.controllers "
             "entry point, or module:Class.")] = None,
    quiet: Annotated[bool, typer.Option("--quiet", "-q", help="No progress bar.")] = False,
    no_plots: Annotated[bool, typer.Option(
        "--no-plots", help="Do not draw RUN/summary.png at the end.")] = False,
    sets: SetOption = None,
) -> None:
    """Run a scenario: one Parquet ethogram per episode, trajectories, events, a manifest
    and a summary picture (summary.png)."""
    try:
        scenario, text = prepare(file, seed=seed, duration=duration, method=method,
                                 sets=sets or ())
    except ScenarioError as exc:
        raise refuse(exc, str(file)) from None
    runner = Run(scenario, scenario_text=text, scenario_file=file, out=out,
                 companions=_companions(scenario, text), argv=sys.argv,
                 overrides=list(sets or ()))
    if not quiet and sys.stderr.isatty():
        with _Bar(scenario.duration) as bar:
            result = runner.execute(on_progress=bar)
    else:
        result = runner.execute()
    if not no_plots:
        _summary_picture(result.run_dir)
    print(summary(result, scenario))
    if result.status == "failed":
        print(f"error: run failed: {result.reason} (traceback in {result.run_dir}/manifest.json)",
              file=sys.stderr)
    raise typer.Exit(EXIT_STATUS[result.status])


def _summary_picture(run_dir: Path) -> None:
    """Draw RUN/summary.png; a failure is a warning (the run's files are what matter)."""
    from ecosim.replay.summary import write_summary

    try:
        write_summary(run_dir)
    except Exception as exc:  # noqa: BLE001 - never fail a finished run over its picture
        print(f"warning: summary.png not drawn: {type(exc).__name__}: {exc}", file=sys.stderr)


def validate(
    file: Annotated[Path, typer.Argument(help="Scenario YAML file.")],
    method: Annotated[str | None, typer.Option(help="Check with this learning method.")] = None,
    sets: SetOption = None,
    print_: Annotated[bool, typer.Option(
        "--print", help="Print the resolved scenario (overrides applied, every default "
                        "filled in) as YAML on stdout.")] = False,
) -> None:
    """Check a scenario file without running it (exit 2 with every problem listed)."""
    try:
        scenario, _ = prepare(file, method=method, sets=sets or ())
    except ScenarioError as exc:
        raise refuse(exc, str(file)) from None
    if print_:
        import yaml

        print(yaml.safe_dump(scenario.model_dump(mode="json"), sort_keys=False,
                             allow_unicode=True), end="")
        return
    lines = sum(len(line.towers) for line in scenario.world.lines)
    print(f"{file}: ok: scenario {scenario.name!r}, {scenario.bots.count} bots, "
          f"{sum(a.count for a in scenario.adversaries)} adversaries, "
          f"{len(scenario.world.lines)} lines ({lines} towers), {scenario.duration:g} s, "
          f"method {scenario.controller.method}")


def docs(
    out: Annotated[Path | None, typer.Option(
        help="Where to write (default docs/scenarios.md).")] = None,
) -> None:
    """Regenerate docs/scenarios.md from the scenario schema."""
    from ecosim.scenario import docs as scenario_docs

    print(scenario_docs.write(out) if out else scenario_docs.write())


def register(app: typer.Typer) -> None:
    """Add ``run``, ``validate`` and ``docs`` to the ``ecosim`` command."""
    app.command("run")(run)
    app.command("validate")(validate)
    app.command("docs")(docs)
