"""``learning.check_controller``: does a class keep the Controller protocol? (like Gymnasium's
``check_env``).

Run it on your own controller before you put it in a scenario::

    >>> import learning
    >>> learning.check_controller(MyController())           # raises ControllerCheckError

It drives the controller through a few episodes of a small random problem whose action
sets differ per state, and checks, in order:

1. ``act(s, A(s))`` returns one of ``A(s)`` (compared by equality, any hashable labels);
2. ``observe(s, a, r, s', pc=, t=, extra=)`` accepts every step, also when a greedy
   query (``explore=False``) came between ``act`` and ``observe``;
3. ``end_episode()`` returns a :class:`learning.Ethogram` with the core columns
   (:data:`learning.CORE_COLUMNS`), one row per action of A(s) for each step, the chosen
   action marked ``d = 1``, the rewards in ``r``, the ``extra`` columns kept;
4. ``act(..., explore=False)`` is greedy and pure: the same answer twice, nothing recorded,
   nothing learned, no random number drawn;
5. ``copy()`` knows the same and then learns on its own; ``save``/``load`` round-trip the
   method, parameters and knowledge (the restored controller acts alike).

Each failure raises :class:`ControllerCheckError` whose message names the check and says
how to fix it.  The controller passed in is trained by the check: pass a fresh one.
"""

from __future__ import annotations

import math
import tempfile
from collections.abc import Hashable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from learning import seeding
from learning.controller import Controller
from learning.errors import EcosimError
from learning.ethogram import CORE_COLUMNS, Ethogram

__all__ = ["ControllerCheckError", "check_controller"]

#: The default problem: states and their action sets A(s) (they differ, and overlap).
DEFAULT_ACTIONS: dict[Hashable, tuple[Hashable, ...]] = {
    0: (0, 1, 2, 3), 1: (0, 1, 2, 3), 2: (1, 2), 3: (0, 3), 4: (0, 1, 2, 3), 5: (2,),
}


class ControllerCheckError(EcosimError):
    """A controller breaks the Controller protocol; the message says what and how to fix it."""


def _fail(check: str, what: str, fix: str) -> ControllerCheckError:
    return ControllerCheckError(f"check_controller: {check}: {what}. Fix: {fix}")


def _same(a: Any, b: Any) -> bool:
    """Equality that also holds for nested containers with numpy values and NaN."""
    if isinstance(a, dict) and isinstance(b, dict):
        return a.keys() == b.keys() and all(_same(a[k], b[k]) for k in a)
    if isinstance(a, (list, tuple)) and isinstance(b, (list, tuple)):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b))
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        return bool(np.array_equal(np.asarray(a), np.asarray(b), equal_nan=True))
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    try:
        return bool(a == b)
    except Exception:  # noqa: BLE001 - incomparable values are different
        return False


def _act(ctl: Controller, s: Hashable, actions: Sequence[Hashable], **kw: Any) -> Hashable:
    try:
        a = ctl.act(s, actions, **kw)
    except TypeError as exc:
        raise _fail("act", f"act(state, actions{', explore=False' if kw else ''}) raised "
                    f"TypeError: {exc}",
                    "define `def act(self, state, actions, *, explore=True)`") from None
    if a not in actions:
        raise _fail("act", f"act({s!r}, {tuple(actions)!r}{', explore=False' if kw else ''}) "
                    f"returned {a!r}, which is not one of the available actions A(s)",
                    "return one element of the `actions` argument (it may differ per state)")
    return a


def _episode(ctl: Controller, rng: np.random.Generator, problem: dict, steps: int,
             t0: float, start: Hashable) -> tuple[list[tuple], Hashable]:
    states = list(problem)
    s = start
    log = []
    for k in range(steps):
        acts = problem[s]
        a = _act(ctl, s, acts)
        if k % 4 == 1:  # a greedy query between act and observe leaves the step alone
            other = states[(states.index(s) + 1) % len(states)]
            _act(ctl, other, problem[other], explore=False)
        s2 = states[int(rng.integers(len(states)))]
        best = states.index(s) % len(acts)  # the best action differs from state to state
        r = float(acts.index(a) == best) + float(rng.normal(0.0, 0.1))
        try:
            ctl.observe(s, a, r, s2, pc=k % 3, t=t0 + 0.2 * k, extra={"size": 2 + k % 3})
        except TypeError as exc:
            raise _fail("observe", f"observe(s, a, r, s', pc=, t=, extra=) raised TypeError: "
                        f"{exc}", "define `def observe(self, state, action, reward, next_state, "
                        "*, pc=None, t=None, extra=None)` and pass pc/t/extra to "
                        "self.ethogram.record(...)") from None
        except Exception as exc:  # noqa: BLE001
            raise _fail("observe", f"observe({s!r}, {a!r}, ...) raised {type(exc).__name__}: "
                        f"{exc}", "observe must accept the action act() returned for this "
                        "state, also when act(..., explore=False) was called in between "
                        "(remember what observe needs only when explore is True)") from None
        log.append((s, a, r, tuple(acts)))
        s = s2
    return log, s


