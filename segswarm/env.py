# ruff: noqa: E501 — the env card's tables are wider than code lines.
"""Segregation: navigate to your group's goal across a shared arena, without mixing.

| | |
| --- | --- |
| Import | `import segswarm; env = segswarm.parallel_env()` |
| Registered id | `segswarm/Segregation-v1` (PettingZoo parallel registry and Gymnasium; the default config), `segswarm/Segregation-v2` (the `unassisted` task at 10r×3g: a claim task); one per task: `segswarm/Segregation-<Task>-v1` |
| Actions | Discrete |
| Parallel API | Yes (native ParallelEnv; AEC via `segswarm.env()` = `parallel_to_aec`) |
| Agents | `agents = ['learner_0', ..., 'learner_{k-1}']`, k = `n_learners` (default 1) |
| Action shape | `()` |
| Action values | `Discrete(q + 1)`: 0..q-1 sector directions, q = straight to the goal (`action_set`: `Discrete(q)` without it, or q = stay) |
| Observation shape | `(2q,)` (`"paper"`), `(2q + 3,)` (`"paper+goal"`), q more with `"+obstacles"`; q = `n_sectors` = 8 |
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
the unit vector to the goal and the distance to it. `"paper+obstacles"` and
`"paper+goal+obstacles"` append q more values in [0, 1]: per sector, the distance
to the nearest obstacle within `r2` (along 4 rays in the sector), divided by `r2`
(1 where there is none; always 1 on the empty map).

### Actions

Action `a < q` sets the learner's velocity to `w·(cos α_a, sin α_a)` with
α_a = π/q + a·2π/q − π (the centre of sector a, paper eq. 3); action `q` moves
straight to the goal at speed w. Velocities are commanded; pymunk resolves contacts.
The paper lists q + 1 actions but its eq. 3 gives only q directions: the goal
action is segswarm's reading of the extra one. `action_set="sectors"` keeps
eq. 3 alone (`Discrete(q)`), `"sectors+stay"` makes action `q` stand still.

### How the swarm treats the learner

By default the scripted robots take all of the ORCA avoidance towards a
learner (`learner_avoidance="full"`; `"reciprocal"`: half, `"none"`: they
leave it out of ORCA), count it in their group-mates' neighbour terms but not
in the group's shared quantities (`learner_in_group="local"`; `"full"`,
`"none"`), and other groups count it as a robot of its group
(`learner_in_others="member"`; `"none"`). The named tasks of
`segswarm.tasks` fix these switches, the action set and the teammates
(`teammates`: a scripted policy drawn per episode); see the docs' task suite.

### Rewards

`+r` on success; `−r` on collision, obstacle or lost (captured included); otherwise `+r/ω`
if the learner's distance to its goal decreased this step, `−r/ω` if it increased
and 0 if unchanged (r = `reward_scale`, ω = `max_steps`).

### Termination and truncation

A learner terminates on *success* (its group's mean distance to the goal, the
learner included, is < r2), *collision* (its disc touched another robot: a pymunk
contact in any substep or centre distance < 2·radius), or *lost* (no robot of its
group within r2; *captured* when, at that step, other-group robots lie within r2 in
at least half of its q angular sectors), or *obstacle* (on a map with obstacles:
its disc touched a static obstacle, a pymunk contact in any substep). Priority:
collision > obstacle > lost > success.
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
0 running, 1 success, 2 collision, 3 lost, 4 captured, 5 timeout, 6 obstacle
(never on the empty map).

Infos (the same numeric keys at reset and every step): `outcome`,
`distance_to_goal`, `group_distance_to_goal`, `swarm_segregated` (0/1),
`collisions_so_far` (contact onsets among all robots this episode),
`robot_index`.

### Arguments

`segswarm.parallel_env(config=None, *, render_mode=None, **fields)`: any field of
:class:`segswarm.SegregationConfig` (`n_groups=2`, `robots_per_group=5`,
`n_learners=1`, `r1=0.5`, `r2=1.5`, `n_sectors=8`, `speed=1.0`, `dt=0.1`,
`substeps=2`, `layout="circle"`, `max_steps=1000`, `reward_scale=1.0`,
`sensing="local"`, `observation="paper"`, `scripted_policy="fl-orca"`,
`map="empty"`, `goal_direction="route"` (on a map, action q and the goal in the
observation follow the route around its obstacles), `group_speeds=None`,
`group_radii=None` (heterogeneous robots: one speed / disc radius per group),
...).
`reset(seed=None, options=None)` options: `positions` (n×2), `groups` (n),
`goals` (n_groups×2), `learner_robots` (k robot indices, in agent order).
`task="NAME"` starts from a task's config (the fields then override it) and
`split="test"` gives its scoring world; `segswarm.make_task(NAME)` is the same.
A bad field, seed, option or action raises `TypeError`/`ValueError` naming it and
its valid range, before anything changes (the env goes on as if not called).

### Version History

* v2 (segswarm 0.2.0): the same dynamics, observation and reward as v1; the
  id's default world is the `unassisted` task at 10r×3g instead of the default
  config, because that default is solved by simple rules and the benchmark's
  default world should be a claim task. v1 stays registered and unchanged;
  Gymnasium, by its versioning convention, warns (a `DeprecationWarning`)
  that v1 "is out of date" when it is made by name, and the unversioned
  `segswarm/Segregation` resolves to v2.
* v1 (segswarm 0.2.0): contacts win over commands. A robot's velocity is set
  once per control step and a speculative contact pass before each substep
  removes the closing speed that would make two robots overlap, so robots no
  longer sink into or pass through each other (v0 left overlaps of up to a
  radius, and pass-through at the fastest speed the config accepts). Contacts
  are counted only for pairs that touch. A `spawn_radius` that makes groups
  overlap is refused. Trajectories differ from v0. New fields, whose defaults
  keep v1's behaviour: `learner_avoidance`, `learner_in_group`,
  `learner_in_others`, `action_set`, `teammates`; named tasks with their own ids.
* v0 (segswarm 0.1.0): initial release.
"""

