# ruff: noqa: E501 — the env card's tables are wider than code lines.
"""Segregation: navigate to your group's goal across a shared arena, without mixing.

| | |
| --- | --- |
| Import | `import segswarm; env = segswarm.parallel_env()` |
| Registered id | `segswarm/Segregation-v0` (PettingZoo parallel registry and Gymnasium) |
| Actions | Discrete |
| Parallel API | Yes (native ParallelEnv; AEC via `segswarm.env()` = `parallel_to_aec`) |
| Agents | `agents = ['learner_0', ..., 'learner_{k-1}']`, k = `n_learners` (default 1) |
| Action shape | `()` |
| Action values | `Discrete(q + 1)`: 0..q-1 sector directions, q = straight to the goal |
| Observation shape | `(2q,)` (`"paper"`), `(2q + 3,)` (`"paper+goal"`); q = `n_sectors` = 8 |
| Observation values | sector counts in [-(n-1), n-1]; goal unit vector in [-1, 1]; distance >= 0 |
| State shape | `(n, 4 + n_groups)`: x, y, vx, vy, one-hot group, per robot |

`n_groups` groups of `robots_per_group` disc robots start segregated on a circle
and must each reach the antipodal goal, so they all cross the centre. The
non-learning robots run a scripted group policy (FL-ORCA by default: flocking kept
collision-free by ORCA). Each *learner* is dropped into a random group and must
learn to keep cohesion with it (ad-hoc teamwork) from local sector counts alone.
This is the task of Kumar et al.'s segregated navigation as studied in "Stand by
me: Learning to keep cohesion in the navigation of heterogeneous swarms".

### Observations

A disc σ1 of radius `r1` (0.5 m) and a ring σ2 between `r1` and `r2` (1.5 m) around
the learner, each cut into q equal sectors in the global frame; sector j covers
angles [-π + j·2π/q, -π + (j+1)·2π/q). The observation is
`(s¹_1..s¹_q, s²_1..s²_q)` where `sⁱ_j` = (own-group robots in sector j of region
i) − (other-group robots there), float32. A robot exactly on a sector boundary
belongs to the upper sector; at distance exactly `r1` it is in σ2, at `r2` it is
not sensed. With `sensing="global"` every robot in the world is counted: region 1
is `dist < r1` and region 2 everything else. `observation="paper+goal"` appends
the unit vector to the goal and the distance to it.

### Actions

Action `a < q` sets the learner's velocity to `w·(cos α_a, sin α_a)` with
α_a = π/q + a·2π/q − π (the centre of sector a, paper eq. 3); action `q` moves
straight to the goal at speed w. Velocities are commanded; pymunk resolves contacts.

### Rewards

`+r` on success; `−r` on collision or lost (captured included); otherwise `+r/ω`
if the learner's distance to its goal decreased this step, `−r/ω` if it increased
and 0 if unchanged (r = `reward_scale`, ω = `max_steps`).

### Termination and truncation

A learner terminates on *success* (its group's mean distance to the goal, the
learner included, is < r2), *collision* (its disc touched another robot: a pymunk
contact in any substep or centre distance < 2·radius), or *lost* (no robot of its
group within r2; *captured* when, at that step, other-group robots lie within r2 in
at least half of its q angular sectors). Priority: collision > lost > success.
All learners are truncated at `max_steps`. A finished learner leaves `env.agents`
and its robot is handed to the scripted policy. With `finished_agents="stay"` (a
fixed agent count, for algorithms that need one) it stays in `env.agents` and in
every step's dicts, frozen: its last observation, reward 0, its done flags held,
its actions ignored, `infos[agent]["active"]` 0 (1 while it acts), the swarm-wide
infos current; its robot goes scripted all the same, so both modes give the same
trajectories. `env.agents` is empty once the episode is over, in both modes.
"stay" is parallel-only (`segswarm.env()` refuses it) and by design does not
follow PettingZoo's "done agents leave `agents`" rule; under torchrl's
`PettingZooWrapper` its `mask` stays true for frozen learners: mask with
`("learner", "info", "active")` instead. `infos[agent]["outcome"]`:
0 running, 1 success, 2 collision, 3 lost, 4 captured, 5 timeout.

Infos (the same numeric keys at reset and every step): `outcome`,
`distance_to_goal`, `group_distance_to_goal`, `swarm_segregated` (0/1),
`collisions_so_far` (contact onsets among all robots this episode),
`robot_index`.

### Arguments

`segswarm.parallel_env(config=None, *, render_mode=None, **fields)`: any field of
:class:`segswarm.SegregationConfig` (`n_groups=2`, `robots_per_group=5`,
`n_learners=1`, `r1=0.5`, `r2=1.5`, `n_sectors=8`, `speed=1.0`, `dt=0.1`,
`substeps=2`, `layout="circle"`, `max_steps=1000`, `reward_scale=1.0`,
`sensing="local"`, `observation="paper"`, `scripted_policy="fl-orca"`, ...).
`reset(seed=None, options=None)` options: `positions` (n×2), `groups` (n),
`goals` (n_groups×2), `learner_robots` (k robot indices, in agent order).

### Version History

* v0: initial release.
"""

