"""Batched controllers: a population of controllers of one method, knowledge as arrays.

A :class:`~learning.batched.base.Population` holds the knowledge of many controllers of
one method (one *slot* per controller: swarm slot x state x action arrays), acts and
observes for every deciding slot in one numpy call, copies knowledge between slots, and
appends ethogram rows as columns for all slots at once.  It computes exactly what the
per-object controllers of :func:`learning.make` compute (they stay the reference and the
API for any discrete problem): tests drive both with the same uniform draws and compare
the ethograms.

::

    pop = learning.batched.make_population("irc", {0: (1, 2), 1: (2, 3)}, beta=0.1)
    i = pop.alloc(rng=np.random.default_rng(7), agent=0)
    j = pop.alloc(rng=np.random.default_rng(8), agent=1)
    slots = np.array([i, j])
    k = pop.act(slots, pop.encode([0, 1]))          # positions in A(s)
    pop.observe(slots, rewards, pop.encode(next_states))
    eth = pop.end(slots)                             # the slots' ethograms, stacked

What a population needs that a per-object controller does not: a fixed action set A(s)
per state (given at construction), and states and actions as labels it can index.
"""

from learning.batched.base import Population, SlotUniforms, make_population, population_names

# the method modules register themselves
from learning.batched import preference as _preference  # noqa: F401,E402
from learning.batched import offpolicy as _offpolicy  # noqa: F401,E402
from learning.batched import tabular as _tabular  # noqa: F401,E402

__all__ = ["Population", "SlotUniforms", "make_population", "population_names"]
