"""The one seeding scheme of the project: a run's seed, one random stream per component.

Every run is fully determined by its seed.  The seed is the entropy of one root
``numpy.random.SeedSequence``; each component that draws random numbers gets its own
child of that root, spawned in a fixed order of names, and a ``numpy.random.Generator``
(PCG64) on it.  The child's *spawn key* (its index in that order, as a list) is what the
run's manifest records under ``rng_streams``, so a reader can rebuild any stream as
``Generator(PCG64(SeedSequence(seed, spawn_key=key)))``::

    seqs = seeding.sequences(seed, ("weather", "bots", "swarms"))
    rng = seeding.generators(seqs)             # name -> Generator
    manifest["rng_streams"] = seeding.spawn_keys(seqs)   # {"weather": [0], ...}
    rng = seeding.streams(seed, names)         # the same generators in one call

Who uses it: the ecosystem world (one stream per component,
``ecosim.world.world.COMPONENTS``); each swarm's controller, the next of the
:class:`Children` of the ``swarms`` sequence in the order swarms form (the stream
:func:`child` would give, spawn key ``swarms`` key + (k,)); the
tracker and the Gymnasium tracker env (``rig``, ``episodes``, ``controller``); the
learning problems and the sweep's problem kind (``controller``, ``problem``).  Adding a
name at the end of a list never shifts the streams before it.

A controller copied with :meth:`learning.Controller.copy` draws from a stream spawned from
its original's generator (:func:`spawn_from`): the original's own draws are untouched.
A controller built with neither ``seed`` nor ``rng`` draws from fresh OS
entropy and says so once, with an :class:`UnseededWarning` (:func:`unseeded`); that is
the only place that happens.
"""

from __future__ import annotations

import os
import sys
import warnings
from collections.abc import Iterable, Mapping, Sequence
from typing import Any

import numpy as np

__all__ = [
    "Children",
    "UnseededWarning",
    "child",
    "generator",
    "generators",
    "keyed",
    "sequences",
    "spawn_from",
    "spawn_keys",
    "streams",
    "unseeded",
]


class UnseededWarning(UserWarning):
    """A controller was built without a seed: its draws cannot be reproduced."""


def sequences(seed: int | None, names: Sequence[str]) -> dict[str, np.random.SeedSequence]:
    """One child of ``SeedSequence(seed)`` per name, spawned in the order of ``names``.

    The i-th name gets spawn key ``(i,)``.
    """
    if len(set(names)) != len(names):
        raise ValueError(f"stream names must be distinct (got {list(names)})")
    root = np.random.SeedSequence(seed)
    return dict(zip(names, root.spawn(len(names)), strict=True))


def generators(seqs: Mapping[str, np.random.SeedSequence]) -> dict[str, np.random.Generator]:
    """A PCG64 ``Generator`` on each seed sequence of ``seqs``."""
    return {k: np.random.Generator(np.random.PCG64(ss)) for k, ss in seqs.items()}


def streams(seed: int | None, names: Sequence[str]) -> dict[str, np.random.Generator]:
    """Name -> its own ``Generator``, spawned from ``SeedSequence(seed)`` in that order."""
    return generators(sequences(seed, names))


def spawn_keys(seqs: Mapping[str, np.random.SeedSequence]) -> dict[str, list[int]]:
    """Name -> spawn key (a list of ints): what a manifest records under ``rng_streams``."""
    return {k: list(ss.spawn_key) for k, ss in seqs.items()}


def child(seq: np.random.SeedSequence) -> np.random.Generator:
    """A ``Generator`` on the next child of ``seq`` (spawn key: ``seq``'s key + (k,)).

    For streams made on demand in a determined order (one per swarm, as swarms form).
    """
    return np.random.Generator(np.random.PCG64(seq.spawn(1)[0]))


# SeedSequence's hash (numpy/random/bit_generator.pyx, after O'Neill's seed_seq_fe), on
# 32-bit words: mixing the entropy into the pool, and drawing a state from the pool
_M32 = 0xFFFFFFFF
_INIT_A, _MULT_A, _INIT_B, _MULT_B = 0x43B0D7E5, 0x931E8875, 0x8B51F9DD, 0x58F38DED
_MIX_L, _MIX_R, _XSHIFT = 0xCA01F9DD, 0x4973F715, 16


