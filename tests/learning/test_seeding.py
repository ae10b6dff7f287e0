"""learning.seeding: one stream per name, spawn keys that rebuild them, the unseeded warning."""

import warnings

import numpy as np
import pytest

import learning
from learning import seeding


def test_spawn_keys_rebuild_each_stream_from_the_seed():
    """A manifest's spawn key and the seed give back exactly the component's stream."""
    seqs = seeding.sequences(42, ("weather", "bots", "swarms"))
    keys = seeding.spawn_keys(seqs)
    assert keys == {"weather": [0], "bots": [1], "swarms": [2]}
    draws = {k: g.random(5).tolist() for k, g in seeding.streams(42, list(keys)).items()}
    for name, key in keys.items():
        again = np.random.Generator(np.random.PCG64(np.random.SeedSequence(42, spawn_key=key)))
        assert again.random(5).tolist() == draws[name]
    assert draws["weather"] != draws["bots"]


def test_a_name_added_at_the_end_shifts_no_earlier_stream():
    """Streams are spawned in order: appending a component keeps the others' draws."""
    a = seeding.streams(3, ("x", "y"))
    b = seeding.streams(3, ("x", "y", "z"))
    assert a["y"].random(4).tolist() == b["y"].random(4).tolist()


def test_names_must_be_distinct():
    """Two components of one name would share a stream: refused."""
    with pytest.raises(ValueError, match="distinct"):
        seeding.sequences(0, ("a", "a"))


def test_children_are_spawned_in_turn_with_extended_keys():
    """``child`` gives the k-th stream of a sequence, spawn key = parent key + (k,)."""
    swarms = seeding.sequences(5, ("w", "swarms"))["swarms"]
    first, second = seeding.child(swarms), seeding.child(swarms)
    assert first.bit_generator.seed_seq.spawn_key == (1, 0)
    assert second.bit_generator.seed_seq.spawn_key == (1, 1)
    assert first.random() != second.random()


def test_children_give_the_streams_child_gives():
    """``Children`` hands out, in turn, exactly ``child``'s generators: across a block of
    precomputed states, for seeds of one or many words and keys of any length, starting
    after the children the sequence had spawned; spawning from them is the same too."""
    n = seeding.Children.BLOCK + 3
    for seed, key in ((1, (6,)), (2**70 + 5, (1, 2)), (None, ()), ([3, 2**40], (2**33,))):
        seq = np.random.SeedSequence(seed, spawn_key=key)
        ref = np.random.SeedSequence(seq.entropy, spawn_key=key)
        seq.spawn(2), ref.spawn(2)
        kids = seeding.Children(seq)
        assert kids.exact
        for k in range(n):
            ours, theirs = kids.next(), seeding.child(ref)
            if k in (0, n - 1):
                assert ours.bit_generator.seed_seq.spawn_key == (*key, 2 + k)
                assert ours.spawn(1)[0].random(2).tolist() == theirs.spawn(1)[0].random(2).tolist()
            assert ours.random(3).tolist() == theirs.random(3).tolist()


def test_keyed_streams_depend_on_the_key_only():
    """The same (seed, key) gives the same stream; another key another one."""
    assert seeding.keyed(7, 3).random(3).tolist() == seeding.keyed(7, 3).random(3).tolist()
    assert seeding.keyed(7, 3).random() != seeding.keyed(7, 4).random()


def test_a_controller_without_a_seed_warns_from_the_callers_line():
    """``make`` without seed or rng warns once, attributed to this file; with a seed, silent."""
    with pytest.warns(seeding.UnseededWarning, match="'irc' built without a seed") as rec:
        learning.make("irc")
    assert rec[0].filename == __file__
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        learning.make("irc", seed=1)
        learning.make("irc", rng=np.random.default_rng(1))


def test_copy_spawns_its_stream_and_leaves_the_originals_draws_alone():
    """copy() without rng spawns from the original's generator; the original draws on as
    if it had never been copied, and two copies draw differently."""
    ctl, twin = learning.make("irc", seed=3), learning.make("irc", seed=3)
    first, second = ctl.copy(), ctl.copy()
    assert ctl.rng.random(4).tolist() == twin.rng.random(4).tolist()
    assert first.rng.bit_generator.seed_seq.spawn_key == (0,)
    assert second.rng.bit_generator.seed_seq.spawn_key == (1,)
    assert first.rng.random() != second.rng.random()


def test_children_take_is_next_in_turn():
    """``take(n)`` hands out the next n of ``next``'s generators, across block ends."""
    one, many = (seeding.Children(np.random.SeedSequence(4)) for _ in range(2))
    ref = [one.next().random() for _ in range(seeding.Children.BLOCK + 40)]
    got = [g.random() for n in (5, seeding.Children.BLOCK + 30, 1, 4) for g in many.take(n)]
    assert got == ref and many.k == one.k
