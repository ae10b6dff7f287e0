"""Load a YAML file into any pydantic model, with every problem named by file, line and key.

:func:`load_model` is generic (the tracker's YAML uses it as well as the scenario): the file
is parsed with the safe loader (:mod:`ecosim.scenario.yamlpos`), validated by the model,
and every problem -- YAML syntax, duplicate keys, unknown keys (with a "did you mean"),
wrong types, out-of-range values, impossible combinations -- is reported at once as::

    storm.yaml:12:5: bots.swarm.max_size: expected at least min_size (2) (got 1)

Model validators that check a combination raise ``ValueError("rel.key.path: message")``;
the leading dotted path (relative to the model that raised) is used to point at the key.
"""

from __future__ import annotations

import difflib
import re
import types
import typing
from pathlib import Path as FsPath
from typing import Any, TypeVar

from pydantic import BaseModel, ValidationError

from ecosim.errors import ScenarioError
from ecosim.scenario.yamlpos import Located, Path, Problem, parse

__all__ = ["load_model", "load_model_text", "problems_from_validation", "section_problems"]

M = TypeVar("M", bound=BaseModel)

_REL_PATH = re.compile(r"^([A-Za-z_][\w]*(?:\.(?:[A-Za-z_]\w*|\d+))*): (.*)$", re.DOTALL)

_BOUNDS = {
    "greater_than": ("gt", "a number > {}"),
    "greater_than_equal": ("ge", "a number >= {}"),
    "less_than": ("lt", "a number < {}"),
    "less_than_equal": ("le", "a number <= {}"),
}


def _unwrap(annotation: Any) -> list[Any]:
    """The classes an annotation may hold (Optional, unions, Annotated unwrapped)."""
    origin = typing.get_origin(annotation)
    if origin is typing.Annotated:
        return _unwrap(typing.get_args(annotation)[0])
    if origin in (typing.Union, types.UnionType):
        out = []
        for a in typing.get_args(annotation):
            out.extend(_unwrap(a))
        return out
    return [annotation]


def _child(annotation: Any, key: str | int) -> Any:
    """The annotation found one step down ``key`` from ``annotation``, or None."""
    for a in _unwrap(annotation):
        if isinstance(a, type) and issubclass(a, BaseModel):
            if isinstance(key, str) and key in a.model_fields:
                return a.model_fields[key].annotation
            continue
        origin = typing.get_origin(a)
        args = typing.get_args(a)
        if origin in (list, tuple, set, frozenset) and isinstance(key, int) and args:
            return args[0]
        if origin is dict and len(args) == 2:
            return args[1]
    return None


def _model_at(model_cls: type[BaseModel], path: Path) -> type[BaseModel] | None:
    """The model class that validates the mapping at ``path``, if there is one."""
    annotation: Any = model_cls
    for key in path:
        annotation = _child(annotation, key)
        if annotation is None:
            return None
    for a in _unwrap(annotation):
        if isinstance(a, type) and issubclass(a, BaseModel):
            return a
    return None


def _got(value: Any) -> str:
    text = f"{value:g}" if isinstance(value, float) else repr(value)
    if isinstance(value, dict):
        text = "a mapping"
    elif isinstance(value, list):
        text = "a list"
    return text if len(text) <= 60 else text[:57] + "..."


def _clean_loc(loc: tuple[Any, ...]) -> Path:
    """Pydantic adds tags such as ``function-after[...]`` to a loc for validated unions."""
    return tuple(p for p in loc if isinstance(p, int) or "[" not in str(p))


def _describe(err: dict[str, Any], model_cls: type[BaseModel]) -> tuple[Path, str, bool]:
    """(key path, message, points at the key) for one pydantic error."""
    path = _clean_loc(err["loc"])
    kind = err["type"]
    value = err.get("input")
    ctx = err.get("ctx") or {}
    if kind == "extra_forbidden":
        parent = _model_at(model_cls, path[:-1])
        known = sorted(parent.model_fields) if parent is not None else []
        msg = f"unknown key (got {path[-1]!r})"
        close = difflib.get_close_matches(str(path[-1]), known, n=1, cutoff=0.6)
        if close:
            msg += f"; did you mean {close[0]!r}?"
        elif known:
            msg += f"; expected one of: {', '.join(known)}"
        return path, msg, True
    if kind == "missing":
        return path, "required key is missing", True
    if kind in _BOUNDS:
        name, text = _BOUNDS[kind]
        bound = ctx.get(name)
        bound = f"{bound:g}" if isinstance(bound, float) else bound
        return path, f"expected {text.format(bound)} (got {_got(value)})", False
    if kind in ("value_error", "assertion_error"):
        text = str(ctx.get("error", err["msg"]))
        m = _REL_PATH.match(text)
        if m:
            rel = tuple(int(p) if p.isdigit() else p for p in m.group(1).split("."))
            return (*path, *rel), m.group(2), False
        return path, text, False
    msg = err["msg"]
    if msg.startswith("Input should be "):
        msg = "expected " + msg[len("Input should be "):]
    elif msg.startswith("Value error, "):
        msg = msg[len("Value error, "):]
    return path, f"{msg} (got {_got(value)})", False


