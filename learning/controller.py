"""The Controller protocol (App. B) and the registry behind ``learning.make``.

App. B: "each reinforcement algorithm was encapsulated in a class which implements a
control interface", so that an agent does not need to know which algorithm controls it.
Here that interface is four calls, valid for any discrete problem (states and actions are
hashable labels; the available actions may differ per state)::

    ctl = learning.make("irc", beta=0.1, alpha=0.1, seed=7)
    a = ctl.act(state, actions)                       # choose one of A(s)
    ctl.observe(state, a, reward, next_state)         # end of each time step
    table = ctl.end_episode()                         # episodic learning; the ethogram

Keyword-only extras: ``act(..., explore=False)`` asks for the greedy action of the
current estimation policy and records and learns nothing; ``observe(..., pc=, t=,
extra=)`` passes a proximate cause, a time and extra ethogram columns.
"""

from __future__ import annotations

import copy as _copy
import dataclasses
import importlib
import math
from abc import ABC, abstractmethod
from collections.abc import Callable, Hashable, Mapping, Sequence
from pathlib import Path
from typing import Any, ClassVar, TypeVar

import numpy as np

from learning import seeding
from learning.errors import NoActionError, ParameterError, UnknownMethodError
from learning.ethogram import Ethogram, EthogramRecorder

__all__ = [
    "Controller",
    "LastAct",
    "Params",
    "StepController",
    "check_range",
    "make",
    "method_names",
    "method_reference",
    "no_action",
    "offered",
    "param_names",
    "params_for",
    "recall",
    "register",
]

_REGISTRY: dict[str, type[Controller]] = {}
#: The modules of the built-in methods, each registering its classes when imported: not
#: by ``import learning`` but at the registry's first use (:func:`_registry`), since the
#: rough-set methods bring pandas, which a process that only reads or writes the records
#: (the run's writer) would import for nothing.
_BUILTIN_MODULES = ("learning.random_controller", "learning.baselines", "learning.methods")
_builtins_imported = False
C = TypeVar("C", bound="type[Controller]")

CHECKPOINT_FORMAT = "ecosim-controller/2"  # learning.checkpoint: JSON header + .npz, no pickle


def check_range(
    name: str, value: Any, lo: float, hi: float, *, lo_open: bool = False, hi_open: bool = False
) -> float:
    """Return ``value`` as a float if it lies in the interval, else raise :class:`ParameterError`.

    The message names the parameter, the interval in mathematical notation and the value.
    """
    interval = f"{'(' if lo_open else '['}{lo:g}, {hi:g}{')' if hi_open else ']'}"
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ParameterError(f"{name!r} must be a number in {interval} (got {value!r})")
    v = float(value)
    below = v <= lo if lo_open else v < lo
    above = v >= hi if hi_open else v > hi
    if below or above or v != v:
        raise ParameterError(f"{name!r} must be in {interval} (got {value!r})")
    return v


_SIMPLE_TYPES: dict[str, tuple[type, ...]] = {
    "float": (int, float, np.integer, np.floating), "int": (int, np.integer), "bool": (bool,),
    "str": (str,),
}


def kind_article(kind: str) -> str:
    """How a message names a value of the simple type ``kind``."""
    return {"float": "a number", "int": "an integer", "bool": "true or false",
            "str": "a string"}[kind]


@dataclasses.dataclass(frozen=True)
class Params:
    """Base of every method's hyperparameter dataclass (one docstring line per field)."""

    def __post_init__(self) -> None:
        self.validate()  # the method's own checks first: their messages give the range
        self._check_types()

    def _check_types(self) -> None:
        """Fields annotated ``float``, ``int``, ``bool`` or ``str`` must hold one (a user's
        Params get this check for free; ``float`` accepts an integer)."""
        for f in dataclasses.fields(self):
            kind = f.type if isinstance(f.type, str) else getattr(f.type, "__name__", "")
            want = _SIMPLE_TYPES.get(kind)
            v = getattr(self, f.name)
            is_bool_for_number = isinstance(v, bool) and kind != "bool"
            if want is None or (isinstance(v, want) and not is_bool_for_number):
                continue
            raise ParameterError(f"{f.name!r} must be {kind_article(kind)} (got {v!r})")

    def validate(self) -> None:
        """Raise :class:`ParameterError` for any out-of-range field."""


