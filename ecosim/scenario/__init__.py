"""Scenarios: YAML files describing hazards and populations, validated before anything runs.

    >>> from ecosim.scenario import load
    >>> sc = load("scenarios/storm.yaml")          # raises ScenarioError listing every problem

:func:`load_model` is the generic loader behind it, for any pydantic model (the tracker's
YAML uses it too).  The controller section is checked by building one controller, so a
bad method name or parameter is refused with its position, before anything runs.
"""

from __future__ import annotations

from pathlib import Path as FsPath
from typing import Any

import learning
from ecosim.errors import ScenarioError
from ecosim.scenario.loader import load_model, load_model_text, read_text
from ecosim.scenario.schema import ControllerSpec, Scenario
from ecosim.scenario.yamlpos import Located, Mark, Problem, format_path

__all__ = [
    "Scenario",
    "ScenarioError",
    "check_controller",
    "check_method",
    "controller_problems",
    "load",
    "load_model",
    "load_model_text",
    "loads",
    "method_problem",
    "override",
]


def method_problem(name: str) -> str | None:
    """Why ``learning.make`` cannot build method ``name`` (None if it can)."""
    if name in learning.method_names():
        return None
    try:
        learning.method_class(name)
    except learning.UnknownMethodError as exc:
        if ":" in name or "entry point" in str(exc):
            return str(exc)  # a user's module:Class: say what went wrong with it
        return (f"expected one of {', '.join(learning.method_names())}, or 'module:Class' "
                f"for your own controller (got {name!r})")
    return None


def check_method(name: str, *, where: str = "controller.method") -> None:
    """Refuse a method name ``learning.make`` does not know, listing the known ones."""
    problem = method_problem(name)
    if problem is not None:
        raise ScenarioError([f"{where}: {problem}"])


def controller_problems(spec: ControllerSpec, located: Located | None) -> list[Problem]:
    """Problems of a controller section, found by building one controller from it."""

    def problem(path: tuple, msg: str, key: bool = False) -> Problem:
        return Problem(located.mark(path, key=key) if located else Mark(1, 1), path, msg)

    bad = method_problem(spec.method)
    if bad is not None:
        return [problem(("controller", "method"), bad)]
    try:
        learning.make(spec.method, seed=0, decide_by_reward=spec.decide_by_reward, **spec.params)
    except learning.EcosimError as exc:
        text = str(exc)
        named = [k for k in spec.params if repr(k) in text]
        path = ("controller", "params", named[0]) if named else ("controller", "params")
        return [problem(path, f"{text}", key=bool(named) and "unknown" in text)]
    except (TypeError, ValueError) as exc:  # a method whose Params raise plain errors
        return [problem(("controller", "params"), f"{spec.method}: {exc}")]
    except Exception as exc:  # noqa: BLE001 - a user's controller failing to build
        return [problem(("controller", "method"),
                        f"{spec.method}: building one controller failed: "
                        f"{type(exc).__name__}: {exc}")]
    return []


def check_controller(scenario: Scenario, *, filename: str | None = None,
                     located: Located | None = None) -> None:
    """Build one controller from ``scenario.controller`` as a check; raise if it fails.

    Raises:
        ScenarioError: naming ``controller.method`` or ``controller.params.<name>`` (with
            the file position when ``located`` is given).
    """
    problems = controller_problems(scenario.controller, located)
    if problems:
        if filename is None:
            raise ScenarioError([f"{format_path(p.path)}: {p.message}" for p in problems])
        raise ScenarioError([p.format(filename) for p in problems])


def loads(text: str, *, filename: str = "<string>") -> tuple[Scenario, Located]:
    """Validate scenario YAML ``text``; return the scenario and the value positions."""
    scenario, located = load_model_text(text, Scenario, filename=filename, strict=True)
    check_controller(scenario, filename=filename, located=located)
    return scenario, located


def load(path: str | FsPath) -> Scenario:
    """Read and validate the scenario file ``path`` (safe YAML loader only).

    Raises:
        ScenarioError: every problem at once, one ``file:line:col: key.path: what was
            expected (got what)`` line each.
    """
    return loads(read_text(path), filename=str(path))[0]


def override(scenario: Scenario, **changes: Any) -> Scenario:
    """A copy of ``scenario`` with dotted-path fields replaced and revalidated.

    ``override(sc, seed=3, **{"controller.method": "random"})``.  A refused value raises
    :class:`ScenarioError` naming the key.
    """
    data = scenario.model_dump()
    for dotted, value in changes.items():
        node = data
        *parents, last = dotted.split(".")
        for p in parents:
            node = node[p]
        node[last] = value
    from pydantic import ValidationError

    from ecosim.scenario.loader import problems_from_validation

    try:
        out = Scenario.model_validate(data)
    except ValidationError as exc:
        raise ScenarioError([f"{format_path(p.path)}: {p.message}"
                             for p in problems_from_validation(exc, Scenario, Located())]) from None
    return out
