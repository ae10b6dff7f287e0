"""The ecosystem as a PettingZoo ``ParallelEnv``: swarms are the agents.

::

    from ecosim.env import parallel_env
    env = parallel_env("scenarios/storm.yaml", seed=7, max_time=120)
    obs, infos = env.reset()
    while env.agents:
        actions = {a: policy(obs[a]) for a in env.agents}   # index k - 1 for action k
        obs, rewards, terminations, truncations, infos = env.step(actions)

It drives the world's decision boundary (:class:`ecosim.world.World`) exactly as
``ecosim run`` does; docs/environments.md has the full contract.  In short:

* **Agents** are the swarms that exist, ``"swarm_<id>"`` (ids count up from 0 in the
  order swarms form).  A swarm that forms appears in ``env.agents`` at the next step; a
  swarm that dissolves or is absorbed by another (a merge) is ``terminated`` and never
  returns (its bots may form a *new* swarm, a new agent).  A swarm climbing onto or
  down from a wire is *busy*: it stays an agent and gets an observation whose mask
  allows only the action it is carrying out (Mount or Dismount, "carry on"); that action
  does nothing and earns 0.  ``possible_agents`` lists the agents of the current run so
  far (swarms can form at any time, so no fixed list exists).
* **Observation** per agent: ``{"state": Discrete(18) (Table 4), "pc": Discrete(8)
  (proximate cause), "action_mask": int8[12] (Table 7: index k-1 for action k), "size":
  Discrete(max_size + 1), "charge": float32[1] (mean member charge)}``.
* **Action** ``Discrete(12)``: index ``k - 1`` for Table 5 action ``k``.  An action
  outside the mask raises :class:`~ecosim.world.boundary.IllegalActionError` naming the
  agent, its state and A(s); with ``illegal_actions="first"`` it is replaced by the first
  action of A(s) instead (for checkers that sample without the mask).
* **Rewards** are Table 6, for the action just taken (0 for a busy swarm).
* **Episodes** of §7 (2-4 s) are reported in ``infos[agent]["episodes_ended"]``.
* **Truncation** for every agent at ``max_time`` (default: the scenario's duration).
"""

from __future__ import annotations

import functools
import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
from gymnasium import spaces
from pettingzoo import ParallelEnv

from ecosim.errors import EcosimError, ScenarioError
from ecosim.scenario import Scenario, check_controller, load
from ecosim.world import tables as T
from ecosim.world.boundary import Batch, Ended, EpisodeEnded, Event, Formed, IllegalActionError
from ecosim.world.world import World
from learning import seeding

__all__ = ["EcosimParallelEnv", "EnvArgumentError", "IllegalActionError", "parallel_env"]

#: Where the shipped scenarios live (``parallel_env("storm")`` finds storm.yaml there).
SCENARIO_DIR = Path(__file__).resolve().parents[1] / "scenarios"
_ILLEGAL = ("raise", "first")
_NO_MASK = np.zeros(12, np.int8)


class EnvArgumentError(EcosimError, ValueError):
    """A bad argument to :func:`parallel_env` (seed, max_time, render mode, scenario)."""


def agent_name(swarm: int) -> str:
    """The agent id of swarm ``swarm``."""
    return f"swarm_{swarm}"


def parallel_env(
    scenario: str | Path | Scenario,
    *,
    seed: int | None = None,
    max_time: float | None = None,
    render_mode: str | None = None,
    illegal_actions: str = "raise",
    **overrides: Any,
) -> EcosimParallelEnv:
    """A PettingZoo ParallelEnv of ``scenario``.

    Args:
        scenario: a scenario file, the name of a shipped one (``"storm"``), or a
            :class:`~ecosim.scenario.Scenario`.
        seed: the run's seed (default: the scenario's); ``reset(seed=...)`` overrides it.
        max_time: simulated seconds after which every agent is truncated (default: the
            scenario's duration).
        render_mode: ``None`` or ``"rgb_array"`` (:meth:`EcosimParallelEnv.render` returns
            the world now as an RGB image, drawn as ``ecosim replay`` draws a run).
        illegal_actions: ``"raise"`` (default) or ``"first"`` (replace an action outside
            the mask by the first action of A(s)).
        **overrides: scenario keys, validated as in a scenario file: a section as a dict
            (merged into it, ``bots={"count": 20}``) or a dotted path
            (``**{"bots.count": 20}``).

    Raises:
        ScenarioError: the scenario or an override is invalid (one message, every problem).
        EnvArgumentError: a bad seed, max_time, render_mode or illegal_actions.
    """
    sc = _resolve(scenario)
    if overrides:
        sc = _override(sc, overrides)
    if seed is not None:
        sc = sc.model_copy(update={"seed": _check_seed(seed)})
    if max_time is not None:
        if isinstance(max_time, bool) or not isinstance(max_time, (int, float)) or not (
            math.isfinite(max_time) and max_time > 0
        ):
            raise EnvArgumentError(
                f"max_time must be a positive number of seconds (got {max_time!r})"
            )
    if render_mode not in (None, *EcosimParallelEnv.metadata["render_modes"]):
        raise EnvArgumentError(
            f"render_mode {render_mode!r} is not available: use None or 'rgb_array'"
        )
    if illegal_actions not in _ILLEGAL:
        raise EnvArgumentError(
            f"illegal_actions must be one of {', '.join(_ILLEGAL)} (got {illegal_actions!r})"
        )
    return EcosimParallelEnv(
        sc, max_time=float(max_time or sc.duration), illegal_actions=illegal_actions,
        render_mode=render_mode,
    )


