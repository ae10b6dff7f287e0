"""From a sweep file to the list of runs: validation with positions, then expansion.

:func:`load_plan` reads and validates a sweep file and expands it into :class:`RunSpec`
items, one per (method, parameters, seed).  Every run's configuration is built and
validated here, in the client, so a bad override or parameter is refused with its
``file:line:col`` before a single run starts.
"""

from __future__ import annotations

import hashlib
import itertools
import json
from dataclasses import asdict, dataclass, field
from pathlib import Path
from collections.abc import Iterable
from typing import Any

from ecosim.errors import EcosimError, ScenarioError
from ecosim.scenario import method_problem
from ecosim.scenario import overrides as ov
from ecosim.scenario.loader import load_model_text, read_text
from ecosim.scenario.yamlpos import Located, Problem
from ecosim.sweep.kinds import (
    Kind,
    KindProblem,
    deep_merge,
    get_kind,
    kind_names,
    resolve,
)
from ecosim.sweep.schema import Sweep

__all__ = ["Plan", "RunSpec", "load_plan", "run_id"]


def _fmt(v: Any) -> str:
    if isinstance(v, float):
        return f"{v:g}"
    return str(v)


def run_id(method: str, cell: dict[str, Any], seed: int) -> str:
    """The run's directory name: ``irc-beta0.1-alpha0.9-s003``."""
    parts = [method] + [f"{k}{_fmt(v)}" for k, v in cell.items()] + [f"s{seed:03d}"]
    return "-".join(p.replace("/", "_").replace(" ", "_").replace(":", ".") for p in parts)


@dataclass
class RunSpec:
    """One run of a sweep: everything a worker needs, as plain data.

    Attributes:
        run_id: directory name under ``<out>/runs``.
        kind: the run kind (``ecosystem``, ``tracker``).
        runner: ``module:function`` of the kind's run function.
        method, params, seed: the controller and its seed.
        cell: the grid-axis values this run was built from.
        panels: every panel (full grid coordinates) this run is drawn in.
        label: the method's name in figures.
        config: the run's full, validated configuration (the scenario).
        digest: hash of the above; a complete run with another digest is redone.
    """

    run_id: str
    kind: str
    runner: str
    method: str
    params: dict[str, Any]
    seed: int
    cell: dict[str, Any]
    panels: list[dict[str, Any]]
    label: str
    config: dict[str, Any]
    digest: str = ""

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


@dataclass
class Plan:
    """A validated sweep and its runs."""

    sweep: Sweep
    path: Path | None
    text: str
    runs: list[RunSpec] = field(default_factory=list)


def _digest(spec: RunSpec) -> str:
    blob = json.dumps([spec.kind, spec.method, spec.params, spec.seed, spec.config],
                      sort_keys=True, default=str)
    return hashlib.sha256(blob.encode()).hexdigest()[:16]


def _problem(located: Located, path: tuple, msg: str, *, key: bool = False) -> Problem:
    return Problem(located.mark(path, key=key), path, msg)


def _cells(sweep: Sweep, located: Located, problems: list[Problem]):
    """(method, label, cell, fixed params, key path, seeds) for every cell of the sweep."""
    seeds = sweep.seed_list()
    for name, spec in sweep.methods.items():
        axes = list(sweep.grid) if spec.axes is None else spec.axes
        bad = False
        for i, ax in enumerate(axes):
            if ax not in sweep.grid:
                known = ", ".join(sweep.grid) or "none defined"
                problems.append(_problem(located, ("methods", name, "axes", i),
                                         f"expected a grid axis ({known}) (got {ax!r})"))
                bad = True
            elif ax in spec.params:
                problems.append(_problem(located, ("methods", name, "params", ax),
                                         f"{ax!r} is a grid axis of this method; give it in "
                                         "the grid or drop it from axes", key=True))
                bad = True
        if bad:
            continue
        label = spec.label or name.upper()
        for values in itertools.product(*(sweep.grid[a] for a in axes)):
            cell = dict(zip(axes, values))
            yield name, label, cell, dict(spec.params), ("methods", name), seeds
    for i, entry in enumerate(sweep.runs):
        yield (entry.method, entry.method.upper(), dict(entry.params), {}, ("runs", i),
               entry.seeds or seeds)


