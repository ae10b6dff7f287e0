"""``--set KEY.PATH=VALUE``: command-line overrides of any key of a scenario (or tracker) file.

Each override names a key path (``bots.count``, ``adversaries.0.speed`` or
``adversaries[0].speed``, ``controller.params.beta``) and a value parsed as YAML
(``3``, ``0.5``, ``true``, ``fox``, ``[1, 2]``, ``{count: 3}``).  The path is checked
against the schema (an unknown key gets a "did you mean"), the value is put into the
file's validated data (a mapping is merged into the section it replaces), and the result
is validated exactly as the file is.  Every problem names the override it comes from::

    --set bots.cout=3: unknown key 'cout' (did you mean 'count'?)
    --set bots.count=-4: expected a number >= 0 (got -4)

Overrides apply in the order given; a later one wins.
"""

from __future__ import annotations

import difflib
import re
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import Any, TypeVar

import yaml
from pydantic import BaseModel, ValidationError

from ecosim.errors import ScenarioError
from ecosim.scenario.loader import _child, _unwrap, problems_from_validation
from ecosim.scenario.yamlpos import Located, Path, format_path

__all__ = [
    "Override",
    "apply",
    "blame",
    "checked",
    "key_problems",
    "override_model",
    "parse",
    "parse_all",
    "to_nested",
    "validate",
]

M = TypeVar("M", bound=BaseModel)
_SEGMENT = re.compile(r"[A-Za-z_][\w-]*|\d+")


@dataclass(frozen=True)
class Override:
    """One ``--set`` item: the text as given, its key path and its parsed value."""

    text: str
    path: Path
    value: Any

    def problem(self, message: str, at: Path | None = None) -> str:
        """``--set TEXT: [key.path: ]message`` (the key named when it is not the override's)."""
        where = "" if at is None or tuple(at) == self.path else f"{format_path(at)}: "
        return f"--set {self.text}: {where}{message}"


def _split_path(key: str) -> Path | None:
    parts: list[str | int] = []
    for piece in key.replace("]", "").replace("[", ".").split("."):
        if not _SEGMENT.fullmatch(piece):
            return None
        parts.append(int(piece) if piece.isdigit() else piece)
    return tuple(parts)


def parse(items: Iterable[str]) -> list[Override]:
    """Parse ``KEY.PATH=VALUE`` strings; raise :class:`ScenarioError` listing bad ones."""
    out, problems = parse_all(items)
    if problems:
        raise ScenarioError(problems)
    return out


def parse_all(items: Iterable[str]) -> tuple[list[Override], list[str]]:
    """Parse ``KEY.PATH=VALUE`` strings: (the good ones, a problem line per bad one)."""
    out, problems = [], []
    for text in items:
        key, eq, raw = text.partition("=")
        path = _split_path(key.strip()) if eq else None
        if not path:
            problems.append(f"--set {text}: expected KEY.PATH=VALUE, e.g. "
                            f"--set bots.count=20 (got {text!r})")
            continue
        try:
            value = yaml.safe_load(raw) if raw.strip() else ""
        except yaml.YAMLError as exc:
            problems.append(f"--set {text}: the value is not valid YAML "
                            f"({str(exc).splitlines()[0]})")
            continue
        out.append(Override(text, path, value))
    return out, problems


def key_problems(overrides: Iterable[Override], model_cls: type[BaseModel]) -> list[str]:
    """Problems with the key paths alone, checked against the schema (before any file)."""
    return checked(overrides, model_cls)[1]


def checked(overrides: Iterable[Override], model_cls: type[BaseModel]
            ) -> tuple[list[Override], list[str]]:
    """(the overrides whose key path the schema has, a problem line for each other one)."""
    problems: list[str] = []
    good: list[Override] = []
    for o in overrides:
        before = len(problems)
        annotation: Any = model_cls
        for depth, key in enumerate(o.path):
            models = [a for a in _unwrap(annotation)
                      if isinstance(a, type) and issubclass(a, BaseModel)]
            if models and isinstance(key, str) and key not in models[0].model_fields:
                known = sorted(models[0].model_fields)
                close = difflib.get_close_matches(key, known, n=1, cutoff=0.6)
                hint = (f"did you mean {close[0]!r}?" if close
                        else f"expected one of: {', '.join(known)}")
                problems.append(o.problem(f"unknown key {key!r} ({hint})"))
                break
            if models and isinstance(key, int):
                problems.append(o.problem(f"{format_path(o.path[:depth])} is a section, not a "
                                          f"list (got index {key})"))
                break
            child = _child(annotation, key)
            if child is None:
                if any(a is Any for a in _unwrap(annotation)):
                    break  # a free-form mapping (controller.params, vision): anything goes
                if isinstance(key, str) and any(getattr(a, "__origin__", None) in (list, tuple)
                                                for a in _unwrap(annotation)):
                    problems.append(o.problem(f"{format_path(o.path[:depth])} is a list: "
                                              f"expected an index (got {key!r})"))
                else:
                    problems.append(o.problem(f"{format_path(o.path[:depth])} holds a value, "
                                              f"not keys (got {key!r} below it)"))
                break
            annotation = child
        if len(problems) == before:
            good.append(o)
    return good, problems