def _check_ethogram(eth: Any, log: list[tuple], decide_by_reward: bool) -> None:
    if not isinstance(eth, Ethogram):
        raise _fail("end_episode", f"end_episode() returned {type(eth).__name__}, not a "
                    "learning.Ethogram", "return self.ethogram.finish() (after your episodic "
                    "learning)")
    if len(eth) == 0 and log:
        raise _fail("end_episode", f"the ethogram is empty after {len(log)} steps",
                    "call self.ethogram.record(t, s, pc, actions, chosen, p, q, r, r_ref, "
                    "extra) once in every observe()")
    missing = [c for c in CORE_COLUMNS if c not in eth]
    if missing:
        raise _fail("end_episode", f"the ethogram lacks the core column(s) {', '.join(missing)}",
                    "record each step with self.ethogram.record(t, s, pc, actions, chosen, p, "
                    "q, r, r_ref, extra) in observe() and return self.ethogram.finish()")
    rows = sum(len(acts) for *_, acts in log)
    if len(eth) != rows:
        raise _fail("end_episode", f"the ethogram has {len(eth)} rows for {len(log)} steps "
                    f"(expected {rows}: one row per action of A(s) each step)",
                    "call self.ethogram.record(...) exactly once per observe(), with the "
                    "step's whole A(s) as `actions`")
    chosen = [a for _, a, _, acts in log for b in acts if b == a]
    got = [v for v, d in zip(eth["a"].tolist(), eth["d"].tolist()) if d == 1]
    if not decide_by_reward and [str(x) for x in got] != [str(x) for x in chosen]:
        raise _fail("end_episode", "the rows marked d = 1 are not the actions taken",
                    "pass `chosen` = the index of the action taken in `actions` to "
                    "self.ethogram.record(...)")
    r_rows = eth["r"][np.asarray(eth["d"]) == 1] if not decide_by_reward else None
    if r_rows is not None and not np.allclose(r_rows, [r for _, _, r, _ in log]):
        raise _fail("end_episode", "the rewards in column r are not those given to observe()",
                    "pass observe's `reward` as `r` to self.ethogram.record(...)")
    if "size" not in eth:
        raise _fail("end_episode", "the `extra` columns given to observe() are missing",
                    "pass observe's `extra` to self.ethogram.record(..., extra=extra)")


def _check_greedy(ctl: Controller, problem: dict) -> None:
    for s, acts in problem.items():
        before = ctl.knowledge()
        recorded = len(ctl.ethogram)
        state = ctl.rng.bit_generator.state
        a1 = _act(ctl, s, acts, explore=False)
        a2 = _act(ctl, s, acts, explore=False)
        if not _same(a1, a2):
            raise _fail("explore=False", f"two calls of act({s!r}, ..., explore=False) "
                        f"returned {a1!r} then {a2!r}", "return the greedy action of the "
                        "current estimation policy (break ties deterministically)")
        if len(ctl.ethogram) != recorded:
            raise _fail("explore=False", "act(..., explore=False) recorded a step",
                        "record steps only in observe(), never in act()")
        if ctl.rng.bit_generator.state != state:
            raise _fail("explore=False", "act(..., explore=False) drew random numbers",
                        "do not touch self.rng when explore is False")
        if not _same(ctl.knowledge(), before):
            raise _fail("explore=False", "act(..., explore=False) changed the knowledge",
                        "learn only in observe() and end_episode()")


