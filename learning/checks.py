"""Checks of one configuration value against another, shared by the testbeds' schemas.

The ecosystem's scenario schema and the tracker's configuration both refuse, e.g., a
longest episode shorter than the shortest.  A check raises
``ValueError("key: expected at least other (v) (got w)")`` starting with the key it blames,
the form both schemas' loaders turn into ``file:line:col: section.key: ...``.
"""

from __future__ import annotations

__all__ = ["at_least", "at_most"]


def _num(v: float) -> str:
    return f"{v:g}" if isinstance(v, float) else str(v)


def at_least(key: str, value: float, bound_key: str, bound: float) -> None:
    """Raise ValueError unless ``value`` (of ``key``) >= ``bound`` (of ``bound_key``)."""
    if value < bound:
        raise ValueError(f"{key}: expected at least {bound_key} ({_num(bound)}) "
                         f"(got {_num(value)})")


def at_most(key: str, value: float, bound_key: str, bound: float, *, unit: str = "") -> None:
    """Raise ValueError unless ``value`` (of ``key``) <= ``bound`` (of ``bound_key``);
    ``unit`` (e.g. ``"s"``) follows the bound."""
    if value > bound:
        unit = f" {unit}" if unit else ""
        raise ValueError(f"{key}: expected at most {bound_key} ({_num(bound)}{unit}) "
                         f"(got {_num(value)})")
