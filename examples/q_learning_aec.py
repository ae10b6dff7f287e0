"""The same independent Q-learners as ``q_learning_parallel.py``, through PettingZoo's
AEC API (``pettingzoo.utils.conversions.parallel_to_aec``): agents act one at a time,
as turn-based learners (and many MARL libraries) expect.

The AEC loop gives each agent, when its turn comes, the observation and the reward
accumulated since its previous action; an agent's step closes its previous transition.
Prints the learning curve beside the uniform random masked policy::

    python examples/q_learning_aec.py --budget 300
"""

from __future__ import annotations

from pettingzoo.utils.conversions import parallel_to_aec
from q_learning_parallel import compare

from ecosim.env import parallel_env


def run(policy, scenario: str, budget: float, seed: int) -> list[float]:
    """One run through the AEC API; the mean reward of each §7 episode."""
    env = parallel_to_aec(parallel_env(scenario, seed=seed, max_time=budget))
    env.reset()
    last: dict[str, tuple[int, int]] = {}  # agent -> (s, a) awaiting its reward
    curve: list[float] = []
    seen_step = None
    for agent in env.agent_iter():
        obs, reward, terminated, truncated, info = env.last()
        s, mask = int(obs["state"]), obs["action_mask"]
        if agent in last:
            ps, pa = last.pop(agent)
            policy.learn(ps, pa, reward, s, mask, terminated)
        if info.get("t") != seen_step:  # one new batch of env steps: count its episode ends
            seen_step = info.get("t")
            curve.extend(e["mean_reward"] for e in info.get("episodes_ended", [])
                         if e["mean_reward"] is not None)
        if terminated or truncated:
            env.step(None)
            continue
        a = policy.act(s, mask)
        last[agent] = (s, a)
        env.step(a)
    env.close()
    return curve


if __name__ == "__main__":
    compare(run, label=" (AEC)")