from __future__ import annotations

import time
from collections.abc import Mapping
from typing import Any, NamedTuple

import gymnasium
import numpy as np
from gymnasium.utils import seeding
from pettingzoo import ParallelEnv

from segswarm._env_views import EnvViews
from segswarm._validate import check_seed, check_type, shown
from segswarm.actions import parse_actions
from segswarm.config import SegregationConfig
from segswarm.episode import Episode
from segswarm.options import initial_scene
from segswarm.policies import make_policy
from segswarm.sim.outcomes import OUTCOMES, Outcome
from segswarm.sim.spawn import Scene
from segswarm.step_records import INFO_KEYS, STAGES, Transition
from segswarm.tasks import task_config

# Bare names kept for code that imported them from here; use Outcome.
RUNNING, SUCCESS, COLLISION, LOST, CAPTURED, TIMEOUT = tuple(Outcome)[:6]


class PendingReset(NamedTuple):
    """A reset checked and drawn, not begun: :meth:`SegregationEnv.prepare_reset`.

    Attributes:
        rng: The generator the episode runs on (the env's own when unseeded).
        seed: The seed ``np_random_seed`` reports once it begins.
        scene: The starting scene (positions, groups, goals).
        learners: (k,) the robot each learner drives, in agent order.
        undo: The env's generator state before the draw, when the scene was
            drawn from it (no seed); None when a seed made a new generator.
    """

    rng: np.random.Generator
    seed: int
    scene: Scene
    learners: np.ndarray
    undo: Mapping[str, Any] | None


# What step() returns: observations, rewards, terminations, truncations, infos.
StepResult = tuple[
    dict[str, np.ndarray],
    dict[str, float],
    dict[str, bool],
    dict[str, bool],
    dict[str, dict[str, Any]],
]