from __future__ import annotations

import math
import time
from typing import Any

import gymnasium
import numpy as np
from gymnasium.utils import seeding
from pettingzoo import ParallelEnv
from pettingzoo.utils.conversions import parallel_to_aec

from segswarm.config import SegregationConfig
from segswarm.policies import make_policy
from segswarm.policies.base import SwarmView
from segswarm.sim.contacts import in_contact, pair_codes, touching_pairs
from segswarm.sim.metrics import (
    group_goal_distance,
    is_segregated,
)
from segswarm.sim.neighbors import Neighbors, find_neighbors
from segswarm.sim.outcomes import OUTCOMES, TERMINAL, Outcome, judge
from segswarm.sim.sensing import learner_sensor, sector_centres
from segswarm.sim.spawn import Scene, place_learners, scene_from_options, spawn
from segswarm.sim.world import World

# Bare names kept for code that imported them from here; use Outcome.
RUNNING, SUCCESS, COLLISION, LOST, CAPTURED, TIMEOUT = tuple(Outcome)
# What step() returns: observations, rewards, terminations, truncations, infos.
StepResult = tuple[
    dict[str, np.ndarray],
    dict[str, float],
    dict[str, bool],
    dict[str, bool],
    dict[str, dict[str, Any]],
]
STAGES = ("policy", "orca", "physics", "neighbors", "observations")
INFO_KEYS = (
    "outcome",
    "distance_to_goal",
    "group_distance_to_goal",
    "swarm_segregated",
    "collisions_so_far",
    "robot_index",
)


def _make_config(
    config: SegregationConfig | None, overrides: dict[str, Any]
) -> SegregationConfig:
    if config is not None and not isinstance(config, SegregationConfig):
        raise TypeError(
            f"config must be a SegregationConfig or None: got {type(config).__name__}"
        )
    if config is None:
        return SegregationConfig.from_kwargs(**overrides)
    return config.replace(**overrides) if overrides else config


