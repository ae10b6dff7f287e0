"""Batched populations against the per-object controllers: the same uniforms, the same ethograms.

Each per-object controller and its population slot draw from generators seeded alike, so
they see the same uniforms; a random problem (fixed A(s) per state, rewards and moves
from per-agent environment streams) is driven through both, with the world's rare
events in between: knowledge copied from one agent to another between act and observe
(a bot joining as leader), agents ending their episode early (a swarm dissolving) and
new agents arriving mid-episode (a swarm forming) with the knowledge the last one to
leave carried away.  An agent leaves either as the world's batched controllers do
(``retire``: its rows wait for the episode's one expansion) or by its own ``end``.  Every
episode's stacked ethogram must be identical, column by column.
"""

from __future__ import annotations

import numpy as np
import pytest

import learning
from learning.batched import make_population, population_names
from learning.ethogram import Ethogram

ACTION_SETS = {0: (1, 2, 3), 1: (2, 4), 2: (1, 3, 4, 5, 6), 3: (6,), 4: (2, 5, 6, 1)}
N_STATES = 5
REWARD = np.random.default_rng(99).normal(0.0, 1.0, (N_STATES, 7))

METHODS = {
    "irc": {"beta": 0.5, "alpha": 0.3},
    "rcrc": {"beta": 0.5},
    "ac": {"beta": 0.4, "gamma": 0.9},
    "acrc": {"beta": 0.4, "gamma": 0.9, "reference": "overall"},
    "mc": {"epsilon": 0.3, "gamma": 0.9},
    "toe": {"epsilon": 0.3},
    "eoe": {"epsilon": 0.3},
    "q_learning": {"epsilon": 0.2},
    "sarsa": {"epsilon": 0.2, "gamma": 0.9},
    "mc_wis": {"epsilon": 0.3},
    "gradient_bandit": {"alpha": 0.3},
    "ac_td": {},
}
VARIANTS = [
    ("rcrc", {"beta": 0.2, "reference": "overall"}),
    ("acrc", {"beta": 0.2}),
    ("q_learning", {"exploration": "softmax", "tau": 0.5}),
    ("sarsa", {"exploration": "softmax", "tau": 1.0}),
    ("gradient_bandit", {"alpha": 0.2, "baseline": False}),
    ("irc", {"beta": 0.5, "record_p": "updated"}),
    ("rcrc", {"beta": 0.5, "absent": "overall"}),
    ("acrc", {"beta": 0.4, "absent": "overall", "record_p": "updated"}),
    ("eoe", {"epsilon": 0.3, "absent": "overall"}),
]


def _env_step(rng, s, a):
    """Reward and next state (state 5 = outside the action sets: terminal)."""
    r = float(REWARD[s, a] + rng.normal(0.0, 0.5))
    nxt = int(rng.integers(0, N_STATES + 1)) if rng.random() < 0.7 else (s + a) % N_STATES
    return round(r, 1), nxt