def _merge(old: Any, new: Any) -> Any:
    if isinstance(old, Mapping) and isinstance(new, Mapping):
        out = dict(old)
        for k, v in new.items():
            out[k] = _merge(out.get(k), v) if k in out else v
        return out
    return new


def apply(data: dict[str, Any], overrides: Iterable[Override]) -> tuple[dict[str, Any], list[str]]:
    """Put each override's value into a copy of ``data``; (new data, problems)."""
    import copy

    data = copy.deepcopy(data)
    problems = []
    for o in overrides:
        node: Any = data
        ok = True
        for depth, key in enumerate(o.path[:-1]):
            if isinstance(node, list) and not _has(node, key):
                problems.append(_bad_index(o, o.path[:depth], node, key))
                ok = False
                break
            nxt = node[key] if _has(node, key) else None
            if nxt is None and isinstance(node, dict):
                nxt = node[key] = {}
            if not isinstance(nxt, (dict, list)):
                problems.append(o.problem(f"{format_path(o.path[:depth + 1])} holds "
                                          f"{nxt!r}, not keys"))
                ok = False
                break
            node = nxt
        if not ok:
            continue
        last = o.path[-1]
        if isinstance(node, list):
            if not _has(node, last):
                problems.append(_bad_index(o, o.path[:-1], node, last))
                continue
        node[last] = _merge(node[last], o.value) if _has(node, last) else o.value
    return data, problems


def _bad_index(o: Override, at: Path, node: list, key: Any) -> str:
    span = f"an index 0..{len(node) - 1}" if node else "no index (the list is empty)"
    return o.problem(f"{format_path(at)} has {len(node)} item(s): expected {span} (got {key!r})")


def _has(node: Any, key: str | int) -> bool:
    if isinstance(node, dict):
        return key in node
    return isinstance(node, list) and isinstance(key, int) and -len(node) <= key < len(node)


def blame(overrides: list[Override], path: Path, message: str) -> str:
    """The message of a refused value, named by the override that set it."""
    m = re.match(r"unknown key \(got '([^']*)'\); did you mean '([^']*)'\?$", message)
    if m:
        message = f"unknown key {m.group(1)!r} (did you mean {m.group(2)!r}?)"
    best = None
    for o in overrides:  # the last override on (or above, or below) the path set it
        if path[:len(o.path)] == o.path or o.path[:len(path)] == path:
            best = o
    if best is None and len(overrides) == 1:
        best = overrides[0]
    if best is None:  # a combination of values: name every override
        return f"--set {', --set '.join(o.text for o in overrides)}: {format_path(path)}: {message}"
    return best.problem(message, at=path)


def validate(model_cls: type[M], data: dict[str, Any], overrides: list[Override], *,
             strict: bool = False) -> M:
    """Validate ``data`` (a file's data with ``overrides`` applied) as ``model_cls``.

    Raises:
        ScenarioError: every refused value, each named by the override that set it.
    """
    try:
        return model_cls.model_validate(data, strict=strict)
    except ValidationError as exc:
        problems = problems_from_validation(exc, model_cls, Located())
        raise ScenarioError([blame(overrides, p.path, p.message) for p in problems]) from None


def override_model(model: M, overrides: list[Override], *, strict: bool = False) -> M:
    """A copy of the validated ``model`` with ``overrides`` applied and revalidated."""
    if not overrides:
        return model
    overrides, problems = checked(overrides, type(model))
    data, more = apply(model.model_dump(), overrides)
    problems += more
    try:
        out = validate(type(model), data, overrides, strict=strict)
    except ScenarioError as exc:
        problems += exc.problems
    if problems:
        raise ScenarioError(problems)
    return out


def to_nested(overrides: Iterable[Override]) -> dict[str, Any]:
    """The overrides as one nested mapping (for sweeps, whose ``overrides:`` is one).

    Raises:
        ScenarioError: for a list index, which a nested mapping cannot express.
    """
    out: dict[str, Any] = {}
    problems = []
    for o in overrides:
        if any(isinstance(k, int) for k in o.path):
            problems.append(o.problem("a sweep's --set cannot index a list; set the whole "
                                      "list instead (e.g. --set 'adversaries=[{count: 1}]')"))
            continue
        node = out
        for key in o.path[:-1]:
            node = node.setdefault(key, {})
            if not isinstance(node, dict):
                break
        else:
            node[o.path[-1]] = _merge(node.get(o.path[-1]), o.value)
    if problems:
        raise ScenarioError(problems)
    return out


def load_with_overrides(path: Any, model_cls: type[M], sets: Iterable[str], *,
                        strict: bool = False) -> M:
    """Read the YAML file ``path`` as ``model_cls`` and apply ``--set`` items to it.

    Raises:
        ScenarioError: every problem of the file and of the overrides at once.
    """
    from ecosim.scenario.loader import load_model

    overrides, problems = parse_all(sets)
    good, more = checked(overrides, model_cls)
    problems += more
    try:
        model = load_model(path, model_cls, strict=strict)
    except ScenarioError as exc:
        raise ScenarioError([*exc.problems, *problems]) from None
    try:
        model = override_model(model, good, strict=strict)
    except ScenarioError as exc:
        problems += exc.problems
    if problems:
        raise ScenarioError(list(dict.fromkeys(problems)))
    return model