class SegregationEnv(ParallelEnv):
    """The segregated-navigation task as a PettingZoo ParallelEnv (see module card)."""

    metadata: dict[str, Any] = {  # noqa: RUF012 - PettingZoo's API: a class attribute
        "name": "segregation_v0",
        "render_modes": ["human", "rgb_array"],
        "render_fps": 10,
        "is_parallelizable": True,
    }

    def __init__(
        self,
        config: SegregationConfig | None = None,
        *,
        render_mode: str | None = None,
        **overrides: Any,
    ) -> None:
        self.config = _make_config(config, overrides)
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(
                f"render_mode must be None or one of {self.metadata['render_modes']}: "
                f"got {render_mode!r}"
            )
        self.render_mode = render_mode
        cfg = self.config
        n, q = cfg.n_robots, cfg.n_sectors
        self.possible_agents = [f"learner_{i}" for i in range(cfg.num_learners)]
        self.agents: list[str] = []
        # Learners still running; `agents` equals it unless finished_agents="stay".
        self._live: list[str] = []
        self._stay = cfg.finished_agents == "stay"
        self._frozen: dict[str, tuple[np.ndarray, bool, bool, dict[str, Any]]] = {}
        self._agent_index = {a: i for i, a in enumerate(self.possible_agents)}
        low = np.full(cfg.obs_size, -(n - 1), dtype=np.float32)
        high = np.full(cfg.obs_size, n - 1, dtype=np.float32)
        if cfg.observation == "paper+goal":
            low[2 * q : 2 * q + 2], high[2 * q : 2 * q + 2] = -1.0, 1.0
            low[-1], high[-1] = 0.0, np.inf
        obs_space = gymnasium.spaces.Box(low, high, dtype=np.float32)
        act_space = gymnasium.spaces.Discrete(q + 1)
        self.observation_spaces = dict.fromkeys(self.possible_agents, obs_space)
        self.action_spaces = dict.fromkeys(self.possible_agents, act_space)
        s_low = np.full((n, 4 + cfg.n_groups), -np.inf, dtype=np.float32)
        s_high = np.full((n, 4 + cfg.n_groups), np.inf, dtype=np.float32)
        s_low[:, 4:], s_high[:, 4:] = 0.0, 1.0
        self.state_space = gymnasium.spaces.Box(s_low, s_high, dtype=np.float32)
        alpha = sector_centres(q)
        self._directions = np.stack([np.cos(alpha), np.sin(alpha)], axis=1)
        self._policy = make_policy(cfg.scripted_policy, cfg.policy_config())
        self._np_random: np.random.Generator | None = None
        self._np_random_seed: int | None = None
        self._episode_over = True
        self._contact_codes: set[int] = set()
        self._dist_prev = np.zeros(0)
        self._dist_now = np.zeros(0)
        self._gdist = np.zeros(0)
        self._seg_sample: np.ndarray | None = None
        self._sensor: tuple[np.ndarray, np.ndarray, np.ndarray] = (
            np.zeros((0, 2 * self.config.n_sectors)),
            np.zeros(0, dtype=bool),
            np.zeros(0, dtype=np.int64),
        )
        self.collisions_so_far = 0
        self._world: World | None = None
        self._renderer: Any = None
        self.step_count = 0
        # Cumulative wall time per stage of step(), for benchmarks (segswarm bench).
        self.stage_seconds = dict.fromkeys(STAGES, 0.0)

    # -- PettingZoo API -------------------------------------------------------

    def observation_space(self, agent: str) -> gymnasium.spaces.Space:
        """The observation space of ``agent`` (the same for every learner)."""
        return self.observation_spaces[self._check_agent(agent)]

    def action_space(self, agent: str) -> gymnasium.spaces.Space:
        """The action space of ``agent``: Discrete(q + 1)."""
        return self.action_spaces[self._check_agent(agent)]

    @property
    def np_random(self) -> np.random.Generator:
        """The env's only source of randomness, seeded by ``reset(seed=...)``."""
        if self._np_random is None:
            self._np_random, self._np_random_seed = seeding.np_random()
        return self._np_random

    @property
    def np_random_seed(self) -> int:
        """The seed of ``np_random`` (0 when it was not seeded explicitly)."""
        self.np_random  # noqa: B018 - creates the generator on first use
        return self._np_random_seed or 0

    def reset(
        self, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, np.ndarray], dict[str, dict[str, Any]]]:
        """Start an episode: spawn (or take ``options``' scene), place learners.

        Args:
            seed: Seeds the env's generator (``None`` continues the current one).
            options: ``positions``, ``groups``, ``goals``, ``learner_robots``.

        Returns:
            Observations and infos of every learner.
        """
        cfg = self.config
        if seed is not None:
            if (
                isinstance(seed, bool)
                or not isinstance(seed, (int, np.integer))
                or seed < 0
            ):
                raise ValueError(
                    f"seed must be a non-negative int or None: got {seed!r}"
                )
            rng, used = seeding.np_random(int(seed))
        else:
            rng, used = self.np_random, (self._np_random_seed or 0)
        if options is not None and not isinstance(options, dict):
            raise TypeError(
                f"options must be a dict or None: got {type(options).__name__}"
            )
        # Everything is validated into locals first: a bad option leaves the env as it was.
        state = rng.bit_generator.state
        try:
            if options:
                scene, learners = scene_from_options(cfg, options, rng)
            else:
                scene, learners = spawn(cfg, rng), None
            if learners is None:
                learners = place_learners(cfg, scene.groups, rng)
        except (TypeError, ValueError):
            rng.bit_generator.state = state
            raise
        self._np_random, self._np_random_seed = rng, used
        self._start(scene, learners)
        obs = self._observe(self._live)
        infos = self._infos(
            self._live, np.zeros(len(self.possible_agents), dtype=np.int64)
        )
        if self._stay:
            for a in self._live:
                infos[a]["active"] = 1
        if self.render_mode == "human":
            self.render()
        return obs, infos

    def step(self, actions: dict[str, Any]) -> StepResult:
        """Advance one control step under the live learners' actions.

        Actions for agents that are not live are ignored. A live agent without an
        action, an unknown agent id, or an invalid action raises before anything
        moves, so the env stays usable. With ``finished_agents="stay"`` the dicts
        also hold every finished learner, frozen (see :class:`SegregationConfig`).
        """
        live, act = self._begin_step(actions)
        clock = self.stage_seconds
        t0 = time.perf_counter()
        if self._controlled.any():
            view = self._view()
            pref = self._policy.preferred(view)
            t1 = time.perf_counter()
            vel = np.array(self._policy.avoid(view, pref), dtype=np.float64)
        else:
            t1 = time.perf_counter()
            vel = np.zeros((self.config.n_robots, 2))
        t2 = time.perf_counter()
        out = self._finish_step(live, act, vel)
        clock["policy"] += t1 - t0
        clock["orca"] += t2 - t1
        return out

    def _begin_step(self, actions: Any) -> tuple[list[str], np.ndarray]:
        """Validate the actions of the live agents (nothing changes on error)."""
        if self._world is None:
            raise RuntimeError("call reset() before step()")
        if self._episode_over:
            raise RuntimeError("the episode is over: call reset() before step()")
        live = list(self._live)
        return live, self._parse_actions(actions, live)

    def _finish_step(
        self, live: list[str], act: np.ndarray, vel: np.ndarray
    ) -> StepResult:
        """Physics and everything after it, given the scripted robots' velocities."""
        cfg = self.config
        world = self._require_world()
        clock = self.stage_seconds
        t2 = time.perf_counter()
        vel[~self._controlled] = 0.0
        if live:
            rob = self._robots[[self._agent_index[a] for a in live]]
            vel[rob] = self._learner_velocity(rob, act)
        if not np.all(np.isfinite(vel)):
            raise FloatingPointError("non-finite velocity from the scripted policy")
        contacts = world.step(vel, cfg.dt, cfg.substeps)
        t3 = time.perf_counter()
        self.step_count += 1
        self._dist_prev = self._dist_now
        self._search()
        t4 = time.perf_counter()
        pairs = touching_pairs(contacts, self._neighbors, cfg.robot_radius)
        # Contact onsets: pairs touching now that did not touch at the last step.
        now = pair_codes(pairs, cfg.n_robots)
        self.collisions_so_far += len(now - self._contact_codes)
        self._contact_codes = now
        self._last_contacts = pairs
        outcome = self._outcomes(live, pairs)
        rewards: dict[str, float] = {}
        terms: dict[str, bool] = {}
        truncs: dict[str, bool] = {}
        dist_now = self._dist_now
        r, omega = cfg.reward_scale, cfg.max_steps
        for a in live:
            k = self._agent_index[a]
            code = Outcome(int(outcome[k]))
            if code == Outcome.SUCCESS:
                rew = r
            elif code.is_failure:
                rew = -r
            else:
                delta = dist_now[k] - self._dist_prev[k]
                rew = r / omega if delta < 0 else (-r / omega if delta > 0 else 0.0)
            rewards[a] = float(rew)
            terms[a] = code in TERMINAL
            truncs[a] = False
        if self.step_count >= cfg.max_steps:
            for a in live:
                if not terms[a]:
                    truncs[a] = True
                    outcome[self._agent_index[a]] = Outcome.TIMEOUT
            self._episode_over = True
        obs = self._observe(live)
        infos = self._infos(live, outcome)
        for a in live:
            if terms[a] or truncs[a]:
                self._controlled[self._robots[self._agent_index[a]]] = True
        self._live = [a for a in live if not (terms[a] or truncs[a])]
        if live and not self._live:
            self._episode_over = True
        if self._stay:
            obs, rewards, terms, truncs, infos = self._with_frozen(
                live, obs, rewards, terms, truncs, infos
            )
        else:
            self.agents = list(self._live)
        t5 = time.perf_counter()
        clock["physics"] += t3 - t2
        clock["neighbors"] += t4 - t3
        clock["observations"] += t5 - t4
        if self.render_mode == "human":
            self.render()
        return obs, rewards, terms, truncs, infos

    def _with_frozen(
        self,
        live: list[str],
        obs: dict[str, np.ndarray],
        rewards: dict[str, float],
        terms: dict[str, bool],
        truncs: dict[str, bool],
        infos: dict[str, dict[str, Any]],
    ) -> StepResult:
        """``finished_agents="stay"``: every learner in every dict, in agent order.

        A learner that finished at this step reports as usual (``active`` 1) and
        is frozen; one that finished earlier repeats its frozen observation, done
        flags and own info (outcome, distances, robot) with reward 0 and
        ``active`` 0; the swarm-wide info keys are this step's.
        """
        swarm: dict[str, int] = {}
        if len(live) < len(self.possible_agents):
            swarm = {
                "swarm_segregated": self._swarm_segregated(),
                "collisions_so_far": int(self.collisions_so_far),
            }
        for a in live:
            infos[a]["active"] = 1
            if terms[a] or truncs[a]:
                self._frozen[a] = (obs[a].copy(), terms[a], truncs[a], dict(infos[a]))
        out: StepResult = ({}, {}, {}, {}, {})
        for a in self.possible_agents:
            if a in obs:
                vals = (obs[a], rewards[a], terms[a], truncs[a], infos[a])
            else:
                o, te, tr, inf = self._frozen[a]
                vals = (o.copy(), 0.0, te, tr, {**inf, **swarm, "active": 0})
            for d, v in zip(out, vals, strict=True):
                d[a] = v  # type: ignore[index]
        self.agents = [] if self._episode_over else list(self.possible_agents)
        return out

    def state(self) -> np.ndarray:
        """(n, 4 + n_groups) float32: x, y, vx, vy, one-hot group, robot order."""
        if self._world is None:
            raise RuntimeError("call reset() before state()")
        cfg = self.config
        out = np.zeros((cfg.n_robots, 4 + cfg.n_groups), dtype=np.float32)
        out[:, 0:2] = self._world.positions
        out[:, 2:4] = self._world.velocities
        out[np.arange(cfg.n_robots), 4 + self._groups] = 1.0
        return out

    def render(self) -> np.ndarray | None:
        """Draw the arena (Figure 2 of the paper); ``rgb_array`` returns pixels."""
        if self.render_mode is None:
            gymnasium.logger.warn(
                "render() called without a render_mode; set render_mode='rgb_array' or 'human'"
            )
            return None
        if self._world is None:
            raise RuntimeError("call reset() before render()")
        from segswarm.render import Renderer

        if self._renderer is None:
            self._renderer = Renderer(
                self.config, self.render_mode, self.metadata["render_fps"]
            )
        return self._renderer.draw(self.snapshot())

    def close(self) -> None:
        """Close the render window, if any."""
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    # -- read-only views for policies, metrics and rendering --------------------

    @property
    def episode_over(self) -> bool:
        """True once every learner finished, or at ``max_steps``: call reset()."""
        return bool(self._world is None or self._episode_over)

    @property
    def live_agents(self) -> list[str]:
        """Learners still acting (``agents`` minus the frozen ones in "stay" mode)."""
        return list(self._live)

    @property
    def positions(self) -> np.ndarray:
        """(n, 2) robot positions (a copy)."""
        return self._require_world().positions.copy()

    @property
    def groups(self) -> np.ndarray:
        """(n,) group of each robot (a copy)."""
        return self._groups.copy()

    @property
    def goals(self) -> np.ndarray:
        """(n_groups, 2) goals (a copy)."""
        return self._goals.copy()

    @property
    def learner_robots(self) -> np.ndarray:
        """(k,) robot index of each learner, in agent order (a copy)."""
        return self._robots.copy()

    @property
    def neighbors(self) -> Neighbors:
        """This step's neighbour search (pairs within r2)."""
        self._require_world()
        return self._neighbors

    @property
    def last_contacts(self) -> np.ndarray:
        """(c, 2) robot pairs (i < j) in contact during the last step."""
        return self._last_contacts.copy()

    def snapshot(self) -> dict[str, Any]:
        """Everything a renderer or logger needs about the current step."""
        w = self._require_world()
        live = np.array(
            [self._robots[self._agent_index[a]] for a in self._live], dtype=np.intp
        )
        return {
            "positions": w.positions.copy(),
            "groups": self._groups.copy(),
            "goals": self._goals.copy(),
            "learners": live,
            "step": self.step_count,
        }

    # -- internals ------------------------------------------------------------

    def _require_world(self) -> World:
        if self._world is None:
            raise RuntimeError("call reset() first")
        return self._world

    def _check_agent(self, agent: Any) -> str:
        if agent not in self._agent_index:
            raise ValueError(
                f"unknown agent {agent!r}: agents are {self.possible_agents}"
            )
        return str(agent)

    def _start(self, scene: Scene, learners: np.ndarray) -> None:
        cfg = self.config
        self._world = World(scene.positions, cfg.robot_radius, cfg.collision_slop)
        self._groups = scene.groups.astype(np.int64).copy()
        self._goals = scene.goals.astype(np.float64).copy()
        self._robots = np.asarray(learners, dtype=np.intp).copy()
        self._controlled = np.ones(cfg.n_robots, dtype=bool)
        self._controlled[self._robots] = False
        self._policy.reset(cfg.n_robots)
        self._seg_sample = self._segregation_sample()
        self.agents = list(self.possible_agents)
        self._live = list(self.possible_agents)
        self._frozen = {}
        self.step_count = 0
        self.collisions_so_far = 0
        self._contact_codes = set()
        self._last_contacts = np.zeros((0, 2), dtype=np.intp)
        self._episode_over = False
        self._search()

    def _segregation_sample(self) -> np.ndarray | None:
        """Robots the segregation info uses: all, or a per-group subsample."""
        cfg = self.config
        if cfg.robots_per_group <= cfg.segregation_sample or cfg.num_learners == 0:
            return None
        rng = self.np_random
        picks = [
            np.sort(
                rng.choice(
                    np.flatnonzero(self._groups == g),
                    cfg.segregation_sample,
                    replace=False,
                )
            )
            for g in range(cfg.n_groups)
        ]
        return np.concatenate(picks)

    def _search(self) -> None:
        """This step's neighbour search, learner sensors and goal distances."""
        cfg = self.config
        pos = self._require_world().positions
        self._gdist = group_goal_distance(pos, self._groups, self._goals)
        to_goal = pos[self._robots] - self._goals[self._groups[self._robots]]
        self._dist_now = np.sqrt(to_goal[:, 0] ** 2 + to_goal[:, 1] ** 2)
        self._neighbors = find_neighbors(
            self._require_world().positions, cfg.r2, cfg.max_neighbors
        )
        self._sensor = learner_sensor(
            self._robots,
            self._groups,
            self._neighbors,
            cfg.r1,
            cfg.n_sectors,
            global_sensing=cfg.sensing == "global",
        )

    def _view(self) -> SwarmView:
        cfg = self.config
        w = self._require_world()
        return SwarmView(
            positions=w.positions,
            velocities=w.velocities,
            groups=self._groups,
            goals=self._goals,
            neighbors=self._neighbors,
            controlled=self._controlled,
            speed=cfg.speed,
            robot_radius=cfg.robot_radius,
            r1=cfg.r1,
            r2=cfg.r2,
            dt=cfg.dt,
            rng=self.np_random,
        )

    def _parse_actions(self, actions: Any, live: list[str]) -> np.ndarray:
        if not isinstance(actions, dict):
            raise TypeError(
                f"actions must be a dict agent -> int: got {type(actions).__name__}"
            )
        for a in actions:
            if a not in self._agent_index:
                raise ValueError(
                    f"unknown agent {a!r} in actions: agents are {self.possible_agents}"
                )
        n_act = self.config.n_sectors + 1
        out = np.zeros(len(live), dtype=np.intp)
        for idx, a in enumerate(live):
            if a not in actions:
                raise ValueError(f"missing action for live agent {a!r} (live: {live})")
            out[idx] = _parse_action(a, actions[a], n_act)
        return out

    def _learner_velocity(self, robots: np.ndarray, act: np.ndarray) -> np.ndarray:
        cfg = self.config
        # Rows of `_directions` 0..q-1 are sector centres; the goal action's row
        # is each learner's own unit vector to its goal.
        vel = self._directions[np.minimum(act, cfg.n_sectors - 1)]
        is_goal = act == cfg.n_sectors
        if is_goal.any():
            r = robots[is_goal]
            to_goal = self._goals[self._groups[r]] - self._require_world().positions[r]
            dist = np.sqrt(to_goal[:, 0] ** 2 + to_goal[:, 1] ** 2)
            vel[is_goal] = to_goal / np.maximum(dist, 1e-12)[:, None]
        return cfg.speed * vel

    def _outcomes(self, live: list[str], pairs: np.ndarray) -> np.ndarray:
        cfg = self.config
        outcome = np.zeros(len(self.possible_agents), dtype=np.int64)
        if not live:
            return outcome
        idx = np.array([self._agent_index[a] for a in live], dtype=np.intp)
        rob = self._robots[idx]
        touched = in_contact(pairs, cfg.n_robots)
        _, mate, other_sectors = self._sensor
        outcome[idx] = judge(
            in_contact=touched[rob],
            has_mate=mate[idx],
            other_sectors=other_sectors[idx],
            group_arrived=self._gdist[self._groups[rob]] < cfg.r2,
            n_sectors=cfg.n_sectors,
        )
        return outcome

    def _observe(self, agents: list[str]) -> dict[str, np.ndarray]:
        cfg = self.config
        if not agents:
            return {}
        w = self._require_world()
        idx = np.array([self._agent_index[a] for a in agents], dtype=np.intp)
        rob = self._robots[idx]
        counts = self._sensor[0][idx]
        if cfg.observation == "paper+goal":
            to_goal = self._goals[self._groups[rob]] - w.positions[rob]
            dist = np.linalg.norm(to_goal, axis=1)
            unit = to_goal / np.maximum(dist, 1e-12)[:, None]
            counts = np.concatenate([counts, unit, dist[:, None]], axis=1)
        obs = counts.astype(np.float32)
        return {a: obs[i] for i, a in enumerate(agents)}

    def _infos(
        self, agents: list[str], outcome: np.ndarray
    ) -> dict[str, dict[str, Any]]:
        if not agents:
            return {}
        seg = self._swarm_segregated()
        gdist = self._gdist
        out = {}
        for a in agents:
            k = self._agent_index[a]
            r = int(self._robots[k])
            out[a] = {
                "outcome": int(outcome[k]),
                "distance_to_goal": float(self._dist_now[k]),
                "group_distance_to_goal": float(gdist[self._groups[r]]),
                "swarm_segregated": seg,
                "collisions_so_far": int(self.collisions_so_far),
                "robot_index": r,
            }
        return out

    def _swarm_segregated(self) -> int:
        w = self._require_world()
        s = self._seg_sample
        return int(
            is_segregated(w.positions[s], self._groups[s], self.config.n_groups)
            if s is not None
            else is_segregated(w.positions, self._groups, self.config.n_groups)
        )

    def __getstate__(self) -> dict[str, Any]:
        """Pickle everything but the render window."""
        state = self.__dict__.copy()
        state["_renderer"] = None
        return state