def _panels(sweep: Sweep, cell: dict[str, Any]) -> list[dict[str, Any]]:
    axes = list(sweep.grid)
    out = []
    for values in itertools.product(*(sweep.grid[a] for a in axes)):
        panel = dict(zip(axes, values))
        if all(panel.get(k) == v for k, v in cell.items() if k in panel):
            out.append(panel)
    return out or [dict(cell)]


def _relocate(problem_path: tuple, where: tuple, sweep: Sweep, located: Located) -> tuple:
    """Where in the sweep file a refused scenario key was set."""
    if problem_path[:1] == ("controller",):
        sub = problem_path[2:] if problem_path[1:2] == ("params",) else ()
        for cand in ((*where, "params", *sub), (*where, "params"), where):
            if cand in located.values:
                return cand
        return where
    if problem_path[:1] == ("duration",) and sweep.duration is not None:
        return ("duration",)
    for n in range(len(problem_path), 0, -1):
        if ("overrides", *problem_path[:n]) in located.values:
            return ("overrides", *problem_path)
        dotted = ".".join(map(str, problem_path[:n]))
        if ("overrides", dotted) in located.values:
            return ("overrides", dotted)
    return ("scenario",) if sweep.scenario else ("overrides",)


def _reduced(sweep: Sweep, cli_sets: list[ov.Override], seeds: int | None,
             duration: float | None) -> Sweep:
    """The sweep with the command line's ``--set``, ``--seeds`` and ``--duration`` applied."""
    if cli_sets:  # --set: more overrides of every run's scenario, after the file's
        sweep = sweep.model_copy(update={"overrides": deep_merge(
            sweep.overrides, ov.to_nested(cli_sets))})
    if seeds is not None:  # a reduced sweep: the first ``seeds`` seeds of the file's
        if seeds < 1:
            raise ScenarioError([f"--seeds: expected at least 1 (got {seeds})"])
        sweep = sweep.model_copy(update={"seeds": sweep.seed_list()[:seeds]})
        sweep.runs = [r.model_copy(update={"seeds": r.seeds[:seeds]}) if r.seeds else r
                      for r in sweep.runs]
    if duration is not None:
        if not duration > 0:
            raise ScenarioError([f"--duration: expected a number > 0 (got {duration})"])
        sweep = sweep.model_copy(update={"duration": float(duration)})
    return sweep


def _kind_and_base(sweep: Sweep, located: Located, base_dir: Path,
                   filename: str) -> tuple[Kind, str | None]:
    """The sweep's run kind and base scenario file; raise if either is wrong, or no runs."""
    problems: list[Problem] = []
    try:
        kind = get_kind(sweep.kind)
    except EcosimError:
        problems.append(_problem(located, ("kind",),
                                 f"expected one of {', '.join(kind_names())} (got {sweep.kind!r})"))
        raise ScenarioError([p.format(filename) for p in problems]) from None
    base = None
    if sweep.scenario:
        base_path = (base_dir / sweep.scenario)
        if not base_path.is_file():
            problems.append(_problem(located, ("scenario",),
                                     f"expected an existing scenario file (got "
                                     f"{sweep.scenario!r}; looked for {base_path})"))
        base = str(base_path)
    if not sweep.methods and not sweep.runs:
        problems.append(_problem(located, (),
                                 "expected at least one method (methods:) or run (runs:)"))
    if problems:
        raise ScenarioError([p.format(filename) for p in problems])
    return kind, base


