"""The sweep file: a base scenario, a grid of methods x parameters x seeds, overrides.

A sweep file is YAML, validated like a scenario (every problem at once, each as
``file:line:col: key.path: what was expected (got what)``)::

    name: thesis-rc
    kind: ecosystem                 # ecosystem | tracker (what one run is)
    scenario: ../thesis.yaml        # base scenario, relative to this file (default: defaults)
    duration: 600                   # simulated seconds of every run (overrides the base)
    overrides: {bots: {count: 30}}  # any scenario fields, nested as in the scenario
    seeds: 10                       # 0..9; or a list [3, 5, 8]; or {start: 100, count: 10}
    grid:                           # the figure's panel axes: one panel per combination
      beta: [0.1, 0.5, 0.9]
      alpha: [0.1, 0.9]

Methods:
      irc: {}                       # takes every axis of the grid
      rcrc: {axes: [beta]}          # alpha does not apply to RCRC (Alg. 3)
    runs:                           # optional extra cells, listed one by one
      - {method: irc, params: {beta: 0.3, alpha: 0.5}}

How the grid maps to each method: a method takes the grid axes listed in its ``axes``
(default: all of them) as parameters, plus its fixed ``params``.  It runs once per
combination of *its* axes and seed, and its runs are drawn in every panel whose values
agree on those axes.  So RCRC with ``axes: [beta]`` runs 3 x seeds times, not 6 x seeds,
and the same RCRC curve appears in the alpha = 0.1 and alpha = 0.9 panels of Fig. 13,
compared seed by seed with IRC at that alpha.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from pydantic import BaseModel, ConfigDict, Field, field_validator

from learning.records import check_printable

__all__ = ["MethodSpec", "RunEntry", "SeedRange", "Sweep"]


class _Section(BaseModel):
    model_config = ConfigDict(extra="forbid")


class SeedRange(_Section):
    """Seeds ``start, start + 1, ..., start + count - 1``."""

    start: int = Field(0, ge=0, description="First seed.")
    count: int = Field(ge=1, description="How many seeds.")


class MethodSpec(_Section):
    """How one method takes part in the grid."""

    axes: list[str] | None = Field(
        None, description="Grid axes this method takes as parameters (default: every axis).")
    params: dict[str, Any] = Field(default_factory=dict,
                                   description="Fixed parameters of the method.")
    label: str | None = Field(
        None, description="Name in figures and the report (default: the method upper-cased).")


class RunEntry(_Section):
    """One extra cell listed explicitly: a method and its parameters (all seeds)."""

    method: str = Field(description="Method name known to learning.make.")
    params: dict[str, Any] = Field(default_factory=dict, description="The method's parameters.")
    seeds: list[int] | None = Field(
        None, description="Seeds of this cell (default: the sweep's seeds).")


class Sweep(_Section):
    """A whole sweep file."""

    name: str = Field(min_length=1, max_length=200,
                      description="Sweep name (the default output folder is "
                                  "runs/sweeps/<name>); printable characters.")
    description: str = Field("", description="Free text (which figure it reproduces).")
    kind: str = Field(
        "ecosystem",
        description="What one run is: ecosystem (ecosim run) or tracker (ecosim track).")
    scenario: str | None = Field(
        None, description="Base scenario file, relative to the sweep file (default: every "
                          "field's default).")
    duration: float | None = Field(
        None, gt=0, le=1e8, allow_inf_nan=False,
        description="Duration of every run (s); overrides the base scenario.")
    overrides: dict[str, Any] = Field(
        default_factory=dict,
        description="Scenario fields replaced in every run (nested like the scenario).")
    seeds: int | list[int] | SeedRange = Field(
        10, description="Seeds of every cell: a count N (seeds 0..N-1), a list, or {start, count}.")
    grid: dict[str, list[Any]] = Field(
        default_factory=dict, description="Panel axes: parameter name -> list of values.")
    methods: dict[str, MethodSpec] = Field(
        default_factory=dict, description="Methods in the grid: name -> {axes, params, label}.")
    runs: list[RunEntry] = Field(default_factory=list, description="Extra cells listed one by one.")
    out: str | None = Field(
        None, description="Output folder (default runs/sweeps/<name>); --out overrides.")
    figures: list[int] = Field(
        default_factory=list,
        description="Thesis figure numbers this sweep reproduces (labels only).")
    reward_range: tuple[float, float] = Field(
        (0.0, 1.0), description="Range of the reward function, for the normalised metrics "
                                "(Table 6, Eq. 21: [0, 1]).")

    @field_validator("name")
    @classmethod
    def _printable(cls, v: str) -> str:
        return check_printable(v)  # no terminal escapes echoed from a name

    @field_validator("seeds")
    @classmethod
    def _seeds_positive(cls, v: Any) -> Any:
        if isinstance(v, int) and v < 1:
            raise ValueError(f"a seed count must be at least 1 (got {v})")
        if isinstance(v, list):
            if not v:
                raise ValueError("expected at least one seed (got an empty list)")
            if any(s < 0 for s in v):
                raise ValueError(f"seeds must be >= 0 (got {v})")
            if len(set(v)) != len(v):
                raise ValueError(f"seeds must not repeat (got {v})")
        return v

    @field_validator("grid")
    @classmethod
    def _grid_values(cls, v: dict[str, list[Any]]) -> dict[str, list[Any]]:
        for k, vals in v.items():
            if not vals:
                raise ValueError(f"{k}: expected at least one value (got an empty list)")
        return v

    def seed_list(self) -> list[int]:
        """The seeds as a list."""
        s = self.seeds
        if isinstance(s, int):
            return list(range(s))
        if isinstance(s, SeedRange):
            return list(range(s.start, s.start + s.count))
        return list(s)

    def output_dir(self, base: Path | None = None) -> Path:
        """The default output folder of the sweep (``out`` or ``runs/sweeps/<name>``)."""
        return Path(self.out) if self.out else Path("runs") / "sweeps" / self.name
