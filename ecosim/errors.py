"""Errors of the ecosystem package, all rooted in :class:`learning.errors.EcosimError`."""

from __future__ import annotations

from learning.errors import EcosimError, Problem, ProblemsError

__all__ = ["EcosimError", "Problem", "ProblemsError", "ScenarioError"]


class ScenarioError(ProblemsError):
    """A scenario (or sweep) file is invalid.

    Args:
        problems: one per problem, each ``file:line:col: key.path: expected (got ...)``.
    """
