"""YAML into plain Python data, remembering where every key and value sits in the file.

Only PyYAML's safe loader is used (no tags that build Python objects).  The node tree is
composed once and walked here, so that every value's position is known and a mapping that
repeats a key is reported instead of silently keeping the last value.  Problems are
collected, not raised one at a time.

Hostile input is bounded: at most :data:`MAX_VALUES` values after aliases are expanded
(a "billion laughs" alias bomb stops there), at most :data:`MAX_DEPTH` levels of nesting,
and characters YAML does not allow (NUL, ESC, ...) are reported at their line and column.
Numbers follow YAML 1.2 where PyYAML's YAML 1.1 resolver differs: ``1e-3`` is a float
(YAML 1.1 wants a dot in the mantissa and would read a string).
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from typing import Any

import yaml

from learning import errors as _errors

__all__ = ["MAX_DEPTH", "MAX_VALUES", "Located", "Mark", "Problem", "format_path", "parse"]

Path = tuple[str | int, ...]

#: Values a document may hold once its aliases are expanded.
MAX_VALUES = 200_000
#: Levels of nesting a document may have.
MAX_DEPTH = 50

_FLOAT = "tag:yaml.org,2002:float"


class _Loader(yaml.SafeLoader):
    """The safe loader with a YAML 1.2 float resolver (``1e-3``, ``1E5`` are numbers)."""


_Loader.yaml_implicit_resolvers = {
    first: [(tag, rx) for tag, rx in resolvers if tag != _FLOAT]
    for first, resolvers in yaml.SafeLoader.yaml_implicit_resolvers.items()
}
_Loader.add_implicit_resolver(_FLOAT, re.compile(r"""^(?:
     [-+]?(?:[0-9][0-9_]*)\.[0-9_]*(?:[eE][-+]?[0-9]+)?
    |[-+]?(?:[0-9][0-9_]*)(?:[eE][-+]?[0-9]+)
    |[-+]?\.[0-9_]+(?:[eE][-+]?[0-9]+)?
    |[-+]?[0-9][0-9_]*(?::[0-5]?[0-9])+\.[0-9_]*
    |[-+]?\.(?:inf|Inf|INF)
    |\.(?:nan|NaN|NAN))$""", re.VERBOSE), list("-+0123456789."))


class _TooBig(Exception):
    def __init__(self, node: yaml.Node, message: str, path: Path) -> None:
        self.node, self.message, self.path = node, message, path


@dataclass(frozen=True)
class Mark:
    """A 1-based line and column in a file."""

    line: int
    col: int

    @classmethod
    def of(cls, node: yaml.Node | yaml.Mark) -> Mark:
        m = node.start_mark if isinstance(node, yaml.Node) else node
        return cls(m.line + 1, m.column + 1)


@dataclass(frozen=True)
class Problem:
    """One thing wrong with a file: where, which key, and what."""

    mark: Mark
    path: Path
    message: str

    def format(self, filename: str) -> _errors.Problem:
        """``file:line:col: key.path: message``, as a positioned :class:`Problem`."""
        where = f"{filename}:{self.mark.line}:{self.mark.col}"
        key = format_path(self.path)
        line = f"{where}: {key}: {self.message}" if key else f"{where}: {self.message}"
        return _errors.Problem(self.message, self.path, where, line=line)


@dataclass
class Located:
    """Parsed data with the positions of its values and keys.

    Attributes:
        data: plain dicts, lists and scalars (``None`` for an empty document).
        values: key path -> position of the value at that path.
        keys: key path -> position of the mapping key naming that path.
        problems: duplicate keys and syntax errors found while parsing.
        refused: paths whose value was refused while parsing (left as ``None``).
    """

    data: Any = None
    values: dict[Path, Mark] = field(default_factory=dict)
    keys: dict[Path, Mark] = field(default_factory=dict)
    problems: list[Problem] = field(default_factory=list)
    refused: list[Path] = field(default_factory=list)

    def mark(self, path: Path, *, key: bool = False) -> Mark:
        """Position of ``path`` (its key if ``key``), else of its deepest known ancestor."""
        path = tuple(path)
        while True:
            if key and path in self.keys:
                return self.keys[path]
            if path in self.values:
                return self.values[path]
            if not path:
                return Mark(1, 1)
            path = path[:-1]


def format_path(path: Path) -> str:
    """``('world', 'lines', 0, 'towers')`` -> ``world.lines[0].towers``."""
    out = ""
    for p in path:
        if isinstance(p, int):
            out += f"[{p}]"
        else:
            out += f".{p}" if out else str(p)
    return out


class _Walker:
    def __init__(self, loader: yaml.SafeLoader, located: Located) -> None:
        self.loader = loader
        self.located = located
        self.budget = MAX_VALUES

    def scalar(self, node: yaml.ScalarNode) -> Any:
        return self.loader.construct_object(node, deep=True)

    def walk(self, node: yaml.Node, path: Path, depth: int = 0) -> Any:
        self.budget -= 1
        if self.budget < 0:
            raise _TooBig(node, f"more than {MAX_VALUES} values once aliases are expanded "
                                "(an alias bomb?); scenario files are limited to that", path)
        if depth > MAX_DEPTH:  # an alias cycle (&a [*a]) would never end
            raise _TooBig(node, f"nesting deeper than {MAX_DEPTH} levels", path)
        self.located.values[path] = Mark.of(node)
        if node.tag not in self.loader.yaml_constructors:
            self.located.refused.append(path)
            self.located.problems.append(Problem(
                Mark.of(node), path, f"YAML tag {node.tag!r} is not allowed (safe loader: "
                "plain mappings, lists, strings, numbers, booleans and null only)"))
            return None
        if isinstance(node, yaml.MappingNode):
            out: dict[Any, Any] = {}
            for key_node, value_node in self._pairs(node, path):
                key = self.scalar(key_node) if isinstance(key_node, yaml.ScalarNode) else None
                if not isinstance(key, (str, int, float, bool)) or key is None:
                    self.located.problems.append(Problem(
                        Mark.of(key_node), path, f"expected a plain key (got {key_node.id})"))
                    continue
                key = str(key) if not isinstance(key, str) else key
                sub = (*path, key)
                if key in out:
                    first = self.located.keys[sub]
                    self.located.problems.append(Problem(
                        Mark.of(key_node), sub,
                        f"duplicate key (first given at line {first.line}, column {first.col})"))
                    continue
                self.located.keys[sub] = Mark.of(key_node)
                out[key] = self.walk(value_node, sub, depth + 1)
            return out
        if isinstance(node, yaml.SequenceNode):
            return [self.walk(n, (*path, i), depth + 1) for i, n in enumerate(node.value)]
        return self.scalar(node)

    def _pairs(self, node: yaml.MappingNode, path: Path):
        """Key/value node pairs, with YAML merge keys (``<<: *defaults``) expanded first."""
        merged: list[tuple[yaml.Node, yaml.Node]] = []
        own: list[tuple[yaml.Node, yaml.Node]] = []
        for k, v in node.value:
            if k.tag == "tag:yaml.org,2002:merge":
                sources = v.value if isinstance(v, yaml.SequenceNode) else [v]
                for src in sources:
                    if isinstance(src, yaml.MappingNode):
                        merged.extend(src.value)
                    else:
                        self.located.problems.append(Problem(
                            Mark.of(src), path, f"expected a mapping to merge (got {src.id})"))
            else:
                own.append((k, v))
        own_keys = {k.value for k, _ in own if isinstance(k, yaml.ScalarNode)}
        seen: set[Any] = set()
        inherited = []
        for k, v in merged:  # own keys override merged ones; later merges never repeat
            if isinstance(k, yaml.ScalarNode) and (k.value in own_keys or k.value in seen):
                continue
            seen.add(getattr(k, "value", None))
            inherited.append((k, v))
        return inherited + own


def _reader_problem(text: str, exc: yaml.reader.ReaderError) -> Problem:
    """A character YAML refuses (NUL, ESC, ...), at its line and column."""
    pos = exc.position if isinstance(exc.position, int) else 0
    before = text[:pos]
    line = before.count("\n") + 1
    col = pos - (before.rfind("\n") + 1) + 1
    ch = exc.character
    code = f"U+{ord(ch) if isinstance(ch, str) else int(ch):04X}"
    return Problem(Mark(line, col), (), f"character {code} is not allowed in YAML "
                   "(control characters other than tab and newline)")


def parse(text: str) -> Located:
    """Parse YAML ``text`` with the safe loader; never raises for bad YAML.

    Syntax errors come back as a :class:`Problem` at the position PyYAML reports, with
    ``data`` left as ``None``; so do forbidden characters, alias bombs and nesting deeper
    than :data:`MAX_DEPTH`.
    """
    located = Located()
    loader = None

    def fail(mark: Mark, message: str) -> None:
        located.data = None
        located.values.clear()
        located.keys.clear()
        located.problems.append(Problem(mark, (), message))

    try:
        loader = _Loader(text)  # the reader checks the characters here
        node = loader.get_single_node()
        if node is not None:
            located.data = _Walker(loader, located).walk(node, ())
    except yaml.reader.ReaderError as exc:
        fail(_reader_problem(text, exc).mark, _reader_problem(text, exc).message)
    except _TooBig as exc:  # blame the top-level key whose value grew too big
        top = located.keys.get(tuple(exc.path[:1]))
        fail(top or Mark.of(exc.node), (f"{format_path(exc.path[:1])}: " if top else "")
             + exc.message)
    except RecursionError:  # the composer recurses once per level of nesting
        where = Mark(loader.line + 1, loader.column + 1) if loader is not None else Mark(1, 1)
        fail(where, f"nesting deeper than {MAX_DEPTH} levels")
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        what = exc.problem or "invalid YAML"
        if exc.context:
            what = f"{what} ({exc.context})"
        fail(Mark.of(mark) if mark is not None else Mark(1, 1), f"YAML syntax error: {what}")
    except yaml.YAMLError as exc:
        located.problems.append(Problem(Mark(1, 1), (), f"YAML error: {exc}"))
    finally:
        if loader is not None:
            loader.dispose()
    return located
