"""The one exception hierarchy of the project.

``learning`` is the leaf package that every other package imports, so the root of the
hierarchy lives here: ``ecosim``, ``vision`` and ``analysis`` derive their own errors from
:class:`EcosimError`, and the CLI turns any :class:`EcosimError` into a one-line message
with exit status 2 instead of a traceback.
"""

from __future__ import annotations

__all__ = ["EcosimError", "NoActionError", "ParameterError", "UnknownMethodError"]


class EcosimError(Exception):
    """Base class of every error this project raises on purpose."""


class ParameterError(EcosimError, ValueError):
    """A learning parameter is out of range or of the wrong type."""


class NoActionError(EcosimError, ValueError):
    """``act`` was called with an empty A(s)."""


class UnknownMethodError(EcosimError, KeyError):
    """``learning.make`` was given a name it does not know."""

    def __str__(self) -> str:  # KeyError would quote the whole message
        return str(self.args[0]) if self.args else ""