def _drive(name, params, batched, *, decide_by_reward=False, episodes=5, steps=25,
           leave="retire"):
    """Run the scripted problem; return the list of per-episode ethograms (``leave``: how
    a batched agent leaves mid-episode, ``retire`` or ``end``)."""
    n_agents = 5
    pop = (make_population(name, ACTION_SETS, decide_by_reward=decide_by_reward, **params)
           if batched else None)
    ctl: dict[int, object] = {}
    slot: dict[int, int] = {}
    carried = [None]  # the knowledge of the last agent to leave

    def new_agent(i, episode):
        rng = np.random.default_rng(1000 + i)
        if batched:
            slot[i] = pop.alloc(rng, agent=i, episode=episode)
            if carried[0] is not None:
                pop.load_knowledge(slot[i], carried[0])
        else:
            c = learning.make(name, rng=rng, agent=i, decide_by_reward=decide_by_reward, **params)
            c.ethogram.episode = episode
            if carried[0] is not None:
                c.load_knowledge(carried[0])
            ctl[i] = c

    for i in range(n_agents):
        new_agent(i, 0)
    env = {i: np.random.default_rng(50 + i) for i in range(20)}
    state = {i: int(env[i].integers(0, N_STATES)) for i in range(20)}
    out = []
    next_id = n_agents
    for ep in range(episodes):
        ended: list[Ethogram] = []
        active = list(slot if batched else ctl)
        for t in range(steps):
            ids = [i for i in active if state[i] < N_STATES]
            for i in [i for i in active if state[i] >= N_STATES]:  # terminal: restart
                state[i] = int(env[i].integers(0, N_STATES))
            if batched:
                sl = np.array([slot[i] for i in ids], np.int64)
                k = pop.act(sl, pop.encode([state[i] for i in ids]))
                acts = pop.labels(pop.encode([state[i] for i in ids]), k).tolist()
            else:
                acts = [ctl[i].act(state[i], ACTION_SETS[state[i]]) for i in ids]
            if t == 7 and len(ids) >= 2:  # the second agent takes on the first's knowledge
                a0, a1 = ids[0], ids[1]
                if batched:
                    pop.load_knowledge(slot[a1], pop.knowledge(slot[a0]))
                else:
                    ctl[a1].load_knowledge(ctl[a0].knowledge())
            res = [_env_step(env[i], state[i], a) for i, a in zip(ids, acts)]
            rs = [r for r, _ in res]
            nx = [n for _, n in res]
            pcs = [(i + t) % 3 for i in ids]
            extra = {"size": [2 + i for i in ids], "charge": [0.5 + 0.01 * t for _ in ids]}
            if batched:
                pop.observe(sl, rs, pop.encode(nx), pc=pcs, t=float(t) * 0.2,
                            extra={k: np.asarray(v) for k, v in extra.items()})
            else:
                for j, i in enumerate(ids):
                    ctl[i].observe(state[i], acts[j], rs[j], nx[j], pc=pcs[j], t=float(t) * 0.2,
                                   extra={k: v[j] for k, v in extra.items()})
            for i, n in zip(ids, nx):
                state[i] = n
            if t == 11 and len(active) > 2:  # an agent leaves mid-episode
                gone = active.pop(1)
                if batched and leave == "retire":
                    pop.retire(slot[gone])
                    carried[0] = pop.knowledge(slot.pop(gone))
                elif batched:
                    ended.append(pop.end([slot[gone]]))
                    carried[0] = pop.knowledge(slot[gone])
                    pop.release(slot.pop(gone))
                else:
                    ended.append(ctl[gone].end_episode())
                    carried[0] = ctl.pop(gone).knowledge()
            if t == 15 and ep % 2 == 0:  # a new agent arrives
                new_agent(next_id, ep)
                active.append(next_id)
                next_id += 1
        if batched:
            eth = Ethogram.concat([*ended, pop.end([slot[i] for i in active])])
        else:
            eth = Ethogram.concat([*ended, *[ctl[i].end_episode() for i in active]])
        out.append(eth)
    return out


def _same(a: Ethogram, b: Ethogram, where: str) -> None:
    assert a.column_names == b.column_names, where
    for c in a.column_names:
        x, y = a[c], b[c]
        assert x.dtype == y.dtype, f"{where}: column {c} dtype {x.dtype} != {y.dtype}"
        if x.dtype.kind == "f":
            assert np.array_equal(x, y, equal_nan=True), f"{where}: column {c} differs"
        else:
            assert (x == y).all(), f"{where}: column {c} differs"


@pytest.mark.parametrize("leave", ["retire", "end"])
@pytest.mark.parametrize("name,params", [*METHODS.items(), *VARIANTS])
def test_population_matches_per_object_controllers(name, params, leave):
    ref = _drive(name, params, batched=False)
    got = _drive(name, params, batched=True, leave=leave)
    assert len(ref) == len(got)
    assert sum(len(e) for e in ref) > 300
    for ep, (a, b) in enumerate(zip(ref, got)):
        _same(a, b, f"{name} {params} episode {ep}")


@pytest.mark.parametrize("name", ["irc", "toe"])
def test_an_ethogram_held_is_not_overwritten_by_the_next(name):
    # the next expansion reuses the memory of the last ethogram only when nobody holds it
    pop = make_population(name, ACTION_SETS, **METHODS[name])
    sl = np.array([pop.alloc(np.random.default_rng(i), agent=i) for i in range(4)])
    held, copies = [], []
    for ep in range(3):
        for t in range(6):
            s = pop.encode([(i + t + ep) % N_STATES for i in range(4)])
            pop.act(sl, s)
            pop.observe(sl, [0.1 * t - ep] * 4, pop.encode([(t + 1) % N_STATES] * 4), t=t + 0.5,
                        extra={"size": np.arange(4) + ep})
        eth = pop.end(sl)
        held.append(eth)
        copies.append(Ethogram({k: v.copy() for k, v in eth.columns.items()}))
        pop.end(sl)  # an empty episode between
        del eth
    assert len({float(e["r"].sum()) for e in held}) == 3  # the episodes differ
    for ep, (a, b) in enumerate(zip(held, copies)):
        _same(a, b, f"{name} episode {ep}")


