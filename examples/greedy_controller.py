"""Your own controller: epsilon-greedy on the mean reward of each (state, action)."""

import dataclasses
import math

import numpy as np

import learning


@dataclasses.dataclass(frozen=True)
class GreedyParams(learning.Params):
    epsilon: float = 0.1
    """Chance of a random action at each decision."""


class Greedy(learning.Controller):
    name = "greedy"
    Params = GreedyParams
    knowledge_fields = ("q", "n")  # what copy(), save() and load() carry

    def __init__(self, params=None, **kw):
        super().__init__(params, **kw)
        self.q, self.n, self.offered = {}, {}, ()

    def act(self, state, actions, *, explore=True):
        if explore:
            self.offered = tuple(actions)  # A(s), for this step's ethogram rows
            if self.rng.random() < self.params.epsilon:
                return actions[self.rng.integers(len(actions))]
        values = [self.q.get((state, a), 0.0) for a in actions]
        return actions[values.index(max(values))]

    def observe(self, state, action, reward, next_state, *, pc=None, t=None, extra=None):
        key = (state, action)
        self.n[key] = self.n.get(key, 0) + 1
        self.q[key] = self.q.get(key, 0.0) + (reward - self.q.get(key, 0.0)) / self.n[key]
        q = [self.q.get((state, a), 0.0) for a in self.offered]
        self.ethogram.record(t, state, pc, self.offered, self.offered.index(action),
                             q, q, reward, math.nan, extra)

    def end_episode(self):
        return self.ethogram.finish()


if __name__ == "__main__":
    learning.check_controller(Greedy(rng=np.random.default_rng(0)))  # seeded: reproducible
    print("Greedy keeps the Controller protocol")