@dataclass
class _Expansion:
    """Builds every run of a validated sweep, collecting the problems of all of them."""

    sweep: Sweep
    located: Located
    kind: Kind
    base: str | None
    cli_sets: list[ov.Override]
    problems: list[Problem] = field(default_factory=list)
    set_problems: list[str] = field(default_factory=list)
    seen: dict[str, tuple] = field(default_factory=dict)
    runs: list[RunSpec] = field(default_factory=list)

    def expand(self) -> list[RunSpec]:
        """Every run of every cell (the problems stay in ``problems`` and ``set_problems``)."""
        prepare = resolve(self.kind.prepare)
        for method, label, cell, fixed, where, seeds in _cells(self.sweep, self.located,
                                                               self.problems):
            bad = method_problem(method)
            if bad is not None:
                path = (*where, "method") if where[0] == "runs" else where
                self.problems.append(_problem(self.located, path, bad,
                                              key=where[0] == "methods"))
                continue
            params = {**cell, **fixed}
            for seed in seeds:  # the first refused seed stands for the cell's others
                if not self._run(prepare, method, label, cell, params, where, seed):
                    break
        return self.runs

    def _run(self, prepare: Any, method: str, label: str, cell: dict[str, Any],
             params: dict[str, Any], where: tuple, seed: int) -> bool:
        """Add the run of one seed of a cell; False (and its problems noted) if refused."""
        try:
            config = prepare(self.base, self.sweep.overrides, method=method, params=params,
                             seed=seed, duration=self.sweep.duration)
        except KindProblem as exc:
            self._refused(exc, where, cell)
            return False
        except ScenarioError as exc:  # the base scenario file itself is invalid
            self.problems.extend(Problem(self.located.mark(("scenario",)), ("scenario",), line)
                                 for line in exc.problems)
            return False
        in_grid = where[0] == "methods"
        rid = run_id(method, cell if in_grid else params, seed)
        if rid in self.seen:
            self.problems.append(_problem(self.located, where, f"run {rid!r} is listed twice"))
            return False
        self.seen[rid] = where
        spec = RunSpec(rid, self.sweep.kind, self.kind.run, method, params, seed,
                       dict(cell if in_grid else params),
                       _panels(self.sweep, cell) if in_grid else [dict(params)],
                       label, config)
        spec.digest = _digest(spec)
        self.runs.append(spec)
        return True

    def _refused(self, exc: KindProblem, where: tuple, cell: dict[str, Any]) -> None:
        """Note a refused configuration's problems where they were set: a ``--set``, or a
        key of the sweep file."""
        for problem in exc.problems:
            path, msg = tuple(problem.path), problem.message
            if any(path[:len(o.path)] == o.path or o.path[:len(path)] == path
                   for o in self.cli_sets):
                self.set_problems.append(ov.blame(self.cli_sets, path, msg))
                continue
            target = _relocate(path, where, self.sweep, self.located)
            if target[:1] == ("methods",) and cell:
                named = [a for a in cell if repr(a) in msg]
                if named:
                    target = ("grid", named[0])
            self.problems.append(_problem(self.located, target, msg))

    def raise_problems(self, filename: str) -> None:
        """Raise every problem noted, in file order then the ``--set`` ones, if any."""
        if self.problems or self.set_problems:
            unique = {(p.mark.line, p.mark.col, p.message): p for p in self.problems}
            ordered = sorted(unique.values(), key=lambda p: (p.mark.line, p.mark.col))
            raise ScenarioError([p.format(filename) for p in ordered]
                                + list(dict.fromkeys(self.set_problems)))


def plan_from_text(text: str, *, filename: str = "<string>", base_dir: Path | None = None,
                   seeds: int | None = None, duration: float | None = None,
                   sets: Iterable[str] = ()) -> Plan:
    """Validate sweep YAML ``text`` and expand it (see :func:`load_plan`)."""
    cli_sets = ov.parse(sets)
    sweep, located = load_model_text(text, Sweep, filename=filename)
    sweep = _reduced(sweep, cli_sets, seeds, duration)
    kind, base = _kind_and_base(sweep, located, base_dir or Path("."), filename)
    expansion = _Expansion(sweep, located, kind, base, cli_sets)
    runs = expansion.expand()
    expansion.raise_problems(filename)
    return Plan(sweep, None, text, runs)


def load_plan(path: str | Path, *, seeds: int | None = None, duration: float | None = None,
              sets: Iterable[str] = ()) -> Plan:
    """Read the sweep file ``path``, validate it and expand it into runs.

    ``seeds`` keeps only the first that many seeds of every cell, and ``duration``
    replaces the file's duration: a reduced version of a sweep, e.g. to time it.
    ``sets`` are ``--set KEY.PATH=VALUE`` overrides of every run's scenario, applied
    after the file's ``overrides:``.

    Raises:
        ScenarioError: every problem, one ``file:line:col: key: message`` line each
            (including refused overrides and parameters, located where they were set).
    """
    text = read_text(path)
    plan = plan_from_text(text, filename=str(path), base_dir=Path(path).parent, seeds=seeds,
                          duration=duration, sets=sets)
    plan.path = Path(path)
    return plan
