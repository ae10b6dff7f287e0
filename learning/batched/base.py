"""The population machinery shared by every batched method: slots, uniforms, ethogram rows.

Semantics follow the per-object controllers of :mod:`learning.methods` and
:mod:`learning.baselines` line by line; only the layout differs:

* knowledge is one array per knowledge field with the slot as first axis; a state table
  has one extra row (index ``S``) for states outside the action sets (terminal states,
  value 0, never updated);
* an action is stored by its position k in A(s) (A(s) is fixed per state), so
  ``Q[slot, s, k]`` is Q(s, A(s)[k]); ``act_idx[s, k]`` gives its index among all actions;
* each slot draws its uniforms from its own generator, in small blocks (the sequence of
  ``rng.random(n)`` does not depend on the block size, so a slot consumes exactly the
  numbers the per-object controller's 4,096-blocks would);
* an ethogram step is one row of a growing columnar buffer; :meth:`Population.end`
  expands the steps of the given slots into Table 1 rows (one per action of A(s)) in one
  pass, in the order a per-object run would concatenate them; a controller that stops
  mid-episode is retired (:meth:`Population.retire`: its learning done at once, its rows
  expanded with the episode's), and the columns reuse the last ethogram's memory when
  nobody holds it any more.

Exactness: every update is the same IEEE operation in the same order as the reference;
numpy's vectorised ``exp`` may differ from
``math.exp`` in the last bit, so a softmax draw whose uniform falls within 1e-12 of a
cumulative boundary is redone by the reference's own function, and where a recorded value
depends on the softmax weights (the gradient-bandit and actor-critic baselines) they are
computed with ``math.exp``.
"""

from __future__ import annotations

import sys
from collections.abc import Hashable, Mapping, Sequence
from typing import Any, ClassVar, TypeGuard

import numpy as np

from learning.controller import make_params
from learning.errors import ParameterError
from learning.ethogram import Ethogram, _label_array
from learning.roughsets import ethogram_coverage

__all__ = [
    "P_AT", "Population", "SlotUniforms", "SlotView", "make_population", "population_names",
]

_REGISTRY: dict[str, type[Population]] = {}

P_AT = ("after", "decision")
"""When ``p`` is read for the ethogram: after the step's update, or at decision time."""


def register_population(cls):
    _REGISTRY[cls.name] = cls
    return cls


def population_names() -> list[str]:
    """Methods that have a batched population."""
    return sorted(_REGISTRY)


def make_population(
    name: str,
    action_sets: Mapping[Hashable, Sequence[Hashable]],
    *,
    decide_by_reward: bool = False,
    p_at: str | None = None,
    capacity: int = 16,
    **params: Any,
) -> Population:
    """A population of method ``name`` over ``action_sets`` (state -> A(s)).

    Parameters are those of ``learning.make(name, ...)`` and are validated the same way.
    ``p_at`` overrides the method's own ``record_p`` (``"decision"`` / ``"updated"``,
    the per-object controllers' option) when given.
    """
    if name not in _REGISTRY:
        raise ParameterError(
            f"no batched population for {name!r}; batched: {', '.join(population_names())}"
        )
    p = make_params(name, **params)
    return _REGISTRY[name](
        p, action_sets, decide_by_reward=decide_by_reward, p_at=p_at,
        capacity=capacity,
    )


class SlotUniforms:
    """Uniform [0, 1) numbers per slot, each slot from its own generator, drawn in blocks."""

    __slots__ = ("block", "buf", "gens", "pos")

    def __init__(self, block: int = 128) -> None:
        self.block = block
        self.gens: list[np.random.Generator | None] = []
        self.buf = np.zeros((0, block))
        self.pos = np.zeros(0, np.int64)

    def grow(self, cap: int) -> None:
        n = len(self.gens)
        self.gens.extend([None] * (cap - n))
        self.buf = np.concatenate([self.buf, np.zeros((cap - n, self.block))])
        self.pos = np.concatenate([self.pos, np.full(cap - n, self.block, np.int64)])

    def set(self, slots: np.ndarray, rngs: Sequence[np.random.Generator]) -> None:
        """Slots ``slots`` draw from ``rngs`` (one each) from now on."""
        gens = self.gens
        for sl, rng in zip(slots.tolist(), rngs, strict=True):
            gens[sl] = rng
        self.pos[slots] = self.block  # lazily: nothing is drawn until the slot needs it

    def draw(self, slots: np.ndarray) -> np.ndarray:
        """One uniform for each of ``slots`` (distinct), the next of each slot's stream."""
        pos = self.pos.take(slots)  # take: a fraction of the cost of indexing by an array
        empty = pos >= self.block
        if np.count_nonzero(empty):
            for s in slots[empty].tolist():
                self.buf[s] = self.gens[s].random(self.block)
            pos[empty] = 0
        u = self.buf[slots, pos]
        self.pos[slots] = pos + 1
        return u


