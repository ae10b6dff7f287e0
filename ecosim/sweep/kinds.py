"""Run kinds: what one task of a sweep is, and how its configuration is built.

The sweep engine knows nothing of towers or cameras.  A *kind* names two functions,
each as a ``"module:function"`` string so that a task stays a small picklable dict and
the function is imported in the worker process that runs it:

* ``prepare(base, overrides, *, method, params, seed, duration) -> dict`` builds the
  validated, JSON-able configuration of one run (in the client, before anything runs);
  it raises :class:`KindProblem` naming the key paths it refuses.
* ``run(config, task_dir) -> dict`` runs it, writing a run directory inside ``task_dir``
  (``manifest.json`` + ``ethograms/``), and returns small metadata: at least ``status``
  and ``run_dir``.

``ecosystem`` is registered here; the CLI registers ``tracker`` (the ecosystem package may
not import the tracker's).
"""

from __future__ import annotations

import functools
import importlib
import json
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ecosim.errors import EcosimError, Problem, ProblemsError

__all__ = [
    "Kind",
    "KindProblem",
    "deep_merge",
    "get_kind",
    "kind_names",
    "register_kind",
    "resolve",
]


class KindProblem(ProblemsError):
    """A run configuration is refused.

    Args:
        problems: (key path, message) pairs; each becomes a :class:`Problem` with no file.
    """

    separator = "; "

    def __init__(self, problems: list[tuple[tuple[Any, ...], str]]) -> None:
        super().__init__(Problem(m, p, line=f"{'.'.join(map(str, p)) or '<top>'}: {m}")
                         for p, m in problems)


@dataclass(frozen=True)
class Kind:
    """A registered run kind (see the module docstring)."""

    name: str
    prepare: str
    run: str


_KINDS: dict[str, Kind] = {}


def register_kind(name: str, *, prepare: str, run: str) -> Kind:
    """Register (or replace) the run kind ``name``; both arguments are ``module:function``."""
    for ref in (prepare, run):
        if ref.count(":") != 1:
            raise ValueError(f"expected 'module:function' (got {ref!r})")
    kind = Kind(name, prepare, run)
    _KINDS[name] = kind
    return kind


def kind_names() -> list[str]:
    """The registered kinds, sorted."""
    return sorted(_KINDS)


def get_kind(name: str) -> Kind:
    """The kind ``name``; :class:`EcosimError` listing the known ones if unregistered."""
    try:
        return _KINDS[name]
    except KeyError:
        raise EcosimError(
            f"unknown run kind {name!r}; expected one of {', '.join(kind_names())}") from None


def resolve(ref: str) -> Callable[..., Any]:
    """Import ``module:function`` and return the function."""
    module, _, attr = ref.partition(":")
    return getattr(importlib.import_module(module), attr)


def deep_merge(base: dict[str, Any], changes: Mapping[str, Any]) -> dict[str, Any]:
    """``base`` with ``changes`` merged in: nested mappings merge, anything else replaces.

    A dotted key (``"bots.count": 30``) is the same as the nested form.
    """
    out = dict(base)
    for key, value in changes.items():
        if isinstance(key, str) and "." in key:
            head, rest = key.split(".", 1)
            value, key = {rest: value}, head
        if isinstance(value, Mapping) and isinstance(out.get(key), Mapping):
            out[key] = deep_merge(dict(out[key]), value)
        else:
            out[key] = value
    return out


# -- the ecosystem kind ------------------------------------------------------------
@functools.lru_cache(maxsize=8)
def _base_scenario_cached(base: str | None, mtime: float) -> str:
    from ecosim.scenario import Scenario, load

    scenario = load(base) if base else Scenario()
    return json.dumps(scenario.model_dump(mode="json"))


def _base_scenario(base: str | None) -> dict[str, Any]:
    """The base scenario as plain data (each file read and validated once)."""
    mtime = Path(base).stat().st_mtime if base else 0.0
    return json.loads(_base_scenario_cached(base, mtime))


def prepare_ecosystem(base: str | None, overrides: Mapping[str, Any], *, method: str,
                      params: Mapping[str, Any], seed: int,
                      duration: float | None) -> dict[str, Any]:
    """The scenario of one ecosystem run: base file, overrides, then method, seed, duration."""
    from pydantic import ValidationError

    from ecosim.scenario import Scenario, check_controller
    from ecosim.scenario.loader import problems_from_validation
    from ecosim.scenario.yamlpos import Located

    data = deep_merge(_base_scenario(base), overrides)
    data = deep_merge(data, {"seed": seed, "controller": {"method": method}})
    data["controller"]["params"] = dict(params)  # the sweep's parameters replace the base's
    if duration is not None:
        data["duration"] = duration
    try:
        sc = Scenario.model_validate(data)
    except ValidationError as exc:
        raise KindProblem([(p.path, p.message)
                           for p in problems_from_validation(exc, Scenario, Located())]) from None
    try:
        check_controller(sc)
    except EcosimError as exc:
        raise KindProblem([(("controller", "params"), str(exc))]) from None
    return sc.model_dump(mode="json")


def run_ecosystem(config: Mapping[str, Any], task_dir: Path) -> dict[str, Any]:
    """Run one ecosystem scenario into ``task_dir``; return status and small metadata."""
    import yaml

    from ecosim.run import Run
    from ecosim.scenario import Scenario

    sc = Scenario.model_validate(dict(config))
    result = Run(sc, scenario_text=yaml.safe_dump(dict(config), sort_keys=False),
                 out=task_dir, writer="inline").execute()
    return {"status": result.status, "run_dir": str(result.run_dir), "reason": result.reason,
            "episodes": len(result.episodes), "sim_time": result.sim_time,
            "wall_time": result.wall_time}


register_kind("ecosystem", prepare="ecosim.sweep.kinds:prepare_ecosystem",
              run="ecosim.sweep.kinds:run_ecosystem")
