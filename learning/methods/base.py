"""Pieces shared by the seven methods: parameter checks, the softmax actor, rough coverage.

The preference methods (IRC, RCRC, AC, ACRC; Alg. 2-5) share everything but their update
line, so :class:`PreferenceController` owns p(s, a), Gibbs action selection (Eq. 24) and
the ethogram bookkeeping, and a subclass writes only :meth:`PreferenceController._update`.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Hashable, Mapping, Sequence
from typing import Any, ClassVar

from learning.controller import LastAct, Params, StepController, check_range, no_action, recall
from learning.errors import NoActionError, ParameterError
from learning.ethogram import Ethogram
from learning.policies import UniformStream, argmax, sample_softmax
from learning.roughsets import CoverageResult, ethogram_coverage

__all__ = [
    "ABSENT",
    "DEFAULT_ATTRIBUTES",
    "RECORD_P",
    "NoActionError",
    "PreferenceController",
    "PreferenceParams",
    "RoughParams",
    "RoughReference",
    "check_absent",
    "check_attributes",
    "check_choice",
    "check_reference",
    "episode_coverage",
    "unit_interval",
]

DEFAULT_ATTRIBUTES: tuple[str, ...] = ("s", "pc", "a", "p", "r")
"""The condition attributes B of §3.2 (Table 1: B = {s, PC, a, p(s, a), r})."""

REFERENCES = ("action", "overall")
ABSENT = ("keep", "overall")
"""What an action absent from an episode's ethogram gets (the thesis is silent): its
previous value (``"keep"``), or the episode's overall Eq. 26 value (``"overall"``)."""
RECORD_P = ("decision", "updated")
"""When the ethogram's ``p`` is read: at decision time (Table 1) or after the step's update."""


def unit_interval(name: str, value: Any, *, open_low: bool) -> None:
    """Check ``value`` lies in (0, 1] (``open_low``) or [0, 1]."""
    check_range(name, value, 0.0, 1.0, lo_open=open_low)


def check_attributes(value: Any) -> None:
    """Check a condition-attribute list: a non-empty tuple of column names."""
    if (isinstance(value, str) or not isinstance(value, (tuple, list)) or not value
            or not all(isinstance(v, str) for v in value)):
        raise ParameterError(
            f"'attributes' must be a non-empty list of ethogram column names (got {value!r})"
        )


def check_reference(value: Any) -> None:
    """Check the reference-reward mode of RCRC/ACRC."""
    check_choice("reference", value, REFERENCES)


def check_absent(value: Any) -> None:
    """Check the absent-action rule of RCRC/ACRC/EOE."""
    check_choice("absent", value, ABSENT)


def check_choice(name: str, value: Any, choices: Sequence[str]) -> None:
    """Check ``value`` is one of ``choices`` (a string option of a method)."""
    if value not in choices:
        raise ParameterError(
            f"{name!r} must be one of {', '.join(map(repr, choices))} (got {value!r})"
        )


@dataclasses.dataclass(frozen=True, kw_only=True)
class PreferenceParams(Params):
    """Options shared by the preference methods (Alg. 2-5)."""

    record_p: str = "decision"
    """The ethogram's ``p``: ``"decision"`` the p(s, a) the choice was drawn from (Table 1:
    x3's p is x1's p plus x1's reward, the chosen x8 still shows its old p); ``"updated"``
    p(s, a) after the step's update (the chosen row only; rejected rows are unchanged).
    RCRC and ACRC discretise ``p`` into their reference reward, so this changes what they
    learn."""

    def validate(self) -> None:
        check_choice("record_p", self.record_p, RECORD_P)


@dataclasses.dataclass(frozen=True, kw_only=True)
class RoughParams(PreferenceParams):
    """Options of the methods whose reference reward is rough coverage (RCRC, ACRC; Eq. 26)."""

    reference: str = "action"
    """``"action"``: Eq. 26 over the judged action's blocks (§12.1); ``"overall"``: all blocks."""
    attributes: tuple[str, ...] = DEFAULT_ATTRIBUTES
    """Condition attributes B (ethogram columns) of the approximation space (§3.2)."""
    absent: str = "keep"
    """r̄ of an action absent from the last episode's ethogram (the thesis is silent):
    ``"keep"`` its previous value (0 if never seen), ``"overall"`` that episode's overall
    Eq. 26 value (docs/learning.md)."""

    def validate(self) -> None:
        super().validate()
        check_reference(self.reference)
        check_absent(self.absent)
        check_attributes(self.attributes)
        object.__setattr__(self, "attributes", tuple(self.attributes))  # lists from YAML