def _words(value: object) -> list[int]:
    """``value`` (an int or a sequence of them) as SeedSequence reads it: 32-bit words,
    least significant first, per int."""
    items: Iterable[Any] = value if isinstance(value, (list, tuple, np.ndarray)) else [value]
    out: list[int] = []
    for v in map(int, items):
        out.append(v & _M32)
        while v > _M32:
            v >>= 32
            out.append(v & _M32)
    return out


def _mix(x: int, y: int) -> int:
    r = (_MIX_L * x - _MIX_R * y) & _M32
    return r ^ (r >> _XSHIFT)


class _Hash:
    """SeedSequence's ``hashmix`` and the multiplier it advances (data-independent)."""

    def __init__(self, h: int) -> None:
        self.h = h

    def __call__(self, v: Any) -> Any:
        v = v ^ self.h
        self.h = (self.h * _MULT_A) & _M32
        v = (v * self.h) & _M32
        return v ^ (v >> _XSHIFT)


class _Sibling(np.random.bit_generator.ISpawnableSeedSequence):
    """A child seed sequence whose PCG64 state was worked out with its siblings'; anything
    else asked of it is answered by the ``SeedSequence`` itself, built on demand."""

    def __init__(self, parent: np.random.SeedSequence, k: int, state: np.ndarray) -> None:
        self.parent, self.k, self.state = parent, k, state
        self._seq: np.random.SeedSequence | None = None

    @property
    def seq(self) -> np.random.SeedSequence:
        """The very seed sequence (``parent``'s k-th child)."""
        if self._seq is None:
            p = self.parent
            self._seq = np.random.SeedSequence(
                p.entropy, spawn_key=(*p.spawn_key, self.k), pool_size=p.pool_size
            )
        return self._seq

    @property
    def spawn_key(self) -> tuple[int, ...]:
        return (*self.parent.spawn_key, self.k)

    def generate_state(self, n_words: int, dtype: Any = np.uint32) -> np.ndarray:
        if n_words == 4 and np.dtype(dtype) == np.uint64:  # what PCG64 asks for
            return self.state.copy()
        return self.seq.generate_state(n_words, dtype)

    def spawn(self, n_children: int) -> list[Any]:
        """``n_children`` children of the very seed sequence (``SeedSequence``s)."""
        return self.seq.spawn(n_children)


