"""Batched worlds: B independent envs stepped together.

:class:`SegregationVectorEnv` is a Gymnasium ``VectorEnv`` of B worlds, each a
:class:`segswarm.env.SegregationEnv` with one learner or, with
``finished_agents="stay"``, a team of k learners. Its hot paths treat all
B·n robots as one array: one scripted-policy call (FL-ORCA's preferred
velocities) and one ORCA kernel call cover every world, on the worlds' stacked
neighbour searches (:func:`segswarm.sim.neighbors.stack_neighbors`) with groups
renumbered, so that worlds never see each other. Each world then runs the rest
of the step through its own :class:`segswarm.episode.Episode` stages (physics,
sensing, outcomes, rewards; one pymunk space each), the same stages a lone env
runs, so every world is bit-for-bit the trajectory a lone env with the same
seed would follow (a test checks it). ``envs[b]`` resets world b and gives its
read-only properties.

Seeding: ``reset(seed=s)`` seeds world b with ``s + b`` (or takes a list of
seeds). Auto-reset is Gymnasium's SAME_STEP mode: a world whose episode ended is
reset inside the same ``step``; its last observation and info are in
``infos["final_obs"]`` / ``infos["final_info"]`` (masked by ``"_final_obs"``).

Teams (``n_learners`` = k > 1, which needs ``finished_agents="stay"``): every
array gains a learner axis after the world axis, in agent order - observations
(B, k, d), actions (B, k), rewards, terminated, truncated and every info (B, k)
- with the lone env's "stay" semantics: a learner that finished is frozen (its
last observation, reward 0, its done flags held, its actions ignored) and
``infos["active"]`` (B, k) says who acted at this step. A world resets when its
episode is over, i.e. when every learner's ``terminated | truncated`` is set.
In "stay" mode (any k) ``state()`` gives every world's (B, n, 4 + n_groups)
state and ``infos["final_state"]`` an ended world's last one.

>>> import segswarm
>>> from segswarm.vector import SegregationVectorEnv
>>> venv = SegregationVectorEnv(4, n_groups=2, robots_per_group=5)
>>> obs, infos = venv.reset(seed=0)
>>> obs.shape
(4, 16)
>>> obs, rew, term, trunc, infos = venv.step([8, 8, 8, 8])
>>> rew.shape, infos["outcome"].shape
((4,), (4,))
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import gymnasium
import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from segswarm._validate import check_int, check_seed, shown
from segswarm.actions import parse_action
from segswarm.config import SegregationConfig
from segswarm.env import SegregationEnv
from segswarm.episode import Episode, scripted_step
from segswarm.policies import make_policy
from segswarm.policies.base import SwarmView
from segswarm.sim.neighbors import stack_neighbors
from segswarm.step_records import STAGES, Transition

AGENT = "learner_0"


class _SplitRNG:
    """Draws per-robot random arrays from each world's own generator.

    A batched policy call asks for ``size=(B*n, ...)``; each world's generator
    gives its n rows, exactly as it would in a lone env. Scalar draws cannot be
    split and raise, so a policy must draw randomness per robot.
    """

    def __init__(self, rngs: Sequence[np.random.Generator], n: int) -> None:
        self.rngs = rngs
        self.n = n

    def __getattr__(self, name: str) -> Any:
        def draw(*args: Any, size: Any = None, **kwargs: Any) -> np.ndarray:
            shape = (size,) if isinstance(size, (int, np.integer)) else size
            if shape is None or shape[0] != self.n * len(self.rngs):
                raise ValueError(
                    "batched scripted policies must draw randomness per robot "
                    f"(size=(n_robots, ...)); got size={size!r}"
                )
            part = (self.n, *shape[1:])
            return np.concatenate(
                [getattr(r, name)(*args, size=part, **kwargs) for r in self.rngs]
            )

        return draw


class _TeamArrays:
    """Each team world's learners as arrays, frozen ones held ("stay" mode).

    What a lone env in "stay" mode reports per agent, as (k,) rows: the last
    observation and done flags of every learner, its own info keys, and who
    acted at the last step.
    """

    def __init__(self, worlds: int, k: int, obs_size: int) -> None:
        self.obs = np.zeros((worlds, k, obs_size), np.float32)
        self.term = np.zeros((worlds, k), dtype=bool)
        self.trunc = np.zeros((worlds, k), dtype=bool)
        # A learner's own info keys, held while it is frozen (the other keys are
        # swarm-wide: this step's for everyone).
        self.own: dict[str, np.ndarray] = {
            "outcome": np.zeros((worlds, k), np.int64),
            "distance_to_goal": np.zeros((worlds, k)),
            "group_distance_to_goal": np.zeros((worlds, k)),
            "robot_index": np.zeros((worlds, k), np.int64),
        }

    def start(
        self, b: int, obs: dict[str, np.ndarray], infos: dict[str, dict[str, Any]]
    ) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        """World b's first observation (k, d) and infos, from a lone env's reset."""
        agents = list(obs)
        self.obs[b] = np.stack([obs[a] for a in agents])
        self.term[b] = self.trunc[b] = False
        for key, arr in self.own.items():
            arr[b] = [infos[a][key] for a in agents]
        rows = {
            key: np.array([infos[a][key] for a in agents]) for key in infos[agents[0]]
        }
        return self.obs[b].copy(), rows

    def record(
        self, b: int, t: Transition
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, np.ndarray]]:
        """World b's step: observations, rewards, done flags, infos, all (k, ...)."""
        v, live = t.verdict, t.verdict.learners
        self.obs[b, live] = t.observations
        self.term[b, live] = v.terminated
        self.trunc[b, live] = v.truncated
        for key, arr in self.own.items():
            arr[b, live] = [info[key] for info in t.infos]
        k = self.obs.shape[1]
        rew = np.zeros(k)
        rew[live] = v.rewards
        active = np.zeros(k, np.int64)
        active[live] = 1
        swarm = t.infos[0]  # the swarm-wide keys are this step's for everyone
        info = {key: arr[b].copy() for key, arr in self.own.items()}
        for key in ("swarm_segregated", "collisions_so_far"):
            info[key] = np.full(k, swarm[key], dtype=np.int64)
        info["active"] = active
        return self.obs[b].copy(), rew, self.term[b].copy(), self.trunc[b].copy(), info