class _Steps:
    """A growing columnar buffer of decision steps (one row per step)."""

    def __init__(self, K: int) -> None:
        self.K = K
        self.n = 0
        self.cap = 0
        self.cols: dict[str, np.ndarray] = {}
        self.extra_names: list[str] = []

    def _grow(self, need: int, template: Mapping[str, np.ndarray]) -> None:
        cap = max(1024, self.cap * 2, need)
        for name, v in template.items():
            old = self.cols.get(name)
            shape = (cap, *v.shape[1:])
            new = np.empty(shape, v.dtype if v.dtype.kind != "U" else object)
            if old is not None:
                new[: self.n] = old[: self.n]
            elif self.n:
                new[: self.n] = _missing(new.dtype)
            self.cols[name] = new
        self.cap = cap

    def append(self, cols: Mapping[str, np.ndarray]) -> None:
        k = len(cols["slot"])
        if not k:
            return
        n = self.n
        if n + k > self.cap or not self.cols.keys() >= cols.keys():
            self._grow(n + k, cols)
        for name, v in cols.items():
            self.cols[name][n : n + k] = v
        self.n = n + k

    def clear(self) -> None:
        self.n = 0


class _Arena:
    """Memory for the columns of one ethogram, reused by the next once nobody holds it.

    An episode's ethogram at 10,000 bots is ~30 MB; taken fresh from the system each time,
    its pages cost a fault each, more than the gathers that fill them.  :meth:`start`
    keeps the block when no array made by :meth:`take` from it is alive any more (a
    column of an ethogram someone still holds keeps it referenced), else takes a new one:
    a held ethogram is never overwritten.
    """

    __slots__ = ("buf", "off")

    def __init__(self) -> None:
        self.buf = np.zeros(0, np.uint8)
        self.off = 0

    def start(self, nbytes: int) -> None:
        """Make room for ``nbytes`` (views of the last block, if any are alive, stay valid)."""
        if len(self.buf) < nbytes or sys.getrefcount(self.buf) > 2:  # self.buf, the argument
            self.buf = np.empty(nbytes + nbytes // 4, np.uint8)
        self.off = 0

    def take(self, n: int, dtype: Any) -> np.ndarray:
        """An uninitialised array of ``n`` values of ``dtype`` from the block (8-byte aligned;
        a fresh array when the block is full)."""
        dt = np.dtype(dtype)
        nb = n * dt.itemsize
        if self.off + nb > len(self.buf):
            return np.empty(n, dt)
        view = self.buf[self.off : self.off + nb].view(dt)
        self.off += -(-nb // 8) * 8
        return view


def _is_int(x: Any) -> TypeGuard[int]:
    """An integer label that is not a bool (``_label_array`` keeps such labels int64)."""
    return isinstance(x, (int, np.integer)) and not isinstance(x, bool)


def _int64_label(x: Any) -> int | None:
    """``x`` as an int64 agent label, or None if it is not one."""
    return int(x) if _is_int(x) and -(1 << 63) <= x < 1 << 63 else None


def _per_step(v: Any, n: int, dtype: Any = None) -> np.ndarray:
    """``v`` as an array of ``n`` values (a scalar repeated; an array of n as it is)."""
    a = np.asarray(v, dtype)
    return a if a.shape == (n,) else np.broadcast_to(a, (n,))


def _missing(dtype: np.dtype) -> Any:
    return None if dtype.kind == "O" else (np.nan if dtype.kind == "f" else 0)


class Population:
    """Many controllers of one method: knowledge arrays indexed by slot.

    Subclasses set ``name``, ``fields`` (knowledge arrays: name -> (shape after the slot
    axis as a function of S, K, A; dtype; initial value)) and implement :meth:`act`,
    :meth:`_observe` and, for episodic learning, :meth:`_learn`.

    Args:
        params: the method's validated hyperparameters (``learning.make``'s Params).
        action_sets: state -> A(s), fixed for the population's life.
        decide_by_reward: ``d = 1`` when ``r >= r_ref`` instead of by the choice.
        p_at: ``"after"``: ``p`` holds the preference after the step's update;
            ``"decision"``: the preference in force when the decision was made (Table 1).
            None (the default): as the method's ``record_p`` says.
        capacity: initial number of slots (grows as needed).
    """

    name: ClassVar[str] = ""
    fields: ClassVar[dict[str, tuple]] = {}
    q_is_p: ClassVar[bool] = False  # the ethogram's q column repeats the recorded values
    nonfinite_p: ClassVar[bool] = False  # vals may hold -inf at invalid positions

    def __init__(
        self,
        params: Any,
        action_sets: Mapping[Hashable, Sequence[Hashable]],
        *,
        decide_by_reward: bool = False,
        p_at: str | None = None,
        capacity: int = 16,
    ) -> None:
        if p_at is None:  # the per-object option: record_p "decision" (default) / "updated"
            p_at = "after" if getattr(params, "record_p", "decision") == "updated" else "decision"
        if p_at not in P_AT:
            raise ParameterError(f"'p_at' must be one of {P_AT} (got {p_at!r})")
        self.params = params
        self.decide_by_reward = decide_by_reward
        self.p_at = p_at
        self._index_actions(action_sets)
        self._learns = type(self)._learn is not Population._learn  # episodic learning
        self.cap = 0
        self.uniforms = SlotUniforms()
        self.know: dict[str, np.ndarray] = {}
        self.agent: list[Hashable] = []
        # agent ids as int64 while every slot's is an integer (the ethogram's agent column)
        self._agent_int = np.zeros(0, np.int64)
        self._agent_is_int = np.zeros(0, bool)
        self.episode = np.zeros(0, np.int64)
        self.in_use = np.zeros(0, bool)
        self.count = np.zeros(0, np.int64)  # steps recorded this episode (t when none given)
        # the step in flight (between act and observe), per slot
        self.has_last = np.zeros(0, bool)
        self.last_s = np.zeros(0, np.int64)
        self.last_k = np.zeros(0, np.int64)
        self.last_vals = np.zeros((0, self.K))
        self._free: list[int] = []
        self._retired: list[int] = []  # slots whose controller is gone, freed at the next end
        self._retired_parts: list[Ethogram] = []  # their ethograms (methods that learn)
        self._steps = _Steps(self.K)
        self._out, self._scratch = _Arena(), _Arena()  # ethogram columns, temporaries
        self._grow(capacity)

    def _index_actions(self, action_sets: Mapping[Hashable, Sequence[Hashable]]) -> None:
        """States, actions and the tables that index them (S, K, A, act_idx, labels)."""
        self.states: list[Hashable] = list(action_sets)
        self.action_sets = {s: tuple(action_sets[s]) for s in self.states}
        if not self.states or not all(self.action_sets.values()):
            raise ParameterError("every state needs a non-empty action set")
        actions: list[Hashable] = []
        aidx: dict[Hashable, int] = {}
        for s in self.states:
            for a in self.action_sets[s]:
                if a not in aidx:
                    aidx[a] = len(actions)
                    actions.append(a)
        self.actions = actions
        self._aidx = aidx
        self._aidx_str = {str(a): i for a, i in aidx.items()}
        S, A = len(self.states), len(actions)
        K = max(len(v) for v in self.action_sets.values())
        self.S, self.K, self.A = S, K, A
        self.n_act = np.array([len(self.action_sets[s]) for s in self.states] + [1], np.int64)
        self.act_idx = np.full((S + 1, K), -1, np.int64)
        for i, s in enumerate(self.states):
            self.act_idx[i, : len(self.action_sets[s])] = [aidx[a] for a in self.action_sets[s]]
        self.valid = self.act_idx >= 0
        # [k, s]: a row per position, 0 in A(s) and -inf outside (a softmax weighs it 0)
        self.outside_t = np.ascontiguousarray(np.where(self.valid.T, 0.0, -np.inf))
        self.state_labels = _label_array(self.states)
        self.action_labels = _label_array(actions)
        self.act_labels = self.action_labels[np.maximum(self.act_idx, 0)]
        self._sidx = {s: i for i, s in enumerate(self.states)}
        ints = [s for s in self.states if _is_int(s)]
        self._lut = None
        if len(ints) == S and min(ints) >= 0 and max(ints) < 1 << 16:
            self._lut = np.full(max(ints) + 3, S, np.int64)  # label + 1 -> index
            self._lut[np.asarray(ints) + 1] = np.arange(S)

    # -- slots ---------------------------------------------------------------------------
    def _shape(self, spec: tuple) -> tuple[int, ...]:
        dims = {"S": self.S + 1, "K": self.K, "A": self.A}
        return tuple(dims[d] for d in spec)

    def _grow(self, cap: int) -> None:
        old = self.cap
        if cap <= old:
            return
        for f, (spec, dtype, init) in self.fields.items():
            extra = np.full((cap - old, *self._shape(spec)), init, dtype)
            self.know[f] = np.concatenate([self.know[f], extra]) if f in self.know else extra
        self._grow_private(old, cap)

        def pad(a, fill, dtype=None):
            return np.concatenate([a, np.full((cap - old, *a.shape[1:]), fill, dtype or a.dtype)])

        self.episode = pad(self.episode, 0)
        self.in_use = pad(self.in_use, False)
        self.count = pad(self.count, 0)
        self.has_last = pad(self.has_last, False)
        self.last_s = pad(self.last_s, 0)
        self.last_k = pad(self.last_k, 0)
        self.last_vals = pad(self.last_vals, 0.0)
        self._agent_int = pad(self._agent_int, 0)
        self._agent_is_int = pad(self._agent_is_int, False)
        self.agent.extend([None] * (cap - old))
        self.uniforms.grow(cap)
        self._free.extend(range(cap - 1, old - 1, -1))
        self.cap = cap

    def _grow_private(self, old: int, cap: int) -> None:
        """Subclasses: extend per-slot private arrays (not knowledge) to ``cap``."""

    def _reset_private(self, slots: np.ndarray) -> None:
        """Subclasses: reset per-slot private state for new controllers in ``slots``."""

    def alloc(self, rng: np.random.Generator, agent: Hashable = 0, episode: int = 0) -> int:
        """A slot for a new controller with initial knowledge, drawing from ``rng``."""
        return self.alloc_many([rng], [agent], episode)[0]

    def alloc_many(self, rngs: Sequence[np.random.Generator], agents: Sequence[Hashable],
                   episode: int = 0) -> list[int]:
        """:meth:`alloc` for each of ``rngs`` and ``agents`` in turn (the same slots), set up
        together: the swarms a tick forms."""
        slots = self._take_free(len(rngs))
        at = np.asarray(slots, np.int64)
        for f, (_spec, _dtype, init) in self.fields.items():
            self.know[f][at] = init
        self.in_use[at] = True
        codes = [_int64_label(a) for a in agents]
        for sl, agent in zip(slots, agents, strict=True):
            self.agent[sl] = agent
        self._agent_is_int[at] = [c is not None for c in codes]
        self._agent_int[at] = [0 if c is None else c for c in codes]
        self.episode[at] = episode
        self.count[at] = 0
        self.has_last[at] = False
        self.uniforms.set(at, rngs)
        self._reset_private(at)
        return slots

    def _take_free(self, n: int) -> list[int]:
        """The next ``n`` free slots, in the order ``n`` single allocations take them: the
        free ones, then those of the capacity doubled (as often as needed) when none is."""
        free = self._free
        got = free[len(free) - min(n, len(free)):][::-1]
        del free[len(free) - len(got):]
        if len(got) < n:
            cap = self.cap
            while cap - self.cap < n - len(got):
                cap = max(16, 2 * cap)
            self._grow(cap)
            return got + self._take_free(n - len(got))
        return got

    def release(self, slot: int) -> None:
        """Give ``slot`` back (its steps must have been ended with :meth:`end`)."""
        self.in_use[slot] = False
        self.agent[slot] = None
        self.uniforms.gens[slot] = None
        self._free.append(slot)

    # -- knowledge -----------------------------------------------------------------------
    def knowledge(self, slot: int) -> dict[str, np.ndarray]:
        """A copy of what ``slot`` knows (a bot carries it; :meth:`load_knowledge` takes it)."""
        return {f: self.know[f][slot].copy() for f in self.fields}

    def load_knowledge(self, slot: int, knowledge: Mapping[str, np.ndarray]) -> None:
        """Replace what ``slot`` knows by ``knowledge`` (from :meth:`knowledge`)."""
        for f in self.fields:
            self.know[f][slot] = knowledge[f]

    def copy_knowledge(self, src: np.ndarray | int, dst: np.ndarray | int) -> None:
        """Dst slots learn what src slots know (arrays of equal length, or ints)."""
        for f in self.fields:
            a = self.know[f]
            a[dst] = a[src]

    def rows(self, field: str, slots: np.ndarray, s: np.ndarray) -> np.ndarray:
        """``know[field][slots, s]`` for a state table (rows over its positions k), taken as
        rows of the flattened table (cheaper than numpy's indexing by two arrays)."""
        table = self.know[field]
        return table.reshape(-1, self.K).take(slots * (self.S + 1) + s, axis=0)

    def view(self, slot: int) -> SlotView:
        """What ``slot`` knows, read and written by labels: ``view.p[(s, a)]``, ``view.V[s]``."""
        return SlotView(self, slot)

    def _key(self, spec: tuple, key: Any) -> tuple:
        if spec == ("S", "K"):
            s, a = key
            si = int(self.encode([s])[0])
            acts = self.action_sets.get(s)
            if si >= self.S or acts is None or a not in acts:
                raise KeyError(key)
            return si, acts.index(a)
        if spec == ("S",):
            si = int(self.encode([key])[0])
            if si >= self.S:
                raise KeyError(key)
            return (si,)
        if spec == ("A",):
            return (self._aidx[key],)
        raise KeyError(key)

    # -- labels --------------------------------------------------------------------------
    def encode(self, states: Sequence[Hashable] | np.ndarray) -> np.ndarray:
        """State indices of state labels (states outside the action sets -> ``S``)."""
        if self._lut is not None:
            arr = np.asarray(states)
            if arr.dtype.kind in "iu":  # _lut[0] and _lut[-1]: below and above the labels
                return self._lut.take(arr + 1, mode="clip")
        return np.fromiter((self._sidx.get(s, self.S) for s in states), np.int64)

    def labels(self, s: np.ndarray, k: np.ndarray) -> np.ndarray:
        """Action labels of positions ``k`` in A(s) for state indices ``s``."""
        return self.act_labels[s, k]

    # -- the protocol --------------------------------------------------------------------
    def act(self, slots: np.ndarray, s: np.ndarray) -> np.ndarray:  # pragma: no cover
        """Choose for every slot in ``slots`` (distinct) in state index ``s``: positions k."""
        raise NotImplementedError

    def observe(
        self,
        slots: np.ndarray,
        r: np.ndarray,
        s_next: np.ndarray,
        *,
        pc: np.ndarray | None = None,
        t: np.ndarray | float | None = None,
        extra: Mapping[str, np.ndarray] | None = None,
    ) -> None:
        """Learn from the step each slot last acted in (reward ``r``, next state index)."""
        slots = np.asarray(slots, np.int64)
        if not len(slots):
            return
        if np.count_nonzero(self.has_last[slots]) < len(slots):
            raise ParameterError("observe() for a slot that has not acted since its last observe")
        r = np.asarray(r, float)
        self._observe(slots, r, np.asarray(s_next, np.int64), pc, t, extra)
        self.has_last[slots] = False

    def _observe(self, slots, r, s_next, pc, t, extra) -> None:  # pragma: no cover
        raise NotImplementedError

    def _record(
        self,
        slots: np.ndarray,
        s: np.ndarray,
        k: np.ndarray,
        vals: np.ndarray,
        r: np.ndarray,
        r_ref: np.ndarray,
        pc: Any,
        t: Any,
        extra: Mapping[str, np.ndarray] | None,
        private: Mapping[str, np.ndarray] | None = None,
    ) -> None:
        n = len(slots)
        tt = self.count.take(slots).astype(float) if t is None else _per_step(t, n, float)
        self.count[slots] += 1
        cols = {
            "slot": slots,
            "t": tt,
            "s": s,
            "pc": np.full(n, -1, np.int64) if pc is None else _per_step(pc, n, np.int64),
            "k": k,
            "vals": vals,
            "r": r,
            "r_ref": _per_step(r_ref, n, float),
        }
        if extra:
            for name, v in extra.items():
                if name not in self._steps.extra_names:
                    self._steps.extra_names.append(name)
                v = _per_step(v, n)
                cols["x:" + name] = v if v.dtype.kind in "iufb" else v.astype(object)
        if private:
            cols.update(private)
        self._steps.append(cols)

    # -- episode end -----------------------------------------------------------------------
    def retire(self, slot: int) -> None:
        """The controller in ``slot`` is gone (its swarm ended): its episode ends now.

        Its episodic learning is done now (as its per-object ``end_episode``), so
        :meth:`knowledge` gives what it carries away; its ethogram rows come first in the
        ethogram of the next :meth:`end` (slots in the order they were retired), and the
        slot is freed then.  A population without episodic learning keeps the rows as
        steps until then, so an episode's rows are expanded in one pass.
        """
        sl = np.array([slot], np.int64)
        self._before_end(sl)
        if self._learns:  # the learning reads (and may rewrite) the slot's ethogram
            self._retired_parts.append(self._close(sl))
        self._retired.append(slot)

    def end(self, slots: Sequence[int] | np.ndarray) -> Ethogram:
        """Close the episode of ``slots``: the retired slots' ethograms and theirs, stacked
        in that order.

        Does each slot's episodic learning (as its per-object ``end_episode``) and starts
        its next episode.  Steps of other slots stay in the buffer.
        """
        slots = np.asarray(slots, np.int64)
        self._before_end(slots)
        if self._learns or not self._retired:
            eth = self._close(slots)
        else:  # the retired slots' steps are still in the buffer: first in the output
            eth = self._close(np.concatenate([np.asarray(self._retired, np.int64), slots]))
        if self._retired_parts:
            eth = Ethogram.concat([*self._retired_parts, eth])
        for sl in self._retired:
            self.release(sl)
        self._retired, self._retired_parts = [], []
        return eth

    def _close(self, slots: np.ndarray) -> Ethogram:
        """Expand and learn from the steps of ``slots`` (in that order; ``_before_end``
        has been done for them), then start their next episode."""
        st = self._steps
        n = st.n
        if n:
            rank = np.full(self.cap, -1, np.int64)
            rank[slots] = np.arange(len(slots))
            sl = st.cols["slot"][:n]
            rr = rank[sl]
            rr[sl < 0] = -1  # rows already ended hold slot -1
            rows = np.flatnonzero(rr >= 0)
            # grouped by rank, in step order within a slot (radix sort for 16-bit keys)
            key = rr[rows].astype(np.int16) if len(slots) < 1 << 15 else rr[rows]
            rows = rows[np.argsort(key, kind="stable")]
        else:
            rows = np.zeros(0, np.int64)
        eth, per = self._expand(rows)
        if len(rows):
            self._learn(slots, rows, per, eth)
            st.cols["slot"][rows] = -1
            if len(rows) == n or not (st.cols["slot"][:n] >= 0).any():
                st.clear()
        self.episode[slots] += 1
        self.count[slots] = 0
        self.has_last[slots] = False
        self._after_end(slots)
        return eth

    def _before_end(self, slots: np.ndarray) -> None:
        """Subclasses: pending work before the steps are expanded (SARSA's last update)."""

    def _after_end(self, slots: np.ndarray) -> None:
        """Subclasses: per-slot resets after the episode."""

    def _learn(self, slots, rows, per, eth: Ethogram) -> None:
        """Subclasses: episodic learning. ``per`` lists (slot, step rows range, ethogram
        row range) for every slot with steps, in order."""

    def _expand(self, rows: np.ndarray) -> tuple[Ethogram, list]:
        """Table 1 rows of the steps ``rows`` (already in output order): one row per action
        of A(s), each column gathered once through ``g`` (the step of every output row).

        The numeric columns are laid out in :class:`_Arena` memory that the next episode's
        ethogram reuses when nobody holds this one any more (fresh pages cost more than the
        gathers that fill them)."""
        if not len(rows):
            return Ethogram({}), []
        c = self._steps.cols
        s = c["s"][rows]
        n_per = self.n_act[s]
        ends = np.cumsum(n_per)
        starts = ends - n_per
        total = int(ends[-1])
        tmp, out = self._scratch, self._out
        tmp.start(5 * 8 * total)
        out.start((11 + len(self._steps.extra_names)) * 8 * total + 8 * 16)
        rep, kpos = _row_positions(n_per, starts, total, tmp)
        g = _take(rows, rep, tmp.take(total, np.int64))  # its row in the step buffer
        flat = tmp.take(total, np.int64)  # (step row, k) and (state, k) as flat indices
        K = self.K

        def gather(src: np.ndarray, idx: np.ndarray) -> np.ndarray:
            if src.dtype.kind == "O":
                return src[idx]
            return _take(src, idx, out.take(total, src.dtype))

        np.add(np.multiply(g, K, out=flat), kpos, out=flat)
        p = gather(c["vals"].reshape(-1), flat)
        s_rep = _take(s, rep, tmp.take(total, np.int64))
        np.add(np.multiply(s_rep, K, out=flat), kpos, out=flat)
        a = gather(self.act_labels.reshape(-1), flat)
        slot = c["slot"][rows]
        slot_rep = _take(slot, rep, flat)
        chosen = starts + c["k"][rows]
        r = out.take(total, np.float64)
        r[:] = 0.0
        r[chosen] = c["r"][rows]
        r_ref = gather(c["r_ref"], g)
        if self.decide_by_reward:
            d = (r >= np.nan_to_num(r_ref, nan=-np.inf)).astype(np.int8)
        else:
            d = out.take(total, np.int8)
            d[:] = 0
            d[chosen] = 1
        q = out.take(total, np.float64)
        q[:] = p if self.q_is_p else np.nan
        cols: dict[str, np.ndarray] = {
            "episode": gather(self.episode, slot_rep),
            "t": gather(c["t"], g),
            "agent": self._agent_column(slot, slot_rep, rep, gather),
            "s": gather(self.state_labels, s_rep),
            "pc": gather(c["pc"], g),
            "a": a,
            "p": p,
            "q": q,
            "r": r,
            "d": d,
            "r_ref": r_ref,
        }
        for name in self._steps.extra_names:
            cols[name] = _extra_column(c["x:" + name], rows, g, rep, gather)
        return Ethogram(cols), self._per_slot(slot, starts, ends)

    def _agent_column(self, slot: np.ndarray, slot_rep: np.ndarray, rep: np.ndarray, gather):
        """The agent label of every row: int64 when all are integers, as a per-object
        ethogram's, else strings (``_label_array`` over the slots' agents)."""
        if self._agent_is_int[slot].all():
            return gather(self._agent_int, slot_rep)
        uniq, inv = np.unique(slot, return_inverse=True)
        return _label_array([self.agent[x] for x in uniq.tolist()])[inv][rep]

    def _per_slot(self, slot: np.ndarray, starts: np.ndarray, ends: np.ndarray) -> list:
        """(slot, step rows slice, ethogram rows slice) per slot, for ``_learn`` (rows are
        grouped by slot); empty for a population without episodic learning."""
        if not self._learns:
            return []
        change = np.flatnonzero(np.diff(slot)) + 1
        b0 = np.concatenate(([0], change))
        b1 = np.concatenate((change, [len(slot)]))
        return [
            (int(slot[i]), slice(int(i), int(j)), slice(int(starts[i]), int(ends[j - 1])))
            for i, j in zip(b0.tolist(), b1.tolist())
        ]

    # -- helpers for the methods ---------------------------------------------------------
    def coverage_of(self, eth: Ethogram, rows: slice, attributes: Sequence[str]):
        """Rough coverage (Eq. 26, 37) of one slot's ethogram rows: (result, {action index: ν̄})."""
        cols = {k: v[rows].copy() for k, v in eth.columns.items()}
        res = ethogram_coverage(cols, tuple(attributes))
        labels = res.actions.tolist()
        idx = [self._aidx.get(a, self._aidx_str.get(str(a))) for a in labels]
        return res, dict(zip(idx, res.per_action.tolist(), strict=True)), idx


class SlotView:
    """One slot's knowledge by labels (for inspection and tests): ``view.p[(s, a)]``."""

    __slots__ = ("_pop", "_slot")

    def __init__(self, pop: Population, slot: int) -> None:
        self._pop, self._slot = pop, slot

    def __getattr__(self, name: str) -> Any:
        pop = self._pop
        if name not in pop.fields:
            raise AttributeError(name)
        spec = pop.fields[name][0]
        if spec == ():
            return pop.know[name][self._slot].item()
        return _TableView(pop, name, spec, self._slot)


class _TableView:
    __slots__ = ("_name", "_pop", "_slot", "_spec")

    def __init__(self, pop: Population, name: str, spec: tuple, slot: int) -> None:
        self._pop, self._name, self._spec, self._slot = pop, name, spec, slot

    def __getitem__(self, key: Any) -> Any:
        return self._pop.know[self._name][(self._slot, *self._pop._key(self._spec, key))].item()

    def __setitem__(self, key: Any, value: Any) -> None:
        self._pop.know[self._name][(self._slot, *self._pop._key(self._spec, key))] = value

    def get(self, key: Any, default: Any = None) -> Any:
        try:
            return self[key]
        except KeyError:
            return default


def _take(src: np.ndarray, idx: np.ndarray, out: np.ndarray) -> np.ndarray:
    """``src[idx]`` into ``out``.  The indices are in range: mode "wrap" changes nothing but
    spares the copy of ``out`` that numpy's default mode makes (to leave it untouched should
    an index be out of range), which doubles the cost of the gather."""
    return np.take(src, idx, out=out, mode="wrap")


def _row_positions(n_per: np.ndarray, starts: np.ndarray, total: int,
                   tmp: Any) -> tuple[np.ndarray, np.ndarray]:
    """For ``total`` output rows, ``n_per[i]`` of them for step i from ``starts[i]``: the
    step (0..m-1) of every row, and its position k in A(s) (0, 1, .., n-1 per step)."""
    rep = tmp.take(total, np.int64)
    rep[:] = 0
    rep[starts[1:]] = 1
    np.cumsum(rep, out=rep)
    kpos = tmp.take(total, np.int64)
    kpos[:] = 1
    kpos[0] = 0
    kpos[starts[1:]] = 1 - n_per[:-1]
    np.cumsum(kpos, out=kpos)
    return rep, kpos


def _extra_column(v: np.ndarray, rows: np.ndarray, g: np.ndarray, rep: np.ndarray,
                  gather: Any) -> np.ndarray:
    """An extra ethogram column (size, charge, ...) for every output row: integers as int64,
    floats as float64 (gathered into the arena when already of that type), others as text."""
    if v.dtype.kind in "iub":
        return gather(v, g) if v.dtype == np.int64 else v[g].astype(np.int64)
    if v.dtype.kind == "f":
        return gather(v, g) if v.dtype == np.float64 else v[g].astype(float)
    vals = v[rows].tolist()
    return np.asarray([None if x is None else str(x) for x in vals], object)[rep]