@dataclasses.dataclass(slots=True)
class LastAct:
    """What the last ``act`` drew, kept for the ``observe`` of the same step.

    Attributes:
        state: s, the state ``act`` chose in.
        actions: A(s) as ``act`` saw it.
        i: index in ``actions`` of the action drawn.
        prob: its probability under the behaviour policy (NaN where a method needs none).
        values: the method's values of A(s) at decision time (preferences, Q), if kept.
        greedy: whether the action drawn is the greedy one (off-policy Monte Carlo).
    """

    state: Hashable
    actions: Sequence[Hashable]
    i: int
    prob: float = math.nan
    values: list[float] | None = None
    greedy: bool = False

    def drew(self, state: Hashable, action: Hashable) -> bool:
        """Whether this act chose ``action`` in ``state`` (the common case of ``observe``)."""
        return self.state == state and self.actions[self.i] == action


def recall(
    last: LastAct | None,
    state: Hashable,
    action: Hashable,
    *,
    extend: bool = False,
    value: Callable[[Hashable], float] | None = None,
) -> tuple[Sequence[Hashable], int, list[float]]:
    """A(s), the index of ``action`` in it and the decision-time values, for ``observe``.

    When ``last`` drew ``action`` in ``state`` that is act's own record.  Otherwise the
    environment chose (or ``act`` was not called): an action of the last A(s) of this
    state is looked up in it; any other action is appended to A(s) (``extend=True``: the
    ethogram shows every action offered plus the one taken) or stands alone, A(s) = {a}.
    ``value(a)`` gives the value of an appended or lone action (the values are ``[]``
    when neither ``last`` nor ``value`` gives any).
    """
    if last is not None and last.state == state:
        actions, i, values = last.actions, last.i, last.values
        if values is None:
            values = []
        if actions[i] == action:
            return actions, i, values
        actions = tuple(actions)
        if action in actions:
            return actions, actions.index(action), values
        if extend:
            if value is not None:
                values.append(value(action))
            return (*actions, action), len(actions), values
    return (action,), 0, [] if value is None else [value(action)]


#: The base under a second name: inside :class:`Controller`, ``Params`` is the class variable.
_ParamsBase = Params