def _check_knowledge(ctl: Controller, problem: dict, rng: np.random.Generator,
                     steps: int, tmp: Path) -> None:
    name = type(ctl).__name__
    learned = ctl.knowledge()
    if not isinstance(learned, dict) or set(learned) != set(type(ctl).knowledge_fields):
        keys = sorted(learned) if isinstance(learned, dict) else learned
        raise _fail("knowledge", f"knowledge() returned keys {keys!r}, "
                    f"not knowledge_fields {list(type(ctl).knowledge_fields)}",
                    f"list every learned attribute in `{name}.knowledge_fields`")
    try:
        twin = ctl.copy()
    except Exception as exc:  # noqa: BLE001
        raise _fail("copy", f"copy() raised {type(exc).__name__}: {exc}",
                    "accept the base __init__(params, *, rng, agent, decide_by_reward) and "
                    "pass them to super().__init__") from None
    if type(twin) is not type(ctl) or not _same(twin.knowledge(), learned):
        raise _fail("copy", "the copy does not know what the original knows",
                    f"list every learned attribute in `{name}.knowledge_fields`")
    for s, acts in problem.items():
        if not _same(twin.act(s, acts, explore=False), ctl.act(s, acts, explore=False)):
            raise _fail("copy", f"the copy acts differently from the original in state {s!r}",
                        f"list every learned attribute in `{name}.knowledge_fields`")
    _episode(twin, rng, problem, steps, 0.0, next(iter(problem)))
    twin.end_episode()
    if not _same(ctl.knowledge(), learned):
        raise _fail("copy", "training the copy changed the original",
                    "keep learned values in attributes listed in knowledge_fields (they are "
                    "deep-copied), not in class attributes or shared objects")
    path = tmp / "controller.ckpt"
    try:
        ctl.save(path)
        back = Controller.load(path, rng=np.random.default_rng(0))
    except Exception as exc:  # noqa: BLE001
        raise _fail("save/load", f"the checkpoint did not round-trip ({type(exc).__name__}: "
                    f"{exc})", "keep knowledge in plain data (dicts, lists, numbers, numpy "
                    "arrays) and the class importable as module:Class") from None
    if type(back) is not type(ctl) or back.params != ctl.params:
        raise _fail("save/load", f"load gave {type(back).__name__} with {back.params!r} "
                    f"(expected {name} with {ctl.params!r})",
                    "make the class importable at module level (not inside a function)")
    if not _same(back.knowledge(), learned):
        raise _fail("save/load", "the loaded controller does not know what was saved",
                    f"list every learned attribute in `{name}.knowledge_fields`")
    for s, acts in problem.items():
        if not _same(back.act(s, acts, explore=False), ctl.act(s, acts, explore=False)):
            raise _fail("save/load", f"the loaded controller acts differently in state {s!r}",
                        "let explore=False depend only on the knowledge")


def check_controller(
    ctl: Controller,
    *,
    actions: dict[Hashable, Sequence[Hashable]] | None = None,
    episodes: int = 3,
    steps: int = 25,
    seed: int = 0,
) -> None:
    """Check that ``ctl`` keeps the Controller protocol; raise on the first problem.

    Args:
        ctl: a fresh controller (it is trained by the check), e.g. ``MyController()`` or
            ``learning.make("mypkg.policies:Greedy", seed=0)``.
        actions: the problem to drive it on, ``state -> A(s)``; default: six integer states
            whose action sets differ.  Give your own labels if your controller expects
            particular states or actions.
        episodes: episodes to play before the copy and checkpoint checks.
        steps: decision steps per episode.
        seed: seed of the problem's random transitions and rewards.

    Raises:
        ControllerCheckError: naming the check that failed (act, observe, end_episode,
            explore=False, knowledge, copy, save/load) and how to fix it.
    """
    if not isinstance(ctl, Controller):
        raise _fail("type", f"got {type(ctl).__name__}, not a learning.Controller",
                    "subclass learning.Controller (it gives copy, save and load) and pass an "
                    "instance")
    problem = {s: tuple(a) for s, a in (actions or DEFAULT_ACTIONS).items()}
    if not problem or not all(problem.values()):
        raise ValueError("actions: expected a non-empty A(s) for at least one state")
    rng = seeding.generator(seed)
    decide_by_reward = bool(getattr(ctl.ethogram, "decide_by_reward", False))
    s = next(iter(problem))
    for e in range(max(1, episodes)):
        log, s = _episode(ctl, rng, problem, steps, 10.0 * e, s)
        try:
            eth = ctl.end_episode()
        except Exception as exc:  # noqa: BLE001
            raise _fail("end_episode", f"end_episode() raised {type(exc).__name__}: {exc}",
                        "end_episode() must work after any number of steps") from None
        _check_ethogram(eth, log, decide_by_reward)
        _check_greedy(ctl, problem)
    empty = ctl.end_episode()
    if not isinstance(empty, Ethogram) or len(empty):
        raise _fail("end_episode", "an episode without steps did not give an empty ethogram",
                    "return self.ethogram.finish(), which is empty when nothing was recorded")
    with tempfile.TemporaryDirectory(prefix="check-controller-") as tmp:
        _check_knowledge(ctl, problem, rng, steps, Path(tmp))