def episode_coverage(
    ethogram: Ethogram, steps: Sequence[tuple], attributes: Sequence[str]
) -> tuple[CoverageResult, dict[Hashable, float], list[Hashable]]:
    """Rough coverage of a finished episode's ethogram, keyed by the original action labels.

    The ethogram writes non-integer action labels as strings; ``steps`` (the recorder's
    raw step tuples, taken before :meth:`~learning.EthogramRecorder.finish`) map them back.
    Returns the result, ν̄_ac by original label, and the original label of each entry of
    ``result.actions``.
    """
    res = ethogram_coverage(ethogram.columns, tuple(attributes))
    labels = res.actions.tolist()
    if ethogram["a"].dtype.kind != "i":
        original = {str(a): a for st in steps for a in st[3]}
        labels = [original.get(k, k) for k in labels]
    return res, dict(zip(labels, res.per_action.tolist(), strict=True)), labels


class PreferenceController(StepController):
    """A Gibbs-softmax actor over preferences p(s, a), all starting at 0 (Alg. 2-5).

    Subclasses implement :meth:`_update`, returning the new p(s, a) and the reference
    reward in force (written to the ethogram's ``r_ref``).  The ethogram's ``p`` is the
    preference at decision time (Table 1) unless ``params.record_p == "updated"``.
    """

    knowledge_fields: ClassVar[tuple[str, ...]] = ("p",)

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.p: dict[tuple[Hashable, Hashable], float] = {}
        self._u = UniformStream(self.rng)
        self._last: LastAct | None = None
        self._record_updated = getattr(self.params, "record_p", "decision") == "updated"

    def act(
        self, state: Hashable, actions: Sequence[Hashable], *, explore: bool = True
    ) -> Hashable:
        """Draw a from π(s, ·), the softmax of p(s, ·) (Eq. 24); greedy when not exploring."""
        p = self.p
        prefs = [p.get((state, a), 0.0) for a in actions]
        if not prefs:
            raise no_action(state)
        if not explore:
            return actions[argmax(prefs)]
        i = sample_softmax(prefs, self._u())  # Eq. 24
        self._last = LastAct(state, actions, i, values=prefs)
        return actions[i]

    def _observe(self, state: Hashable, action: Hashable, reward: float, next_state: Hashable,
                 pc: Hashable | None, t: float | None, extra: Mapping[str, Any] | None) -> None:
        """Apply the method's update line to p(s, a) and record the step in the ethogram."""
        p = self.p
        actions, i, prefs = recall(self._last, state, action, extend=True,
                                   value=lambda b: p.get((state, b), 0.0))
        self._last = None
        new_p, r_ref = self._update(state, action, reward, next_state, prefs[i])
        if self._record_updated:
            prefs[i] = new_p  # record_p="updated": the chosen row shows p after the update
        self.ethogram.record(t, state, pc, actions, i, prefs, None, reward, r_ref, extra)

    def _update(
        self, s: Hashable, a: Hashable, r: float, s_next: Hashable, p_sa: float
    ) -> tuple[float, float]:  # pragma: no cover - abstract
        raise NotImplementedError

    def end_episode(self) -> Ethogram:
        """Close the episode and return its ethogram (no episodic learning by default)."""
        self._last = None
        return self.ethogram.finish()


class RoughReference:
    """Mixin: the reference reward r̄ from rough coverage (Eq. 26), recomputed per episode.

    ``r_bar`` is the overall Eq. 26 value and ``r_bar_a`` the action-specific one (Eq. 26
    over the blocks of each action, §12.1); both start at 0 (Alg. 3).  An action absent
    from an episode's ethogram has no blocks there, and the thesis does not say what its
    r̄ becomes: with ``params.absent == "keep"`` (the default) it keeps its previous value
    (0 if never seen); with ``"overall"`` it takes the episode's overall Eq. 26 value.
    """

    params: Any
    ethogram: Any
    r_bar: float
    r_bar_a: dict[Hashable, float]

    def _init_reference(self) -> None:
        self.r_bar = 0.0  # Alg. 3: r_bar <- 0
        self.r_bar_a = {}
        self._by_action = self.params.reference == "action"
        self._absent_overall = self.params.absent == "overall"

    def reference(self, a: Hashable) -> float:
        """The reference reward r̄ in force for action ``a``."""
        if not self._by_action:
            return self.r_bar
        # an action without blocks in the last episode: its old value, or the overall one
        return self.r_bar_a.get(a, self.r_bar if self._absent_overall else 0.0)

    def _end_with_coverage(self) -> Ethogram:
        steps = list(self.ethogram.steps())
        eth = self.ethogram.finish()
        if len(eth):
            # Alg. 3/5: extract the ethogram, discretise it, compute r_bar as in Eq. 26
            res, nu_bar, _ = episode_coverage(eth, steps, self.params.attributes)
            self.r_bar = res.overall  # Eq. 26 over all blocks
            if self._absent_overall:  # absent actions fall back to r_bar (see reference)
                self.r_bar_a = dict(nu_bar)  # Eq. 26 over the blocks of each action
            else:  # absent actions keep their previous value
                self.r_bar_a.update(nu_bar)  # Eq. 26 over the blocks of each action
        return eth
