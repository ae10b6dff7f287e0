"""The one exception hierarchy of the project.

``learning`` is the leaf package that every other package imports, so the root of the
hierarchy lives here: ``ecosim``, ``vision`` and ``analysis`` derive their own errors from
:class:`EcosimError`, and the CLI turns any :class:`EcosimError` into a one-line message
with exit status 2 instead of a traceback.
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any

__all__ = [
    "EcosimError",
    "NoActionError",
    "ParameterError",
    "Problem",
    "ProblemsError",
    "UnknownMethodError",
]


class EcosimError(Exception):
    """Base class of every error this project raises on purpose."""


class Problem(str):
    """One positioned problem: the line it prints, carrying its parts.

    A ``Problem`` is the string ``file:line:col: key.path: message`` (parts that are not
    known left out), so code that prints or joins problems needs nothing new, and
    ``where``, ``path`` and ``message`` let code relocate or regroup them.

    Args:
        message: what was wrong: expected what, got what.
        path: the key path, e.g. ``("world", "lines", 0)``.
        where: ``file:line:col`` (or only ``file``), empty when there is no file.
        line: the printed line, when the caller formats the key path its own way.
    """

    message: str
    path: tuple[Any, ...]
    where: str

    def __new__(
        cls, message: str, path: Iterable[Any] = (), where: str = "", *, line: str | None = None
    ) -> Problem:
        path = tuple(path)
        if line is None:
            line = ": ".join(x for x in (where, ".".join(map(str, path)), message) if x)
        self = super().__new__(cls, line)
        self.message, self.path, self.where = message, path, where
        return self


class ProblemsError(EcosimError):
    """Base of the errors that report every problem of an input at once.

    Args:
        problems: the problems, each a :class:`Problem` (a plain string becomes one with
            only a message); ``str(error)`` joins them with ``separator``.
    """

    separator = "\n"

    def __init__(self, problems: Iterable[Problem | str]) -> None:
        self.problems = [p if isinstance(p, Problem) else Problem(p) for p in problems]
        super().__init__(self.separator.join(self.problems))


class ParameterError(EcosimError, ValueError):
    """A learning parameter is out of range or of the wrong type."""


class NoActionError(EcosimError, ValueError):
    """``act`` was called with an empty A(s)."""


class UnknownMethodError(EcosimError, KeyError):
    """``learning.make`` was given a name it does not know."""

    def __str__(self) -> str:  # KeyError would quote the whole message
        return str(self.args[0]) if self.args else ""
