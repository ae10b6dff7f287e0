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
``ecosim.world.world.COMPONENTS``); each swarm's controller, a :func:`child` of the
``swarms`` sequence in the order swarms form (spawn key ``swarms`` key + (k,)); the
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
from collections.abc import Mapping, Sequence

import numpy as np

__all__ = [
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