class Controller(ABC):
    """One instance of a learning method, owning its knowledge, its RNG and its ethogram.

    Subclasses set ``name`` and ``Params`` and implement :meth:`act`, :meth:`observe` and
    :meth:`end_episode`.  Everything a subclass learns must live in attributes listed in
    ``knowledge_fields`` so that :meth:`copy`, :meth:`save` and :meth:`load` carry it.

    Args:
        params: the method's hyperparameters.
        rng: the random generator to draw from (the caller owns seeding; without one the
            controller warns that it is unseeded, :func:`learning.seeding.unseeded`).
        agent: id written in the ethogram's ``agent`` column.
        decide_by_reward: mark ``d`` by ``r >= r_ref`` instead of by the choice.
    """

    name: ClassVar[str] = ""
    Params: ClassVar[type[Params]] = Params
    knowledge_fields: ClassVar[tuple[str, ...]] = ()

    def __init__(
        self,
        params: _ParamsBase | None = None,
        *,
        rng: np.random.Generator | None = None,
        agent: Hashable = 0,
        decide_by_reward: bool = False,
    ) -> None:
        # Any: each method reads the fields of its own Params subclass.
        self.params: Any = params if params is not None else type(self).Params()
        self.rng = rng if rng is not None else seeding.unseeded(f"controller {self.name!r}")
        self.ethogram = EthogramRecorder(agent, decide_by_reward=decide_by_reward)

    # -- the protocol ----------------------------------------------------------------
    @abstractmethod
    def act(
        self, state: Hashable, actions: Sequence[Hashable], *, explore: bool = True
    ) -> Hashable:
        """Choose one of ``actions`` (A(s)) in ``state``.

        With ``explore=False`` return the greedy action of the current estimation policy,
        learning and recording nothing (two calls in a row return the same action).
        """

    @abstractmethod
    def observe(
        self,
        state: Hashable,
        action: Hashable,
        reward: float,
        next_state: Hashable,
        *,
        pc: Hashable | None = None,
        t: float | None = None,
        extra: Mapping[str, Any] | None = None,
    ) -> None:
        """Learn from one time step (s, a, r, s') and record it in the ethogram.

        ``action`` must be the action :meth:`act` returned for ``state`` in this step.
        """

    @abstractmethod
    def end_episode(self) -> Ethogram:
        """Close the episode: do the method's episodic learning and return its ethogram."""

    # -- knowledge ---------------------------------------------------------------------
    def knowledge(self) -> dict[str, Any]:
        """A deep copy of everything the controller has learned."""
        return {f: _copy.deepcopy(getattr(self, f)) for f in self.knowledge_fields}

    def load_knowledge(self, knowledge: Mapping[str, Any]) -> None:
        """Replace what this controller knows by ``knowledge`` (from :meth:`knowledge`)."""
        missing = set(self.knowledge_fields) - set(knowledge)
        if missing:
            raise ParameterError(
                f"knowledge for {self.name!r} lacks {sorted(missing)} "
                f"(got keys {sorted(knowledge)})"
            )
        for f in self.knowledge_fields:
            setattr(self, f, _copy.deepcopy(knowledge[f]))

    def copy(self, *, rng: np.random.Generator | None = None, agent: Hashable | None = None):
        """A new controller of the same method and parameters that knows what this one knows.

        The copy starts a fresh ethogram.  It draws from ``rng`` or, when none is given,
        from a new stream spawned from this controller's generator (``Generator.spawn``,
        :func:`learning.seeding.spawn_from`): the two never share a stream, and this
        controller's own draws do not move.
        """
        if rng is None:
            rng = seeding.spawn_from(self.rng)
        other = type(self)(
            self.params,
            rng=rng,
            agent=self.ethogram.agent if agent is None else agent,
            decide_by_reward=self.ethogram.decide_by_reward,
        )
        other.load_knowledge(self.knowledge())
        other.ethogram.episode = self.ethogram.episode
        return other

    def save(self, path: str | Path) -> None:
        """Write a checkpoint (method, parameters, knowledge, episode counter).

        The file is a JSON header and numpy arrays in one ``.npz`` (:mod:`learning.checkpoint`):
        reading it never runs code.
        """
        from learning.checkpoint import write_checkpoint

        write_checkpoint(path, {
            "method": method_reference(type(self)),
            "params": dataclasses.asdict(self.params),
            "knowledge": self.knowledge(),
            "episode": self.ethogram.episode,
        })

    @classmethod
    def load(cls, path: str | Path, *, rng: np.random.Generator | None = None,
             trust: bool = False) -> Controller:
        """Read a checkpoint written by :meth:`save`.

        Args:
            path: the checkpoint file.
            rng: the generator the controller draws from.
            trust: also read the old pickle checkpoints (a pickle can run code on reading:
                only for files you wrote yourself).

        Raises:
            learning.checkpoint.CheckpointError: the file is missing, damaged, untrusted, or
                holds a method, parameters or knowledge this version refuses (names the file).
        """
        from learning.checkpoint import CheckpointError, read_checkpoint

        blob = read_checkpoint(path, trust=trust)
        try:
            ctl = make(blob["method"], rng=rng, **blob["params"])
            ctl.load_knowledge(blob["knowledge"])
        except (ParameterError, UnknownMethodError, TypeError) as exc:
            raise CheckpointError(f"{path}: {exc}") from None
        ctl.ethogram.episode = blob["episode"]
        return ctl


def no_action(state: Hashable) -> NoActionError:
    """The error of an ``act`` offered no action in ``state`` (A(s) empty)."""
    return NoActionError(f"no actions available in state {state!r}")


def offered(state: Hashable, actions: Sequence[Hashable]) -> tuple[Hashable, ...]:
    """A(s) as a tuple (``actions`` itself when it is one), for ``act``.

    Raises:
        NoActionError: A(s) is empty (:func:`no_action`).
    """
    actions = actions if type(actions) is tuple else tuple(actions)
    if not actions:
        raise no_action(state)
    return actions


class StepController(Controller):
    """A :class:`Controller` whose learning from a step is the positional hook :meth:`_observe`.

    The built-in methods derive from it, so that the protocol's ``observe`` signature, with
    its keyword-only ``pc``, ``t`` and ``extra``, is written once, here.
    """

    def observe(
        self,
        state: Hashable,
        action: Hashable,
        reward: float,
        next_state: Hashable,
        *,
        pc: Hashable | None = None,
        t: float | None = None,
        extra: Mapping[str, Any] | None = None,
    ) -> None:
        """Learn from one time step (s, a, r, s') and record it in the ethogram."""
        self._observe(state, action, reward, next_state, pc, t, extra)

    @abstractmethod
    def _observe(self, state: Hashable, action: Hashable, reward: float, next_state: Hashable,
                 pc: Hashable | None, t: float | None, extra: Mapping[str, Any] | None) -> None:
        """The method's :meth:`observe`: learn from (s, a, r, s'), record the step."""