def _parse_action(agent: str, value: Any, n_act: int) -> int:
    arr = np.asarray(value)
    if arr.dtype == object or arr.dtype.kind in "USV":
        raise TypeError(
            f"action for {agent!r} must be an int in [0, {n_act}): "
            f"got {type(value).__name__} {value!r}"
        )
    if arr.size != 1:
        raise ValueError(
            f"action for {agent!r} must be one int in [0, {n_act}): got {value!r}"
        )
    if arr.dtype == bool:
        raise TypeError(
            f"action for {agent!r} must be an int in [0, {n_act}), not a bool"
        )
    item = arr.reshape(()).item()
    if isinstance(item, float):
        if not math.isfinite(item) or item != int(item):
            raise ValueError(
                f"action for {agent!r} must be an int in [0, {n_act}): got {value!r}"
            )
        item = int(item)
    if not isinstance(item, int):
        raise TypeError(
            f"action for {agent!r} must be an int in [0, {n_act}): got {type(value).__name__}"
        )
    if not 0 <= item < n_act:
        raise ValueError(f"action for {agent!r} must be in [0, {n_act}): got {item}")
    return item


def parallel_env(
    config: SegregationConfig | None = None,
    *,
    render_mode: str | None = None,
    **fields: Any,
) -> SegregationEnv:
    """The native ParallelEnv (``**fields``: any :class:`SegregationConfig` field)."""
    return SegregationEnv(config, render_mode=render_mode, **fields)


def env(
    config: SegregationConfig | None = None,
    *,
    render_mode: str | None = None,
    **fields: Any,
) -> Any:
    """The AEC form, ``parallel_to_aec(parallel_env(...))``.

    ``finished_agents="stay"`` is parallel-only: PettingZoo's AEC conversion
    expects done agents to leave ``agents``.
    """
    par = parallel_env(config, render_mode=render_mode, **fields)
    if par.config.finished_agents == "stay":
        raise ValueError(
            "finished_agents='stay' is for the parallel API only (PettingZoo's AEC "
            "conversion needs done agents to leave env.agents): use "
            "segswarm.parallel_env(...), or finished_agents='leave'"
        )
    return parallel_to_aec(par)


__all__ = ["INFO_KEYS", "OUTCOMES", "SegregationEnv", "env", "parallel_env"]
