"""One episode of the segregation task as arrays, and the stages of a control step.

:class:`Episode` owns everything an episode is made of: the pymunk world, each
robot's group, the goals, the robots the learners drive, which robots the
scripted policy controls, this step's sensing (neighbour search, goal
distances, the learners' sensors) and the last step's, and the contacts so
far. It knows nothing of agent names, spaces or dicts: the ParallelEnv
(:mod:`segswarm.env`) and the batched vector env (:mod:`segswarm.vector`) are
thin layers that run the same stages, so a world steps identically in both.

One control step, stage by stage (:meth:`Episode.step` runs 2-6 in order):

1. :meth:`~Episode.scripted_velocities`: the scripted policy (on
   :meth:`~Episode.policy_view`), preferred velocities made collision-free;
2. :meth:`~Episode.command`: those, and the learners' from their actions;
3. :meth:`~Episode.advance`: physics, :meth:`~Episode.sense`, contacts;
4. :meth:`~Episode.judge`: outcomes, rewards, terminated / truncated;
5. :meth:`~Episode.observe`, :meth:`~Episode.learner_infos`;
6. :meth:`~Episode.finish`: finished learners' robots go scripted.

Learners are addressed by their index in agent order (``learner_i`` is i).
What the stages produce (:class:`~segswarm.step_records.Sensing`,
:class:`~segswarm.step_records.Verdict`,
:class:`~segswarm.step_records.Transition`, the info keys and the stage names)
is in :mod:`segswarm.step_records`; they are importable from here too.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from segswarm.actions import action_velocities, sector_directions
from segswarm.config import SegregationConfig
from segswarm.policies.base import ScriptedPolicy, SwarmView, learner_terms
from segswarm.sim.contacts import pair_codes, touching_pairs
from segswarm.sim.maps import map_centres, resolve_map
from segswarm.sim.metrics import (
    is_segregated,
    segregation_subsample,
)
from segswarm.sim.obstacles import OBSTACLE_RAYS, sector_obstacle_distance
from segswarm.sim.outcomes import Outcome, is_terminal, judge_robots, reward
from segswarm.sim.routes import Navigator, plan_grid
from segswarm.sim.sensing import sense_step
from segswarm.sim.spawn import Scene
from segswarm.sim.world import World

# The records, importable from here as before (documented in step_records).
from segswarm.step_records import INFO_KEYS as INFO_KEYS
from segswarm.step_records import STAGES, Sensing, Transition, Verdict


def scripted_step(
    policy: ScriptedPolicy, view: SwarmView, clock: dict[str, float]
) -> np.ndarray:
    """(n, 2) float64 scripted velocities: ``avoid(view, preferred(view))``.

    The two stages' wall times are added to ``clock["policy"]`` and
    ``clock["orca"]``.
    """
    t0 = time.perf_counter()
    pref = policy.preferred(view)
    t1 = time.perf_counter()
    vel = np.array(policy.avoid(view, pref), dtype=np.float64)
    clock["policy"] += t1 - t0
    clock["orca"] += time.perf_counter() - t1
    return vel


class Episode:
    """An episode's arrays and the stages of its control steps (module doc).

    Args:
        config: The task config.
        policy: The scripted policy that drives the non-learning robots (it is
            reset by :meth:`start`).
    """

    def __init__(self, config: SegregationConfig, policy: ScriptedPolicy) -> None:
        self.config = config
        self.policy = policy
        k = config.num_learners
        self._directions = sector_directions(config.n_sectors)
        self._world: World | None = None
        self.rng: np.random.Generator | None = None
        self.groups = np.zeros(0, dtype=np.int64)
        self.goals = np.zeros((0, 2))
        self.learner_robots = np.zeros(k, dtype=np.intp)
        self.controlled = np.zeros(0, dtype=bool)
        self.active = np.zeros(k, dtype=bool)
        self.segregation_sample: np.ndarray | None = None
        self.now: Sensing | None = None
        self.before: Sensing | None = None
        self.step_count = 0
        self.collisions_so_far = 0
        self.last_contacts = np.zeros((0, 2), dtype=np.intp)
        self._contact_codes: set[int] = set()
        self.obstacle_contacts_so_far = 0
        self.last_obstacle_contacts = np.zeros((0, 2), dtype=np.intp)
        self._obstacle_codes: set[tuple[int, int]] = set()
        self.map = resolve_map(config)
        self._grid = (
            None
            if self.map.empty
            else plan_grid(
                # Planned for the largest robot: routes every group fits.
                self.map,
                *map_centres(self.map, config),
                config.max_robot_radius,
            )
        )
        self.navigator: Navigator | None = None
        self.over = True
        # Cumulative wall time per stage, for benchmarks (segswarm bench).
        self.stage_seconds = dict.fromkeys(STAGES, 0.0)

    # -- state ------------------------------------------------------------------

    @property
    def started(self) -> bool:
        """True once :meth:`start` has run."""
        return self._world is not None

    @property
    def world(self) -> World:
        """The pymunk world (raises before :meth:`start`)."""
        if self._world is None:
            raise RuntimeError("call reset() first")
        return self._world

    @property
    def sensing(self) -> Sensing:
        """This step's :class:`~segswarm.step_records.Sensing` (raises before start)."""
        if self.now is None:
            raise RuntimeError("call reset() first")
        return self.now

    @property
    def positions(self) -> np.ndarray:
        """(n, 2) robot positions (the world's array: do not modify)."""
        return self.world.positions

    # -- stages -----------------------------------------------------------------

    def start(
        self, scene: Scene, learners: np.ndarray, rng: np.random.Generator
    ) -> None:
        """Begin an episode from ``scene`` with learner i driving ``learners[i]``.

        ``rng`` is the env's generator: the segregation subsample is drawn from
        it here, and the scripted policy draws from it at every step.
        """
        cfg = self.config
        self.rng = rng
        self.groups = scene.groups.astype(np.int64).copy()
        # Per-robot speeds and radii of heterogeneous groups (None: the scalars).
        self.speeds = (
            None
            if cfg.group_speeds is None
            else np.asarray(cfg.group_speeds, dtype=np.float64)[self.groups]
        )
        self.radii = (
            None
            if cfg.group_radii is None
            else np.asarray(cfg.group_radii, dtype=np.float64)[self.groups]
        )
        self._world = World(
            scene.positions,
            cfg.robot_radius if self.radii is None else self.radii,
            cfg.collision_slop,
            self.map,
        )
        self.goals = scene.goals.astype(np.float64).copy()
        # Routes around the map's obstacles to this episode's goals (the
        # planning grid and its fields are shared by the episodes).
        self.navigator = (
            None if self._grid is None else Navigator(self._grid, self.goals)
        )
        self.learner_robots = np.asarray(learners, dtype=np.intp).copy()
        self.controlled = np.ones(cfg.n_robots, dtype=bool)
        self.controlled[self.learner_robots] = False
        self.active = np.ones(cfg.num_learners, dtype=bool)
        self.policy.reset(cfg.n_robots)
        # Robots the segregation info uses: all (None), or a per-group subsample.
        self.segregation_sample = None
        if cfg.num_learners and cfg.robots_per_group > cfg.segregation_sample:
            self.segregation_sample = segregation_subsample(
                self.groups, cfg.n_groups, cfg.segregation_sample, rng
            )
        self.step_count = 0
        self.collisions_so_far = 0
        self._contact_codes = set()
        self.last_contacts = np.zeros((0, 2), dtype=np.intp)
        self.obstacle_contacts_so_far = 0
        self.last_obstacle_contacts = np.zeros((0, 2), dtype=np.intp)
        self._obstacle_codes = set()
        self.over = False
        self.before = None
        self.now = self.sense()

    def sense(self) -> Sensing:
        """Neighbour search, goal distances and learner sensors at the positions."""
        cfg = self.config
        neighbors, goal_distance, group_distance, sensor = sense_step(
            self.world.positions,
            self.groups,
            self.goals,
            self.learner_robots,
            cfg.r1,
            cfg.r2,
            cfg.max_neighbors,
            cfg.n_sectors,
            global_sensing=cfg.sensing == "global",
        )
        return Sensing(
            neighbors=neighbors,
            goal_distance=goal_distance,
            group_goal_distance=group_distance,
            sensor=sensor,
        )

    def policy_view(self) -> SwarmView:
        """The scripted policy's inputs at this step."""
        cfg = self.config
        w = self.world
        assert self.rng is not None  # set with the world, by start()
        return SwarmView(
            positions=w.positions,
            velocities=w.velocities,
            groups=self.groups,
            goals=self.goals,
            neighbors=self.sensing.neighbors,
            controlled=self.controlled,
            speed=cfg.speed,
            robot_radius=cfg.robot_radius,
            speeds=self.speeds,
            radii=self.radii,
            r1=cfg.r1,
            r2=cfg.r2,
            dt=cfg.dt,
            rng=self.rng,
            nav=self.navigator,
            **learner_terms(
                self.controlled,
                cfg.learner_avoidance,
                cfg.learner_in_group,
                cfg.learner_in_others,
            ),
        )

    def scripted_velocities(self) -> np.ndarray:
        """(n, 2) the scripted policy's velocities (zeros when it drives nobody)."""
        if not self.controlled.any():
            return np.zeros((self.config.n_robots, 2))
        return scripted_step(self.policy, self.policy_view(), self.stage_seconds)

    def learner_velocities(
        self, learners: np.ndarray, actions: np.ndarray
    ) -> np.ndarray:
        """(j, 2) velocities of the given learners under their actions."""
        cfg = self.config
        robots = self.learner_robots[learners]
        if self._routed and self.navigator is not None:
            to_goal, _ = self.navigator.directions(
                self.world.positions[robots], self.groups[robots]
            )
        else:
            to_goal = self.goals[self.groups[robots]] - self.world.positions[robots]
        speed = cfg.speed if self.speeds is None else self.speeds[robots]
        return action_velocities(
            actions, to_goal, self._directions, speed, cfg.action_set
        )

    @property
    def _routed(self) -> bool:
        """Learners' goal directions follow the map's routes."""
        return self.navigator is not None and self.config.goal_direction == "route"

    def goal_heading(self, robots: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Unit vectors (j, 2) to the robots' goals and the distances (j,), m.

        Along the map's route with ``goal_direction="route"`` on a map with
        obstacles (the route's cost as the distance), else the straight line.
        """
        pos = self.world.positions[robots]
        groups = self.groups[robots]
        if self._routed and self.navigator is not None:
            return self.navigator.directions(pos, groups)
        to_goal = self.goals[groups] - pos
        dist = np.linalg.norm(to_goal, axis=1)
        return to_goal / np.maximum(dist, 1e-12)[:, None], dist

    def command(
        self, scripted: np.ndarray, learners: np.ndarray, actions: np.ndarray
    ) -> np.ndarray:
        """(n, 2) every robot's commanded velocity for this step.

        Scripted robots take their rows of ``scripted``, the given learners'
        robots their actions' velocities; any other learner's robot stands
        still.

        Raises:
            FloatingPointError: if a velocity is not finite.
        """
        vel = np.array(scripted, dtype=np.float64)
        vel[~self.controlled] = 0.0
        if learners.size:
            vel[self.learner_robots[learners]] = self.learner_velocities(
                learners, actions
            )
        if not np.all(np.isfinite(vel)):
            raise FloatingPointError("non-finite velocity from the scripted policy")
        return vel

    def advance(self, velocities: np.ndarray) -> np.ndarray:
        """Physics for one control step, then sensing and contacts.

        Returns:
            (c, 2) robot pairs (i < j) that touched in the step (also kept as
            ``last_contacts``; new ones are counted in ``collisions_so_far``).
        """
        cfg = self.config
        clock = self.stage_seconds
        t0 = time.perf_counter()
        physics_pairs = self.world.step(velocities, cfg.dt, cfg.substeps)
        t1 = time.perf_counter()
        self.step_count += 1
        self.before, self.now = self.now, self.sense()
        t2 = time.perf_counter()
        radius = cfg.robot_radius if self.radii is None else self.radii
        pairs = touching_pairs(physics_pairs, self.now.neighbors, radius)
        # Contact onsets: pairs touching now that did not touch at the last step.
        codes = pair_codes(pairs, cfg.n_robots)
        self.collisions_so_far += len(codes - self._contact_codes)
        self._contact_codes = codes
        self.last_contacts = pairs
        if self._grid is not None:
            hits = self.world.obstacle_contacts
            now_codes = {(int(a), int(b)) for a, b in hits}
            self.obstacle_contacts_so_far += len(now_codes - self._obstacle_codes)
            self._obstacle_codes = now_codes
            self.last_obstacle_contacts = hits
        clock["physics"] += t1 - t0
        clock["neighbors"] += t2 - t1
        return pairs

    def judge(self, learners: np.ndarray) -> Verdict:
        """Outcomes and rewards of the given learners after :meth:`advance`.

        The rules are :func:`segswarm.sim.outcomes.judge_robots` (on this
        step's sensing) and :func:`~segswarm.sim.outcomes.reward`; at
        ``max_steps`` every learner still running is truncated with outcome
        TIMEOUT.
        """
        cfg = self.config
        now, before = self.sensing, self.before
        if before is None:
            raise RuntimeError("judge() needs a step: call advance() first")
        outcomes = judge_robots(
            self.learner_robots[learners],
            self.groups,
            contacts=self.last_contacts,
            obstacle_contacts=self.last_obstacle_contacts,
            has_mate=now.sensor.has_mate[learners],
            other_sectors=now.sensor.other_sectors[learners],
            group_goal_distance=now.group_goal_distance,
            r2=cfg.r2,
            n_sectors=cfg.n_sectors,
        )
        rewards = reward(
            outcomes,
            now.goal_distance[learners] - before.goal_distance[learners],
            cfg.reward_scale,
            cfg.max_steps,
        )
        terminated = is_terminal(outcomes)
        timed_out = self.step_count >= cfg.max_steps
        truncated = ~terminated if timed_out else np.zeros(len(learners), dtype=bool)
        outcomes = np.where(truncated, int(Outcome.TIMEOUT), outcomes).astype(np.int64)
        return Verdict(
            learners=np.asarray(learners, dtype=np.intp),
            outcomes=outcomes,
            rewards=rewards,
            terminated=terminated,
            truncated=truncated,
            timed_out=timed_out,
        )

    def observe(self, learners: np.ndarray) -> np.ndarray:
        """(j, obs_size) float32 observations of the given learners."""
        cfg = self.config
        counts = self.sensing.sensor.counts[learners]
        robots = self.learner_robots[learners]
        if "+goal" in cfg.observation:
            unit, dist = self.goal_heading(robots)
            counts = np.concatenate([counts, unit, dist[:, None]], axis=1)
        if cfg.observation.endswith("+obstacles"):
            verts, starts, radii = self.map.packed
            near = sector_obstacle_distance(
                np.ascontiguousarray(self.world.positions[robots]),
                verts,
                starts,
                radii,
                cfg.n_sectors,
                cfg.r2,
                OBSTACLE_RAYS,
            )
            counts = np.concatenate([counts, near], axis=1)
        return counts.astype(np.float32)

    def learner_infos(
        self, learners: np.ndarray, outcomes: np.ndarray
    ) -> list[dict[str, Any]]:
        """Each learner's info: :data:`~segswarm.step_records.INFO_KEYS`, as numbers."""
        if not len(learners):
            return []
        seg = self.swarm_segregated()
        now = self.sensing
        out = []
        for k, code in zip(learners, outcomes, strict=True):
            r = int(self.learner_robots[k])
            out.append(
                {
                    "outcome": int(code),
                    "distance_to_goal": float(now.goal_distance[k]),
                    "group_distance_to_goal": float(
                        now.group_goal_distance[self.groups[r]]
                    ),
                    "swarm_segregated": seg,
                    "collisions_so_far": int(self.collisions_so_far),
                    "robot_index": r,
                }
            )
        return out

    def finish(self, verdict: Verdict) -> None:
        """Hand the finished learners' robots to the scripted policy; end if due."""
        done = verdict.learners[verdict.done]
        self.controlled[self.learner_robots[done]] = True
        self.active[done] = False
        if verdict.timed_out or (verdict.learners.size and not self.active.any()):
            self.over = True

    def step(
        self, scripted: np.ndarray, learners: np.ndarray, actions: np.ndarray
    ) -> Transition:
        """Stages 2-6 of a control step, given the scripted robots' velocities.

        Args:
            scripted: (n, 2) :meth:`scripted_velocities` (only the scripted
                robots' rows are used).
            learners: (j,) indices of the learners that act (agent order).
            actions: (j,) their actions.
        """
        if self.over:
            raise RuntimeError("the episode is over: call reset() before step()")
        self.advance(self.command(scripted, learners, actions))
        t0 = time.perf_counter()
        verdict = self.judge(learners)
        out = Transition(
            verdict=verdict,
            observations=self.observe(learners),
            infos=self.learner_infos(learners, verdict.outcomes),
        )
        self.finish(verdict)
        self.stage_seconds["observations"] += time.perf_counter() - t0
        return out

    # -- metrics ----------------------------------------------------------------

    def state(self) -> np.ndarray:
        """(n, 4 + n_groups) float32: x, y, vx, vy, one-hot group, robot order."""
        cfg, w = self.config, self.world
        out = np.zeros((cfg.n_robots, 4 + cfg.n_groups), dtype=np.float32)
        out[:, 0:2] = w.positions
        out[:, 2:4] = w.velocities
        out[np.arange(cfg.n_robots), 4 + self.groups] = 1.0
        return out

    def swarm_segregated(self) -> int:
        """1 if every pair of groups is segregated (on the subsample), else 0."""
        pos, s = self.world.positions, self.segregation_sample
        if s is None:
            return int(is_segregated(pos, self.groups, self.config.n_groups))
        return int(is_segregated(pos[s], self.groups[s], self.config.n_groups))


__all__ = ["Episode", "scripted_step"]