def register(cls: C) -> C:
    """Class decorator: make ``cls`` available to :func:`make` under ``cls.name``."""
    if not cls.name:
        raise TypeError(f"{cls.__qualname__} has no 'name'")
    if not cls.__module__.startswith(_BUILTIN_MODULES):
        _registry()  # a user's class replaces a built-in of its name, never the reverse
    _REGISTRY[cls.name] = cls
    return cls


def _registry() -> dict[str, type[Controller]]:
    """The registered methods, the built-in ones imported at the first call."""
    global _builtins_imported
    if not _builtins_imported:
        for module in _BUILTIN_MODULES:
            importlib.import_module(module)
        _builtins_imported = True  # last: a look-up in another thread meanwhile waits in them
    return _REGISTRY


def method_names() -> list[str]:
    """Sorted names that :func:`make` accepts: the registered methods and the installed
    ``ecosim.controllers`` entry points (any ``module:Class`` is accepted too)."""
    from learning import usermethods

    return sorted({*_registry(), *usermethods.entry_point_names()})


def method_class(name: str) -> type[Controller]:
    """The class behind ``name``: a registered method, an ``ecosim.controllers`` entry
    point, or a ``module:Class`` reference to a :class:`Controller` subclass."""
    cls = _registry().get(name)
    if cls is not None:
        return cls
    from learning import usermethods

    cls = usermethods.resolve(name)
    if cls is None:
        raise UnknownMethodError(
            f"unknown learning method {name!r}; known methods: {', '.join(method_names())}, "
            f"or 'module:Class' for your own (docs/controllers.md)"
        )
    return cls


def method_reference(cls: type[Controller]) -> str:
    """The name :func:`make` knows ``cls`` by: its registered name, else ``module:Class``."""
    from learning import usermethods

    return cls.name if _registry().get(cls.name) is cls else usermethods.class_reference(cls)


def make_params(name: str, **params: Any) -> Params:
    """Method ``name``'s validated hyperparameters; unknown names are refused with the
    list of known ones."""
    cls = method_class(name)
    fields = param_names(name)
    unknown = sorted(set(params) - fields)
    if unknown:
        raise ParameterError(
            f"{name}: unknown parameter(s) {', '.join(map(repr, unknown))}; "
            f"known: {', '.join(sorted(fields)) or '(none)'}"
        )
    return cls.Params(**params)


def make(
    name: str,
    *,
    seed: int | None = None,
    rng: np.random.Generator | None = None,
    agent: Hashable = 0,
    decide_by_reward: bool = False,
    **params: Any,
) -> Controller:
    """Build a controller of method ``name`` with hyperparameters ``params``.

    Args:
        name: one of :func:`method_names` (``random irc rcrc ac acrc mc toe eoe``, the
            textbook baselines, installed ``ecosim.controllers``) or ``"module:Class"``.
        seed: seed of a fresh ``numpy.random.Generator`` (ignored when ``rng`` is given;
            with neither, the controller warns that it is unseeded: :mod:`learning.seeding`).
        rng: the generator to use.
        agent: id for the ethogram's ``agent`` column.
        decide_by_reward: ``d = 1`` when ``r >= r_ref`` instead of by the choice.
        **params: the method's hyperparameters, validated; unknown names are refused
            with the list of known ones.
    """
    cls = method_class(name)
    p = make_params(name, **params)
    if rng is None and seed is not None:
        rng = seeding.generator(seed)
    return cls(p, rng=rng, agent=agent, decide_by_reward=decide_by_reward)


def param_names(name: str) -> frozenset[str]:
    """The hyperparameter names of method ``name`` (the fields of its ``Params``)."""
    return frozenset(f.name for f in dataclasses.fields(method_class(name).Params))


def params_for(name: str, params: Mapping[str, Any]) -> tuple[dict[str, Any], list[str]]:
    """Split ``params`` into those method ``name`` takes and the sorted names it does not.

    For switching method (``--method``): the file's parameters of another method are kept
    where the new one has them, and the rest can be reported as dropped.
    """
    known = param_names(name)
    return {k: v for k, v in params.items() if k in known}, sorted(set(params) - known)