class SegregationVectorEnv(VectorEnv):
    """B segregation worlds with batched scripted-policy steps.

    Args:
        num_envs: Number of worlds B.
        config: A :class:`SegregationConfig` (``n_learners`` >= 1; above 1 it
            needs ``finished_agents="stay"``: a fixed agent count per world).
        **overrides: Config fields.
    """

    metadata = {  # noqa: RUF012 - Gymnasium's API: a class attribute
        "autoreset_mode": AutoresetMode.SAME_STEP,
        "render_modes": [],
    }

    def __init__(
        self, num_envs: int, config: SegregationConfig | None = None, **overrides: Any
    ) -> None:
        num_envs = check_int("num_envs", num_envs, 1)
        self.envs = [SegregationEnv(config, **overrides) for _ in range(num_envs)]
        self.config = cfg = self.envs[0].config
        k = cfg.num_learners
        if k < 1 or (k > 1 and cfg.finished_agents != "stay"):
            raise ValueError(
                "the vector env needs n_learners >= 1, and finished_agents='stay' "
                f"for n_learners > 1 (a fixed agent count): got n_learners={k}, "
                f"finished_agents={cfg.finished_agents!r}"
            )
        self.num_envs = num_envs
        self.num_learners = k
        self.single_observation_space = self.envs[0].observation_space(AGENT)
        self.single_action_space = self.envs[0].action_space(AGENT)
        if k > 1:
            box = self.single_observation_space
            assert isinstance(box, gymnasium.spaces.Box)
            self.single_observation_space = gymnasium.spaces.Box(
                np.tile(box.low, (k, 1)), np.tile(box.high, (k, 1)), dtype=box.dtype
            )
            self.single_action_space = gymnasium.spaces.MultiDiscrete(
                np.full(k, cfg.n_actions)
            )
        self.observation_space = batch_space(self.single_observation_space, num_envs)
        self.action_space = batch_space(self.single_action_space, num_envs)
        self._policy = make_policy(cfg.scripted_policy, cfg.policy_config())
        self._n = cfg.n_robots
        self._policy.reset(self._n * num_envs)
        # A lone env in "stay" mode marks its acting learner's infos active.
        self._stay = cfg.finished_agents == "stay"
        self._extra_info = {"active": 1} if self._stay else {}
        # A lone env calls its scripted policy only while it drives a robot:
        # when every robot may be a learner, each world steps its own.
        # With ``teammates`` each world draws its scripted policy per episode,
        # and on a map each world's robots follow that map's routes around its
        # obstacles: each world steps its own policy then too.
        self._batched_policy = k < self._n and not cfg.teammates and cfg.map == "empty"
        if k > 1:
            self._team = _TeamArrays(num_envs, k, cfg.obs_size)
        # Wall time of the batched stages; the per-world ones are in envs[b].
        self.stage_seconds = dict.fromkeys(STAGES, 0.0)

    def reset(
        self,
        *,
        seed: int | Sequence[int | None] | None = None,
        options: dict[str, Any] | None = None,
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Reset every world (world b gets ``seed + b``, or ``seed[b]``).

        A bad seed or option raises before any world is reset.
        """
        seeds = self._seeds(seed)
        pending = []
        try:
            for env, s in zip(self.envs, seeds, strict=True):
                pending.append(env.prepare_reset(s, options))
        except (TypeError, ValueError):
            for env, p in zip(self.envs, pending, strict=False):
                env.cancel_reset(p)
            raise
        obs: list[np.ndarray] = []
        infos: dict[str, Any] = {}
        for b, (env, p) in enumerate(zip(self.envs, pending, strict=True)):
            o, info = env.begin_reset(p)
            if self.num_learners > 1:
                o_b, info_b = self._team.start(b, o, info)
                obs.append(o_b)
                infos = self._add_info(infos, info_b, b)
            else:
                obs.append(o[AGENT])
                infos = self._add_info(infos, info[AGENT], b)
        self._policy.reset(self._n * self.num_envs)
        return np.stack(obs), infos

    def _seeds(self, seed: Any) -> list[int | None]:
        """One seed per world, each checked as a lone env's ``reset`` seed."""
        b_ = self.num_envs
        valid = f"a non-negative int, None, or a sequence of {b_} of them"
        if seed is None:
            return [None] * b_
        if isinstance(seed, (int, np.integer, bool, np.bool_)):
            first = check_seed(seed)
            assert first is not None
            return [first + b for b in range(b_)]
        if isinstance(seed, np.ndarray) and seed.ndim == 1:
            seed = seed.tolist()
        if not isinstance(seed, (list, tuple, range)):
            raise ValueError(
                f"seed must be {valid}: got {type(seed).__name__} {shown(seed)}"
            )
        if len(seed) != b_:
            raise ValueError(f"seed must be {valid}: got {len(seed)} seeds")
        return [check_seed(s, name=f"seed[{b}]") for b, s in enumerate(seed)]

    def step(
        self, actions: Any
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        """Step every world; worlds whose episode ended are reset (SAME_STEP)."""
        episodes = [env.episode for env in self.envs]
        if not all(ep.started for ep in episodes):
            raise RuntimeError("call reset() before step()")
        acts = self._action_array(actions)
        if self.num_learners > 1:
            return self._step_teams(acts, episodes)
        parsed = self._actions(acts)
        # Every world's learner acts (a world whose episode ended was reset).
        learner = np.zeros(1, dtype=np.intp)
        vel = self._scripted(episodes)
        n = self._n
        obs = np.empty((self.num_envs, self.config.obs_size), np.float32)
        rew = np.zeros(self.num_envs)
        term = np.zeros(self.num_envs, dtype=bool)
        trunc = np.zeros(self.num_envs, dtype=bool)
        infos: dict[str, Any] = {}
        for b, (env, ep) in enumerate(zip(self.envs, episodes, strict=True)):
            t = ep.step(vel[b * n : (b + 1) * n], learner, parsed[b : b + 1])
            v, info = t.verdict, {**t.infos[0], **self._extra_info}
            obs[b], rew[b] = t.observations[0], v.rewards[0]
            term[b], trunc[b] = v.terminated[0], v.truncated[0]
            if term[b] or trunc[b]:
                final = {"final_obs": t.observations[0], "final_info": info}
                if self._stay:
                    final["final_state"] = ep.state()
                infos = self._add_info(infos, final, b)
                o2, info2 = env.reset()
                obs[b] = o2[AGENT]
                self._policy.reset_rows(np.arange(b * n, (b + 1) * n))
                infos = self._add_info(infos, info2[AGENT], b)
            else:
                infos = self._add_info(infos, info, b)
        return obs, rew, term, trunc, infos

    def _action_array(self, actions: Any) -> np.ndarray:
        """The worlds' actions as an array of the action space's shape, checked.

        (B,) ints with one learner per world, (B, k) with teams of k.
        """
        b_, k, n_act = self.num_envs, self.num_learners, self.config.n_actions
        shape = (b_,) if k == 1 else (b_, k)
        valid = f"an array of shape {shape} of ints in [0, {n_act})"
        if isinstance(actions, (str, bytes, dict, set)):
            raise TypeError(
                f"actions must be {valid}: got {type(actions).__name__} "
                f"{shown(actions)}"
            )
        try:
            acts = np.asarray(actions)
        except (TypeError, ValueError):  # ragged nested lists and the like
            raise TypeError(f"actions must be {valid}: got {shown(actions)}") from None
        if acts.shape != shape:
            what = (
                "one entry per world"
                if k == 1
                else f"shape (worlds, learners) = {shape}"
            )
            raise ValueError(
                f"actions must have {what}: {valid}, got shape {acts.shape}"
            )
        return acts

    def _actions(self, acts: np.ndarray) -> np.ndarray:
        """(B,) the worlds' single learners' actions, each checked."""
        n_act = self.config.n_actions
        return np.array(
            [
                parse_action(AGENT, acts[b], n_act, label=f"actions[{b}]")
                for b in range(self.num_envs)
            ],
            dtype=np.intp,
        )

    def _step_teams(
        self, acts: np.ndarray, episodes: list[Episode]
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        """:meth:`step` for teams: (B, k) arrays, finished learners frozen."""
        k, n, n_act = self.num_learners, self._n, self.config.n_actions
        if acts.shape != (self.num_envs, k):
            raise ValueError(
                f"actions must have shape (worlds, learners) = ({self.num_envs}, "
                f"{k}): got shape {acts.shape}"
            )
        agents = self.envs[0].possible_agents
        # Only the live learners' actions are read (a frozen one's is ignored).
        live = [np.flatnonzero(ep.active) for ep in episodes]
        parsed = [
            np.array(
                [
                    parse_action(
                        agents[i], acts[b, i], n_act, label=f"actions[{b}, {i}]"
                    )
                    for i in live[b]
                ],
                dtype=np.intp,
            )
            for b in range(self.num_envs)
        ]
        vel = self._scripted(episodes)
        obs = np.empty((self.num_envs, k, self.config.obs_size), np.float32)
        rew = np.zeros((self.num_envs, k))
        term = np.zeros((self.num_envs, k), dtype=bool)
        trunc = np.zeros((self.num_envs, k), dtype=bool)
        infos: dict[str, Any] = {}
        for b, (env, ep) in enumerate(zip(self.envs, episodes, strict=True)):
            t = ep.step(vel[b * n : (b + 1) * n], live[b], parsed[b])
            obs[b], rew[b], term[b], trunc[b], info = self._team.record(b, t)
            if ep.over:
                final = {
                    "final_obs": obs[b].copy(),
                    "final_info": info,
                    "final_state": ep.state(),
                }
                infos = self._add_info(infos, final, b)
                o2, info2 = env.reset()
                obs[b], info = self._team.start(b, o2, info2)
                self._policy.reset_rows(np.arange(b * n, (b + 1) * n))
            infos = self._add_info(infos, info, b)
        return obs, rew, term, trunc, infos

    def _scripted(self, episodes: list[Episode]) -> np.ndarray:
        """(B·n, 2) every world's scripted velocities, world after world."""
        if self._batched_policy:
            return scripted_step(self._policy, self._batched_view(), self.stage_seconds)
        return np.concatenate([ep.scripted_velocities() for ep in episodes])

    def state(self) -> np.ndarray:
        """(B, n, 4 + n_groups) float32: every world's ``state()``."""
        return np.stack([env.state() for env in self.envs])

    def _batched_view(self) -> SwarmView:
        """Every world's policy view as one, over all B·n robots."""
        n, m = self._n, self.config.n_groups
        episodes = [env.episode for env in self.envs]
        views = [ep.policy_view() for ep in episodes]
        nb = stack_neighbors([v.neighbors for v in views])
        v0 = views[0]
        return SwarmView(
            **_stacked_learner_terms(views),
            positions=nb.positions,
            velocities=np.concatenate([v.velocities for v in views]),
            groups=np.concatenate([v.groups + b * m for b, v in enumerate(views)]),
            goals=np.concatenate([v.goals for v in views]),
            neighbors=nb,
            controlled=np.concatenate([v.controlled for v in views]),
            speed=v0.speed,
            robot_radius=v0.robot_radius,
            speeds=None
            if v0.speeds is None
            else np.concatenate([v.robot_speeds for v in views]),
            radii=None
            if v0.radii is None
            else np.concatenate([v.robot_radii for v in views]),
            r1=v0.r1,
            r2=v0.r2,
            dt=v0.dt,
            rng=_SplitRNG([v.rng for v in views], n),  # type: ignore[arg-type]
        )

    def close(self, **kwargs: Any) -> None:
        """Close every world."""
        for env in self.envs:
            env.close()


def _stacked_learner_terms(views: Sequence[SwarmView]) -> dict[str, Any]:
    """The worlds' learner-treatment arrays, stacked.

    The worlds share one config, so they set the same fields (the others stay
    ``None``).
    """
    names = ("flock_mate", "flock_rival", "group_member", "avoidance")
    return {
        name: np.concatenate([getattr(v, name) for v in views])
        for name in names
        if getattr(views[0], name) is not None
    }


def make_vector_env(num_envs: int, **fields: Any) -> SegregationVectorEnv:
    """Entry point of ``gymnasium.make_vec(..., vectorization_mode=...)``.

    Used with ``vectorization_mode="vector_entry_point"``.
    """
    fields.pop("render_mode", None)
    return SegregationVectorEnv(num_envs, **fields)


__all__ = ["SegregationVectorEnv", "make_vector_env"]