@pytest.mark.parametrize("name", ["irc", "toe"])
def test_decide_by_reward_matches(name):
    ref = _drive(name, METHODS[name], batched=False, decide_by_reward=True, episodes=3)
    got = _drive(name, METHODS[name], batched=True, decide_by_reward=True, episodes=3)
    for ep, (a, b) in enumerate(zip(ref, got)):
        _same(a, b, f"{name} episode {ep}")


def test_every_thesis_method_and_baseline_has_a_population():
    from learning.baselines import BASELINES

    assert set(population_names()) == {"irc", "rcrc", "ac", "acrc", "mc", "toe", "eoe", *BASELINES}


def test_decision_time_p_records_the_preference_before_the_update():
    pop = make_population("irc", {0: (1, 2)}, beta=0.5, p_at="decision")
    sl = np.array([pop.alloc(np.random.default_rng(0))])
    for _ in range(3):
        k = pop.act(sl, pop.encode([0]))
        pop.observe(sl, [1.0], pop.encode([0]))
    eth = pop.end(sl)
    chosen = eth["d"] == 1
    assert eth["p"][chosen][0] == 0.0  # in force at the first decision
    assert int(k[0]) in (0, 1)


def test_copy_knowledge_between_slots_and_refusals():
    pop = make_population("ac", ACTION_SETS)
    a, b = pop.alloc(np.random.default_rng(1)), pop.alloc(np.random.default_rng(2))
    sl = np.array([a])
    pop.act(sl, pop.encode([2]))
    pop.observe(sl, [3.0], pop.encode([2]))
    pop.copy_knowledge(a, b)
    assert np.array_equal(pop.know["p"][a], pop.know["p"][b])
    assert pop.know["count"][b].sum() == 1
    with pytest.raises(learning.ParameterError, match="has not acted"):
        pop.observe(np.array([b]), [0.0], pop.encode([0]))
    with pytest.raises(learning.ParameterError, match="no batched population"):
        make_population("random", ACTION_SETS)
    with pytest.raises(learning.ParameterError, match="unknown parameter"):
        make_population("irc", ACTION_SETS, betta=0.1)


def test_many_slots_grow_and_reuse():
    pop = make_population("irc", ACTION_SETS, capacity=2)
    slots = [pop.alloc(np.random.default_rng(i), agent=i) for i in range(40)]
    assert len(set(slots)) == 40 and pop.cap >= 40
    sl = np.array(slots)
    s = pop.encode([i % N_STATES for i in range(40)])
    pop.act(sl, s)
    pop.observe(sl, np.ones(40), s)
    eth = pop.end(sl)
    assert sorted(set(eth["agent"].tolist())) == list(range(40))
    pop.release(slots[3])
    assert pop.alloc(np.random.default_rng(0)) == slots[3]


@pytest.mark.parametrize("method", ["irc", "sarsa", "ac_td"])
def test_alloc_many_takes_the_slots_single_allocs_take(method):
    """A run of new controllers set up together gets the slots (and the capacity) one
    ``alloc`` after another would, also when the capacity has to grow more than once, and
    each slot draws from its own generator."""
    one, many = (make_population(method, ACTION_SETS, capacity=2) for _ in range(2))
    for pop in (one, many):
        for sl in [pop.alloc(np.random.default_rng(9), agent=i) for i in range(3)][::2]:
            pop.release(sl)  # two free slots below the top, as a run finds them
    ref = [one.alloc(np.random.default_rng(i), agent=i, episode=4) for i in range(37)]
    got = many.alloc_many([np.random.default_rng(i) for i in range(37)], list(range(37)), 4)
    assert got == ref and many.cap == one.cap and many._free == one._free
    sl = np.array(got)
    assert many.uniforms.draw(sl).tolist() == one.uniforms.draw(sl).tolist()
    assert (many.episode[sl] == 4).all() and [many.agent[x] for x in got] == list(range(37))