def problems_from_validation(
    exc: ValidationError, model_cls: type[BaseModel], located: Located
) -> list[Problem]:
    """Turn a pydantic :class:`ValidationError` into positioned :class:`Problem` items."""
    out = []
    for err in exc.errors():
        path, msg, at_key = _describe(err, model_cls)
        out.append(Problem(located.mark(path, key=at_key), path, msg))
    return out


def section_problems(
    value: Any, model_cls: type[BaseModel], located: Located, prefix: Path, *,
    strict: bool = False,
) -> list[Problem]:
    """Validate the mapping found at ``prefix`` of a parsed file as ``model_cls``.

    For sections whose model lives elsewhere (the CLI checks a scenario's ``vision:``
    section with the tracker's model): the problems carry the file positions and the full
    key path (``vision.camera.fps``).
    """
    try:
        model_cls.model_validate(value if value is not None else {}, strict=strict)
    except ValidationError as exc:
        out = []
        for err in exc.errors():
            path, msg, at_key = _describe(err, model_cls)
            full = (*prefix, *path)
            out.append(Problem(located.mark(full, key=at_key), full, msg))
        return out
    return []


def load_model_text(
    text: str, model_cls: type[M], *, filename: str = "<string>", strict: bool = False
) -> tuple[M, Located]:
    """Validate YAML ``text`` as ``model_cls``; return the model and the positions.

    Args:
        text: the YAML document.
        model_cls: the pydantic model (its ``extra="forbid"`` makes unknown keys errors).
        filename: the name used in messages.
        strict: refuse type coercions (``"5"`` for an int, ``true`` for a number).

    Raises:
        ScenarioError: with every problem, one ``file:line:col: key: what`` line each.
    """
    located = parse(text)
    problems = list(located.problems)
    data = located.data
    if data is None and not problems:
        data = {}
    if problems and data is None:
        raise ScenarioError([p.format(filename) for p in problems])
    if not isinstance(data, dict):
        problems.append(Problem(located.mark(()), (),
                                f"expected a mapping of keys at the top (got {_got(data)})"))
        raise ScenarioError([p.format(filename) for p in problems])
    try:
        model = model_cls.model_validate(data, strict=strict)
    except ValidationError as exc:
        # a value already refused while parsing (a tag, a duplicate) is not reported twice
        refused = [r for r in located.refused if r]
        problems.extend(
            p for p in problems_from_validation(exc, model_cls, located)
            if not any(p.path[:len(r)] == r for r in refused))
        model = None
    if problems or model is None:
        problems.sort(key=lambda p: (p.mark.line, p.mark.col))
        raise ScenarioError([p.format(filename) for p in problems])
    return model, located


def load_model(path: str | FsPath, model_cls: type[M], *, strict: bool = False) -> M:
    """Read the YAML file ``path`` and validate it as ``model_cls``.

    Every problem is collected and raised together as one :class:`ScenarioError` whose
    lines read ``file:line:col: key.path: what was expected (got what)``.

    Args:
        path: the YAML file.
        model_cls: any pydantic model; ``extra="forbid"`` on it makes unknown keys errors
            (with a "did you mean" when a known key is close).
        strict: refuse type coercions (``"5"`` for an int, ``true`` for a number).
    """
    return load_model_text(read_text(path), model_cls, filename=str(path), strict=strict)[0]


#: Largest scenario (or tracker, or sweep) file read; bigger files are refused unread.
MAX_FILE_BYTES = 2**20


def read_text(path: str | FsPath) -> str:
    """The text of ``path``, or a :class:`ScenarioError` saying why it cannot be read.

    Only a regular file of at most :data:`MAX_FILE_BYTES` is read (a FIFO would block
    forever, ``/dev/zero`` never ends).
    """
    import os
    import stat

    try:
        st = os.stat(path)
    except FileNotFoundError:
        raise ScenarioError([f"{path}: no such file"]) from None
    except OSError as exc:
        raise ScenarioError([f"{path}: cannot read: {exc.strerror or exc}"]) from None
    if stat.S_ISDIR(st.st_mode):
        raise ScenarioError([f"{path}: is a directory, expected a YAML file"])
    if not stat.S_ISREG(st.st_mode):
        kind = ("a FIFO" if stat.S_ISFIFO(st.st_mode) else "a character device"
                if stat.S_ISCHR(st.st_mode) else "a socket" if stat.S_ISSOCK(st.st_mode)
                else "a block device" if stat.S_ISBLK(st.st_mode) else "not a file")
        raise ScenarioError([f"{path}: is {kind}, expected a regular YAML file"])
    limit = f"{MAX_FILE_BYTES / 2**20:g} MB"
    if st.st_size > MAX_FILE_BYTES:
        raise ScenarioError([f"{path}: is {st.st_size / 2**20:.1f} MB; files are limited to "
                             f"{limit}"])
    try:
        with open(path, "rb") as fh:
            raw = fh.read(MAX_FILE_BYTES + 1)
    except OSError as exc:
        raise ScenarioError([f"{path}: cannot read: {exc.strerror or exc}"]) from None
    if len(raw) > MAX_FILE_BYTES:  # grew since stat
        raise ScenarioError([f"{path}: is larger than {limit}; files are limited to {limit}"])
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        before = raw[:exc.start]
        line = before.count(b"\n") + 1
        col = exc.start - (before.rfind(b"\n") + 1) + 1
        raise ScenarioError([f"{path}:{line}:{col}: not UTF-8 text (byte "
                             f"0x{raw[exc.start]:02x})"]) from None
