"""``ecosim.load_scenario``: a scenario from a file (or the defaults), with overrides."""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any, TypeVar

from pydantic import BaseModel

from ecosim.errors import ScenarioError
from ecosim.scenario import check_controller
from ecosim.scenario import overrides as ov
from ecosim.scenario.loader import load_model_text, read_text
from ecosim.scenario.schema import Scenario

__all__ = ["load_scenario"]

M = TypeVar("M", bound=BaseModel)


def _items(overrides: Iterable[str] | Mapping[str, Any]) -> list[ov.Override]:
    if isinstance(overrides, Mapping):
        out = []
        for key, value in overrides.items():
            (o,) = ov.parse([f"{key}=0"])  # the key path, parsed as on the command line
            out.append(ov.Override(f"{key}={value!r}", o.path, value))
        return out
    if isinstance(overrides, str):
        raise TypeError("overrides: expected a list of 'key.path=value' strings or a mapping "
                        f"(got the string {overrides!r}; wrap it in a list)")
    return ov.parse(overrides)


def load_scenario(
    path: str | Path | None = None,
    *,
    overrides: Iterable[str] | Mapping[str, Any] = (),
    schema: type[M] = Scenario,  # type: ignore[assignment]
) -> M:
    """Read and validate a scenario, then apply overrides, exactly as ``ecosim run`` does.

    Args:
        path: the YAML file; ``None`` for the defaults of every key.
        overrides: ``["bots.count=20", "controller.method=mc"]`` (values parsed as YAML,
            as ``--set``) or a mapping ``{"bots.count": 20, "adversaries.0.speed": 2.0}``.
        schema: the model to validate with: :class:`ecosim.Scenario` (the ecosystem) or
            ``vision.TrackerScenario`` (a tracker file such as ``scenarios/metronome.yaml``).

    Returns:
        The validated scenario (a pydantic model; ``.model_dump()`` gives plain data).

    Raises:
        ScenarioError: every problem at once: ``file:line:col: key: ...`` for the file,
            ``--set key=value: ...`` for an override.

    Example::

        >>> sc = ecosim.load_scenario("scenarios/storm.yaml", overrides={"seed": 3})
        >>> sc.seed, sc.bots.count
        (3, 40)
    """
    items = _items(overrides)
    strict = schema is Scenario
    if path is None:
        model = schema.model_validate({})
        located = None
    else:
        model, located = load_model_text(read_text(path), schema, filename=str(path),
                                         strict=strict)
    model = ov.override_model(model, items, strict=strict)
    if isinstance(model, Scenario):
        touched = any(o.path[0] == "controller" for o in items)
        try:
            check_controller(model, filename=None if touched or path is None else str(path),
                             located=None if touched else located)
        except ScenarioError as exc:
            raise ScenarioError(exc.problems) from None
    return model