class Children:
    """The children of ``seq`` as generators, in spawn order: the k-th :meth:`next` is the
    generator ``child`` would give for spawn key ``seq``'s key + (k,), counting from the
    children ``seq`` had already spawned.

    For one stream per swarm, thousands of which may form in one tick: the seed sequences'
    hash runs on arrays for a block of children at once (only the last word of their
    entropy, k, differs), instead of a ``SeedSequence`` and its hash per child.  ``seq``
    itself does not count these children: hand its children out through one ``Children``.
    """

    BLOCK = 256

    def __init__(self, seq: np.random.SeedSequence) -> None:
        self.seq = seq
        self.k = seq.n_children_spawned
        self._states = np.zeros((0, 4), np.uint64)
        self._first = self.k  # the child of the first row of _states
        # the pool with all of a child's entropy but its last word, k, mixed in
        run = _words(seq.entropy)
        run += [0] * max(0, seq.pool_size - len(run))
        head = run + _words(seq.spawn_key)
        self._pool, self._hash = self._mix_in(head, seq.pool_size)
        probe = np.random.SeedSequence(seq.entropy, spawn_key=(*seq.spawn_key, self.k),
                                       pool_size=seq.pool_size)
        # the hash as numpy has it, or else one SeedSequence per child
        self.exact = bool((probe.generate_state(4, np.uint64) == self._block(self.k, 1)).all())

    @staticmethod
    def _mix_in(ent: list[int], size: int) -> tuple[list[int], int]:
        """SeedSequence.mix_entropy of ``ent`` into a fresh pool: (pool, hash multiplier)."""
        hm = _Hash(_INIT_A)
        pool = [hm(ent[i] if i < len(ent) else 0) for i in range(size)]
        for i_src in range(size):
            for i_dst in range(size):
                if i_src != i_dst:
                    pool[i_dst] = _mix(pool[i_dst], hm(pool[i_src]))
        for w in ent[size:]:
            for i_dst in range(size):
                pool[i_dst] = _mix(pool[i_dst], hm(w))
        return pool, hm.h

    def _block(self, k0: int, n: int) -> np.ndarray:
        """PCG64 seeds (``generate_state(4, uint64)``) of children k0 .. k0+n-1 (n x 4)."""
        k = np.arange(k0, k0 + n, dtype=np.uint64).astype(np.uint32)
        hm = _Hash(self._hash)
        pool = []
        for p in self._pool:  # _mix(p, hm(k)) on arrays (uint32: wraps as C does)
            r = np.uint32((_MIX_L * p) & _M32) - np.uint32(_MIX_R) * hm(k)
            pool.append(r ^ (r >> np.uint32(_XSHIFT)))
        words = np.empty((n, 8), np.uint32)
        h = _INIT_B
        for i in range(8):
            v = pool[i % len(pool)] ^ np.uint32(h)
            h = (h * _MULT_B) & _M32
            v = v * np.uint32(h)
            words[:, i] = v ^ (v >> np.uint32(_XSHIFT))
        return words.astype("<u4").view("<u8").astype(np.uint64)

    def next(self) -> np.random.Generator:
        """The generator of the next child."""
        k = self.k
        self.k += 1
        if not self.exact or k >= 1 << 32:  # a k of two words: numpy's own way
            return np.random.Generator(np.random.PCG64(np.random.SeedSequence(
                self.seq.entropy, spawn_key=(*self.seq.spawn_key, k),
                pool_size=self.seq.pool_size)))
        row = k - self._first
        if row >= len(self._states):
            self._first, row = k, 0
            self._states = self._block(k, self.BLOCK)
        seq = _Sibling(self.seq, k, self._states[row])
        return np.random.Generator(np.random.PCG64(seq))  # type: ignore[arg-type]  # any ISeedSequence

    def take(self, n: int) -> list[np.random.Generator]:
        """The generators of the next ``n`` children (:meth:`next` ``n`` times), the seeds
        of those not yet worked out hashed in one block (a tick may form thousands)."""
        k = self.k
        if self.exact and k + n <= 1 << 32 and k - self._first + n > len(self._states):
            self._first, self._states = k, self._block(k, max(n, self.BLOCK))
        return [self.next() for _ in range(n)]


def generator(seed: int | None) -> np.random.Generator:
    """The single stream of an owner that needs only one (``default_rng(seed)``).

    ``seed=None`` draws fresh OS entropy; a controller goes through :func:`unseeded`.
    """
    return np.random.default_rng(seed)


def keyed(seed: int, *key: int) -> np.random.Generator:
    """A stream named by integers (``SeedSequence([seed, *key])``), outside the spawn tree.

    For streams asked for in no fixed order, such as a PettingZoo agent's action-space
    sampler (the env's seed and the swarm id): the same key gives the same stream.
    """
    return np.random.Generator(np.random.PCG64(np.random.SeedSequence([seed, *key])))


def spawn_from(rng: np.random.Generator) -> np.random.Generator:
    """A new, independent stream spawned from ``rng`` (``Generator.spawn``).

    ``rng``'s own sequence of draws is unchanged; only its seed sequence counts one more
    child (spawn key: ``rng``'s key + (k,) for its k-th spawn).  Used by
    :meth:`learning.Controller.copy`.
    """
    return rng.spawn(1)[0]


def unseeded(who: str) -> np.random.Generator:
    """A fresh-entropy ``Generator`` for a controller built without ``seed`` or ``rng``.

    The one place a controller without a seed gets its generator: it warns with
    :class:`UnseededWarning`, attributed to the first caller outside ``learning`` (so
    Python's default filter shows it once per place in the user's code), that the
    controller's draws are not reproducible.  Pass ``seed=`` to :func:`learning.make` or
    ``rng=`` to the constructor to silence it.
    """
    here = os.path.dirname(os.path.abspath(__file__))
    frame, level = sys._getframe(0), 1
    while frame.f_back is not None and frame.f_code.co_filename.startswith(here):
        frame, level = frame.f_back, level + 1
    warnings.warn(
        f"{who} built without a seed: its draws are not reproducible "
        f"(pass seed= to learning.make, or rng=)",
        UnseededWarning,
        stacklevel=level,
    )
    return np.random.default_rng()