class SegregationEnv(EnvViews, ParallelEnv):
    """The segregated-navigation task as a PettingZoo ParallelEnv (see module card).

    The episode itself (world, sensing, outcomes, rewards) is an
    :class:`segswarm.episode.Episode`, read-only as :attr:`episode`; this class
    adds agent names, spaces, dicts, the finished-agent modes and rendering.
    """

    metadata: dict[str, Any] = {  # noqa: RUF012 - PettingZoo's API: a class attribute
        "name": "segregation_v1",
        "render_modes": ["human", "rgb_array"],
        "render_fps": 10,
        "is_parallelizable": True,
    }

    def __init__(
        self,
        config: SegregationConfig | None = None,
        *,
        render_mode: str | None = None,
        task: str | None = None,
        split: str = "train",
        **overrides: Any,
    ) -> None:
        if task is not None:
            if config is not None:
                raise TypeError("pass a config or a task, not both")
            config = task_config(task, split)
        elif split != "train":
            raise ValueError(f"split={split!r} needs a task: pass task=NAME too")
        self.config = SegregationConfig.resolve(config, overrides)
        modes = self.metadata["render_modes"]
        if render_mode is not None:
            # A str first: `in` on an array would compare element-wise.
            check_type("render_mode", render_mode, (str,), f"None or one of {modes}")
            if render_mode not in modes:
                raise ValueError(
                    f"render_mode must be None or one of {modes}: "
                    f"got {shown(render_mode)}"
                )
            render_mode = str(render_mode)
        self.render_mode = render_mode
        cfg = self.config
        n, q = cfg.n_robots, cfg.n_sectors
        self.possible_agents = [f"learner_{i}" for i in range(cfg.num_learners)]
        self.agents: list[str] = []
        self._stay = cfg.finished_agents == "stay"
        self._frozen: dict[str, tuple[np.ndarray, bool, bool, dict[str, Any]]] = {}
        self._agent_index = {a: i for i, a in enumerate(self.possible_agents)}
        low = np.full(cfg.obs_size, -(n - 1), dtype=np.float32)
        high = np.full(cfg.obs_size, n - 1, dtype=np.float32)
        if "+goal" in cfg.observation:
            low[2 * q : 2 * q + 2], high[2 * q : 2 * q + 2] = -1.0, 1.0
            low[2 * q + 2], high[2 * q + 2] = 0.0, np.inf
        if cfg.observation.endswith("+obstacles"):
            low[-q:], high[-q:] = 0.0, 1.0
        obs_space = gymnasium.spaces.Box(low, high, dtype=np.float32)
        act_space = gymnasium.spaces.Discrete(cfg.n_actions)
        self.observation_spaces = dict.fromkeys(self.possible_agents, obs_space)
        self.action_spaces = dict.fromkeys(self.possible_agents, act_space)
        s_low = np.full((n, 4 + cfg.n_groups), -np.inf, dtype=np.float32)
        s_high = np.full((n, 4 + cfg.n_groups), np.inf, dtype=np.float32)
        s_low[:, 4:], s_high[:, 4:] = 0.0, 1.0
        self.state_space = gymnasium.spaces.Box(s_low, s_high, dtype=np.float32)
        # One policy, or the teammates an episode's scripted policy is drawn from.
        self._teammates = (
            [make_policy(name) for name in cfg.teammates]
            if cfg.teammates
            else [make_policy(cfg.scripted_policy, cfg.policy_config())]
        )
        self._episode = Episode(cfg, self._teammates[0])
        self._np_random: np.random.Generator | None = None
        self._np_random_seed: int | None = None
        self._renderer: Any = None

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
        return self.begin_reset(self.prepare_reset(seed, options))

    def prepare_reset(
        self, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> PendingReset:
        """Check ``seed`` and ``options`` and draw the scene: reset's first half.

        For callers that reset several envs as one (the vector env): prepare
        each, then :meth:`begin_reset` each, or :meth:`cancel_reset` the
        prepared ones if a later prepare raised, and no env changed. A bad seed
        or option raises (TypeError or ValueError) with the env unchanged.
        Without a seed the scene is drawn from ``np_random`` itself, as in
        :meth:`reset`; cancelling puts that draw back. Each pending reset is
        begun or cancelled once, by the env that prepared it.
        """
        seed = check_seed(seed)
        undo = None
        if seed is not None:
            rng, used = seeding.np_random(seed)
        elif self._np_random is None:
            rng, used = seeding.np_random()
        else:
            rng, used = self._np_random, self._np_random_seed or 0
            undo = rng.bit_generator.state
        scene, learners = initial_scene(self.config, rng, options)
        return PendingReset(rng, used, scene, learners, undo)

    def cancel_reset(self, pending: PendingReset) -> None:
        """Undo a :meth:`prepare_reset` that will not begin: the env is as before."""
        if pending.undo is not None:
            pending.rng.bit_generator.state = pending.undo

    def begin_reset(
        self, pending: PendingReset
    ) -> tuple[dict[str, np.ndarray], dict[str, dict[str, Any]]]:
        """Begin the episode :meth:`prepare_reset` drew: reset's second half."""
        self._np_random, self._np_random_seed = pending.rng, pending.seed
        if len(self._teammates) > 1:
            # The episode's teammates, drawn after the scene (same seed, same pick).
            pick = int(pending.rng.integers(len(self._teammates)))
            self._episode.policy = self._teammates[pick]
        self._episode.start(pending.scene, pending.learners, pending.rng)
        self._frozen = {}
        self.agents = list(self.possible_agents)
        every = np.arange(len(self.possible_agents))
        ep = self._episode
        obs = self._per_agent(self.possible_agents, ep.observe(every))
        infos = self._per_agent(
            self.possible_agents, ep.learner_infos(every, np.zeros_like(every))
        )
        if self._stay:
            for a in self.possible_agents:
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
        ep = self._episode
        if not ep.started:
            raise RuntimeError("call reset() before step()")
        if ep.over:
            raise RuntimeError("the episode is over: call reset() before step()")
        live = self.live_agents
        act = parse_actions(actions, live, self.possible_agents, self.config.n_actions)
        learners = np.array([self._agent_index[a] for a in live], dtype=np.intp)
        out = self._dicts(live, ep.step(ep.scripted_velocities(), learners, act))
        if self._stay:
            t0 = time.perf_counter()
            out = self._with_frozen(live, out)
            self.stage_seconds["observations"] += time.perf_counter() - t0
        else:
            self.agents = self.live_agents
        if self.render_mode == "human":
            self.render()
        return out

    def _dicts(self, live: list[str], t: Transition) -> StepResult:
        """A step's arrays as PettingZoo's per-agent dicts (Python numbers)."""
        v = t.verdict
        return (
            self._per_agent(live, t.observations),
            self._per_agent(live, [float(r) for r in v.rewards]),
            self._per_agent(live, [bool(x) for x in v.terminated]),
            self._per_agent(live, [bool(x) for x in v.truncated]),
            self._per_agent(live, t.infos),
        )

    @staticmethod
    def _per_agent(agents: list[str], rows: Any) -> dict[str, Any]:
        return {a: rows[i] for i, a in enumerate(agents)}

    def _with_frozen(self, live: list[str], step: StepResult) -> StepResult:
        """``finished_agents="stay"``: every learner in every dict, in agent order.

        A learner that finished at this step reports as usual (``active`` 1) and
        is frozen; one that finished earlier repeats its frozen observation, done
        flags and own info (outcome, distances, robot) with reward 0 and
        ``active`` 0; the swarm-wide info keys are this step's.
        """
        obs, rewards, terms, truncs, infos = step
        swarm: dict[str, int] = {}
        if len(live) < len(self.possible_agents):
            swarm = {
                "swarm_segregated": self._episode.swarm_segregated(),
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
        self.agents = [] if self._episode.over else list(self.possible_agents)
        return out

    def state(self) -> np.ndarray:
        """(n, 4 + n_groups) float32: x, y, vx, vy, one-hot group, robot order."""
        if not self._episode.started:
            raise RuntimeError("call reset() before state()")
        return self._episode.state()

    def render(self) -> np.ndarray | None:
        """Draw the arena (Figure 2 of the paper); ``rgb_array`` returns pixels."""
        if self.render_mode is None:
            gymnasium.logger.warn(
                "render() called without a render_mode; set render_mode='rgb_array' or 'human'"
            )
            return None
        if not self._episode.started:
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

    # -- internals ------------------------------------------------------------

    def _check_agent(self, agent: Any) -> str:
        if agent not in self._agent_index:
            raise ValueError(
                f"unknown agent {agent!r}: agents are {self.possible_agents}"
            )
        return str(agent)

    def __getstate__(self) -> dict[str, Any]:
        """Pickle everything but the render window."""
        state = self.__dict__.copy()
        state["_renderer"] = None
        return state


def parallel_env(
    config: SegregationConfig | None = None,
    *,
    render_mode: str | None = None,
    **fields: Any,
) -> SegregationEnv:
    """The native ParallelEnv.

    ``**fields``: any :class:`SegregationConfig` field, and ``task=NAME`` (a
    task of :mod:`segswarm.tasks`, whose config the fields then override) with
    its ``split`` (``"train"`` or ``"test"``).
    """
    return SegregationEnv(config, render_mode=render_mode, **fields)


def make_task(
    name: str, *, split: str = "train", render_mode: str | None = None, **fields: Any
) -> SegregationEnv:
    """The ParallelEnv of task ``name`` (:mod:`segswarm.tasks`), ``fields`` on top."""
    return SegregationEnv(render_mode=render_mode, task=name, split=split, **fields)


__all__ = [
    "INFO_KEYS",
    "OUTCOMES",
    "STAGES",
    "PendingReset",
    "SegregationEnv",
    "make_task",
    "parallel_env",
]