def _check_seed(seed: Any) -> int:
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise EnvArgumentError(f"seed must be a non-negative integer (got {seed!r})")
    return int(seed)


def _resolve(scenario: Any) -> Scenario:
    if isinstance(scenario, Scenario):
        return scenario
    if not isinstance(scenario, (str, Path)):
        raise EnvArgumentError(
            f"scenario must be a file path, a shipped scenario's name or a Scenario"
            f" (got {type(scenario).__name__})"
        )
    path = Path(scenario)
    if not path.exists() and (SCENARIO_DIR / f"{scenario}.yaml").exists():
        path = SCENARIO_DIR / f"{scenario}.yaml"
    if not path.exists():
        shipped = sorted(p.stem for p in SCENARIO_DIR.glob("*.yaml"))
        raise EnvArgumentError(
            f"no scenario file {str(scenario)!r} (shipped scenarios: {', '.join(shipped)})"
        )
    return load(path)


def _override(sc: Scenario, overrides: Mapping[str, Any]) -> Scenario:
    """``sc`` with ``overrides`` applied (sections merged, dotted paths set), revalidated."""
    from pydantic import ValidationError

    from ecosim.scenario.loader import problems_from_validation
    from ecosim.scenario.yamlpos import Located, format_path

    data = sc.model_dump()
    problems = []
    for key, value in overrides.items():
        *parents, last = key.split(".")
        node: dict[str, Any] | None = data
        seen: list[str] = []
        for p in parents:
            child = node.get(p) if isinstance(node, dict) else None
            if not isinstance(child, dict):
                node = None
                break
            node, seen = child, [*seen, p]
        if node is None or last not in node:
            where = ".".join([*seen, (parents + [last])[len(seen)]])
            known = ", ".join(sorted(node if isinstance(node, dict) else data))
            problems.append(f"{where}: unknown scenario key (known here: {known})")
            continue
        if isinstance(value, Mapping) and isinstance(node[last], dict):
            node[last] = {**node[last], **value}
        else:
            node[last] = value
    if problems:
        raise ScenarioError([f"override {p}" for p in problems])
    try:
        out = Scenario.model_validate(data)
    except ValidationError as exc:
        raise ScenarioError(
            [f"override {format_path(p.path)}: {p.message}"
             for p in problems_from_validation(exc, Scenario, Located())]
        ) from None
    check_controller(out)
    return out


class EcosimParallelEnv(ParallelEnv):
    """The ecosystem world of one scenario as a PettingZoo ParallelEnv (see the module).

    Attributes:
        world: the world of the current run (after :meth:`reset`).
        events: the world's events (:mod:`ecosim.world.boundary`) since the previous
            step, in order: for drivers that keep their own per-swarm learners with the
            knowledge that travels with bots (App. A), as ``ecosim run`` does.
    """

    metadata: dict[str, Any] = {"name": "ecosim_v0", "render_modes": ["rgb_array"],
                                "is_parallelizable": True}

    def __init__(self, scenario: Scenario, *, max_time: float, illegal_actions: str = "raise",
                 render_mode: str | None = None):
        self.scenario = scenario
        self.max_time = float(max_time)
        self.render_mode = render_mode
        self.illegal_actions = illegal_actions
        self.agents: list[str] = []
        self.possible_agents: list[str] = []
        self.events: list[Event] = []
        self.world: World | None = None
        self._seed = scenario.seed
        self._runs = 0
        self._batch: Batch | None = None
        self._row: dict[int, int] = {}
        self._last: dict[int, tuple[int, int, int]] = {}  # swarm -> (s, pc, a) of its last step
        self._episode = 0
        self._size_space = spaces.Discrete(scenario.bots.swarm.max_size + 1)
        self._obs_space = spaces.Dict(
            {
                "state": spaces.Discrete(T.N_STATES),
                "pc": spaces.Discrete(len(T.PC)),
                "action_mask": spaces.Box(0, 1, (12,), np.int8),
                "size": self._size_space,
                "charge": spaces.Box(0.0, 1.0, (1,), np.float32),
            }
        )

    # -- spaces -----------------------------------------------------------------------
    def observation_space(self, agent: str) -> spaces.Dict:
        """The same Dict space for every agent."""
        return self._obs_space

    @functools.lru_cache(maxsize=None)  # noqa: B019 - one space object per agent, as PettingZoo asks
    def action_space(self, agent: str) -> spaces.Discrete:
        """``Discrete(12)``: index ``k - 1`` for Table 5 action ``k`` (its sampler seeded
        from the env's seed and the swarm id, so that two envs with one seed sample alike)."""
        return spaces.Discrete(12, seed=seeding.keyed(self._seed, max(_swarm_id(agent), 0)))

    # -- the run ----------------------------------------------------------------------
    def reset(self, seed: int | None = None, options: dict | None = None):
        """Start a new run: ``seed`` (default: the env's seed for the first run, then
        that seed + 1, + 2, ... for later runs) determines it completely."""
        if seed is not None:
            self._seed, self._runs = _check_seed(seed), 0
        run_seed = self._seed + self._runs
        self._runs += 1
        self.world = World(self.scenario.model_copy(update={"seed": run_seed}))
        self.world.stop_at(self.max_time)
        self.agents = []
        self.possible_agents.clear()  # the list object stays: wrappers hold it
        self._episode = 0
        self._last = {}
        self.events = []
        ended: list[dict[str, Any]] = []
        self._next(ended)
        obs = {a: self._observe(a) for a in self.agents}
        infos = {a: self._info(a, ended) for a in self.agents}
        return obs, infos

    def step(self, actions: Mapping[str, Any]):
        """Apply one action per deciding agent; run to the next decision step."""
        if self.world is None:
            raise RuntimeError("call reset() before step()")
        before = list(self.agents)
        rewards = dict.fromkeys(before, 0.0)
        if self._batch is not None:
            acts = self._actions(actions)
            r = self.world.apply(acts)
            for sid, ri in zip(self._batch.swarms.tolist(), r.tolist()):
                rewards[agent_name(sid)] = ri
        self.events = []
        ended: list[dict[str, Any]] = []
        gone = self._next(ended)
        truncated = self._batch is None
        every = before + [a for a in self.agents if a not in rewards]
        for a in every:
            rewards.setdefault(a, 0.0)
        terminations = {a: a in gone for a in every}
        truncations = {a: truncated and a not in gone for a in every}
        obs = {a: self._observe(a) for a in every}
        infos = {a: self._info(a, ended) for a in every}
        if truncated:
            self.agents = []
        return obs, rewards, terminations, truncations, infos

    def render(self) -> np.ndarray | None:
        """With ``render_mode="rgb_array"``: the world now, RGB ``uint8`` (720 x 960 x 3),
        drawn by :mod:`ecosim.replay` (the symbols of ``ecosim replay``); else ``None``."""
        if self.render_mode is None:
            return None
        if self.world is None:
            raise RuntimeError("call reset() before render()")
        from ecosim.replay.live import render

        return render(self.world)

    def close(self) -> None:
        """Drop the world."""
        self.world = None

    # -- inside -----------------------------------------------------------------------
    def _live_world(self) -> World:
        """The world of the current run (``reset`` makes it)."""
        if self.world is None:
            raise RuntimeError("call reset() first")
        return self.world

    def _next(self, ended: list[dict[str, Any]]) -> set[str]:
        """Advance to a batch with deciding swarms (or the end); update the agents; the
        agents that ceased to exist on the way."""
        gone: set[str] = set()
        new: list[str] = []
        while True:
            batch = self._live_world().advance()
            events = [] if batch is None else batch.events
            self.events.extend(events)
            for ev in events:
                if type(ev) is Formed:
                    new.append(agent_name(ev.swarm))
                elif type(ev) is Ended:
                    name = agent_name(ev.swarm)
                    if name in new:
                        new.remove(name)  # formed and gone between two steps: never seen
                    else:
                        gone.add(name)
                elif type(ev) is EpisodeEnded:
                    ended.append(
                        {"index": ev.index, "start": ev.start, "end": ev.end,
                         "mean_reward": None if math.isnan(ev.mean_reward) else ev.mean_reward}
                    )
                    self._episode = ev.index + 1
            if batch is None or len(batch):
                break
        self._batch = batch
        self._row = {} if batch is None else {sid: i for i, sid in enumerate(batch.swarms.tolist())}
        for name in gone:
            self._last.pop(_swarm_id(name), None)
        self.agents = [a for a in self.agents if a not in gone] + new
        self.possible_agents.extend(new)
        return gone

    def _actions(self, actions: Mapping[str, Any]) -> np.ndarray:
        batch, reg = self._batch, self._live_world().registry
        if batch is None:  # step() calls this only while swarms decide
            raise RuntimeError("no swarm decides: the run is over")
        out = np.empty(len(batch), np.int64)
        for i, (sid, s) in enumerate(zip(batch.swarms.tolist(), batch.s.tolist())):
            name = agent_name(sid)
            if name not in actions:
                raise IllegalActionError(f"{name}: no action given (it decides in state {s})")
            out[i] = self._legal(name, s, actions[name], batch.mask[i])
        live = set(self.agents)
        for a, value in actions.items():
            if a not in live:
                raise IllegalActionError(
                    f"action for {a!r}, which is not a live agent (live: {', '.join(self.agents)})"
                )
            sid = _swarm_id(a)
            sw = reg.swarms.get(sid)
            if sw is not None and sw.busy and sid in self._last:
                s, _, last = self._last[sid]
                self._legal(a, s, value, self._busy_mask(last))
        for sid, s, pc, act in zip(batch.swarms.tolist(), batch.s.tolist(), batch.pc.tolist(),
                                   out.tolist()):
            self._last[sid] = (s, pc, act)
        return out

    def _legal(self, agent: str, s: int, value: Any, mask: np.ndarray) -> int:
        if isinstance(value, np.ndarray) and value.shape == ():
            value = value[()]
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
            raise IllegalActionError(
                f"{agent}: action must be an integer index 0-11 (got {value!r})"
            )
        k = int(value)
        if 0 <= k < 12 and mask[k]:
            return k + 1
        if self.illegal_actions == "first":
            return int(np.flatnonzero(mask)[0]) + 1
        allowed = [int(i) + 1 for i in np.flatnonzero(mask)]
        raise IllegalActionError(
            f"{agent}: action index {k} (Table 5 action {k + 1}) is not available in state {s};"
            f" A({s}) = {allowed} (indices {[a - 1 for a in allowed]})"
        )

    @staticmethod
    def _busy_mask(a: int) -> np.ndarray:
        m = np.zeros(12, np.int8)
        m[a - 1] = 1
        return m

    def _observe(self, agent: str) -> dict[str, Any]:
        sid = _swarm_id(agent)
        world = self._live_world()
        sw = world.registry.swarms.get(sid)
        b = self._batch
        if sw is None:  # gone: a terminal observation (state 17: not in a swarm)
            return self._obs(17, T.PC["alone"], _NO_MASK, 0, 0.0)
        i = self._row.get(sid)
        if i is not None and b is not None:  # _row is empty when there is no batch
            return self._obs(int(b.s[i]), int(b.pc[i]), b.mask[i], int(b.size[i]),
                             float(b.charge[i]))
        # busy: the state of the decision that started the climb, "carry on" only
        s, pc, a = self._last[sid]
        charge = float(world.bots.charge[sw.members].mean())
        return self._obs(s, pc, self._busy_mask(a), len(sw.members), charge)

    def _obs(self, s: int, pc: int, mask: np.ndarray, size: int, charge: float) -> dict[str, Any]:
        return {
            "state": np.int64(s),
            "pc": np.int64(pc),
            "action_mask": np.asarray(mask, np.int8).copy(),
            "size": np.int64(min(size, int(self._size_space.n) - 1)),
            "charge": np.array([min(max(charge, 0.0), 1.0)], np.float32),
        }

    def _info(self, agent: str, ended: list[dict[str, Any]]) -> dict[str, Any]:
        world = self._live_world()
        sw = world.registry.swarms.get(_swarm_id(agent))
        return {
            "t": world.now,
            "deciding": bool(sw is not None and not sw.busy and self._batch is not None),
            "busy": bool(sw is not None and sw.busy),
            "episode": self._episode,
            "episodes_ended": list(ended),
        }


def _swarm_id(agent: str) -> int:
    try:
        return int(str(agent).removeprefix("swarm_"))
    except ValueError:
        return -1
