"""The multi-agent study's presets: teams, algorithms, teammates, budgets.

A :class:`MARLPreset` fixes a multi-agent study (:mod:`baselines.studies.marl.study`):
its training teams, the algorithms, repetitions and test episodes, the teammate
conditions of the ad-hoc tests, the composition tests and the comparison
policies. :data:`MARL_PRESETS` holds the named ones.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from baselines.common import Setup, world_config
from baselines.learners import get_learner, learner_names
from baselines.teams import Team
from segswarm.tasks import get_task

#: The team algorithms the full study trains (registered team learners).
ALGOS = ("iql", "vdn", "qmix", "mappo", "ippo")
#: Comparison policies that are not learners: heuristics in every seat, and
#: the scripted swarm itself.
SCRIPTED_COMPARISONS = ("follow", "random", "scripted")
#: The default comparisons: the paper's single learner deployed to every seat,
#: and the scripted ones.
COMPARISONS = ("ddqn", *SCRIPTED_COMPARISONS)

# Teammate conditions: name -> env config fields of the scripted robots.
TEAMMATES: dict[str, dict[str, Any]] = {
    "fl-orca": {},
    "fl-orca-paper": {"policy_params": {"variant": "paper"}},
    "goal-orca": {"scripted_policy": "goal-orca"},
    # Goal-seeking ORCA with its own rules in any task's world (a task's
    # FL-ORCA rule fields, such as the paper's variant, are not goal-orca's).
    "goal-orca-own": {"scripted_policy": "goal-orca", "policy_params": {}},
    "fl-orca-segswarm": {"policy_params": {"variant": "segswarm"}},
}
TRAIN_TEAMMATES = "fl-orca"
#: The teammate conditions a preset tests among unless it says otherwise.
DEFAULT_TEAMMATES = ("fl-orca", "fl-orca-paper", "goal-orca")


@dataclass(frozen=True)
class MARLPreset:
    """A multi-agent study.

    Attributes:
        name: Preset name (part of every row's key).
        teams: Training teams (``SETUP/kK/PLACEMENT``).
        algos: Algorithms trained on every team.
        repetitions: Independent trainings per (algorithm, team).
        episodes: Test episodes per run.
        teammates: Teammate conditions each team is tested among (ad hoc).
        extra_tests: Teams every trained team is also tested on (training
            teammates): other compositions, larger setups.
        comparisons: Policies tested on every test beside the trained teams:
            :data:`SCRIPTED_COMPARISONS`, or a registered one-seat learner
            (trained among scripted robots on the setup, deployed to every seat).
        settings: Each learner's config overrides, under its registry entry's
            ``settings`` key (:mod:`baselines.learners`; ``value``: IQL, VDN,
            QMIX; ``ppo``: MAPPO, IPPO; ``ddqn``: the single learner).
        seed: Base seed.
        task: The suite task (:mod:`segswarm.tasks`) whose world every team
            trains and is tested in, its observation and action set included
            (``""``: the default world). A teammate condition's fields apply
            over the task's (``"fl-orca"``, the empty condition, keeps the
            task's own swarm).
    """

    name: str
    teams: tuple[str, ...]
    algos: tuple[str, ...]
    repetitions: int
    episodes: int
    teammates: tuple[str, ...] = DEFAULT_TEAMMATES
    extra_tests: tuple[str, ...] = ()
    comparisons: tuple[str, ...] = COMPARISONS
    settings: Mapping[str, Mapping[str, Any]] = field(default_factory=dict)
    seed: int = 0
    task: str = ""

    def __post_init__(self) -> None:
        """Validate names early."""
        if self.task:
            task = get_task(self.task)  # a ValueError naming the valid tasks
            if task.test_fields:
                raise ValueError(
                    f"task={self.task!r} scores in another world than it trains "
                    "in (split='test'); a MARL preset's tests use one world: "
                    "give its teammates as teammate conditions instead"
                )
        for t in (*self.teams, *self.extra_tests):
            Team.parse(t)
        for algo in self.algos:
            try:
                get_learner(algo, seats="team")
            except ValueError as err:
                raise ValueError(f"algos: {err}") from None
        bad = [c for c in self.teammates if c not in TEAMMATES]
        if bad:
            raise ValueError(f"teammates must be among {tuple(TEAMMATES)}: {bad}")
        bad = [
            c
            for c in self.comparisons
            if c not in SCRIPTED_COMPARISONS and c not in learner_names("one")
        ]
        if bad:
            raise ValueError(
                f"comparisons must be among {SCRIPTED_COMPARISONS} or the "
                f"one-seat learners {learner_names('one')}: {bad}"
            )
        if self.task:
            for condition in self.teammates:
                try:
                    world_config({"task": self.task, **TEAMMATES[condition]})
                except ValueError as exc:
                    raise ValueError(
                        f"teammates condition {condition!r} does not fit "
                        f"task={self.task!r}: {exc}"
                    ) from None

    def tests_for(self, team: str) -> list[tuple[str, str]]:
        """(test team, teammates) of a team trained on ``team``."""
        own = [(team, c) for c in self.teammates]
        return own + [(t, TRAIN_TEAMMATES) for t in self.extra_tests if t != team]

    def all_tests(self) -> list[tuple[str, str]]:
        """Every (test team, teammates) of the preset, in a stable order."""
        seen: dict[tuple[str, str], None] = {}
        for team in self.teams:
            for test in self.tests_for(team):
                seen[test] = None
        return list(seen)

    def overrides(self, learner: str) -> dict[str, Any]:
        """The config overrides of ``learner`` (its entry's ``settings`` key)."""
        return dict(self.settings.get(get_learner(learner).settings, {}))

    def learner_comparisons(self) -> tuple[str, ...]:
        """The comparisons that are one-seat learners (trained, then deployed)."""
        return tuple(c for c in self.comparisons if c not in SCRIPTED_COMPARISONS)

    def single_setup_for(self, test_team: str) -> Setup:
        """The setup of a one-seat learner deployed on ``test_team``.

        The test team's own setup if a training team has it, else the largest
        training setup it extends.
        """
        target = Team.parse(test_team).setup
        setups = sorted({Team.parse(t).setup for t in self.teams})
        if target in setups:
            return target
        smaller = [s for s in setups if target.is_larger_or_equal(s)]
        return (smaller or setups)[-1]


_VALUE_TINY = {
    "total_frames": 300,
    "worlds": 10,  # whole batches of 50 frames: exactly 300
    "init_random_frames": 100,
    "frames_per_batch": 50,
    "updates_per_frame": 0.04,
    "batch_size": 32,
    "eval_episodes": 0,
}
MARL_PRESETS: dict[str, MARLPreset] = {
    "marl-tiny": MARLPreset(  # for tests: seconds
        name="marl-tiny",
        teams=("5x2/k2/one-per-group",),
        algos=("iql", "qmix", "mappo"),
        repetitions=1,
        episodes=2,
        teammates=("fl-orca", "goal-orca"),
        extra_tests=("5x2/k1/random",),
        settings={
            "value": _VALUE_TINY,
            "ppo": {
                "total_frames": 400,
                "worlds": 8,
                "frames_per_batch": 200,
                "epochs": 1,
                "eval_episodes": 0,
            },
            "ddqn": {**_VALUE_TINY, "eval_every": 10_000},
        },
    ),
    "marl": MARLPreset(  # 57 minutes on 2 cores with --workers 2 (measured)
        name="marl",
        teams=(
            "5x2/k2/one-per-group",
            "5x2/k4/one-per-group",
            "5x3/k3/one-per-group",
            "5x2/k5/one-group",
            "5x2/k10/random",  # the whole swarm learns
        ),
        algos=ALGOS,
        repetitions=3,
        episodes=50,
        extra_tests=("5x2/k1/random", "10x2/k2/one-per-group"),
        settings={
            "value": {"total_frames": 40_000, "eval_episodes": 0},
            "ppo": {"total_frames": 60_000, "eval_episodes": 0},
            "ddqn": {"total_frames": 40_000, "eval_every": 40_000, "eval_episodes": 0},
        },
    ),
}

# The multi-agent study on the suite's tasks with headroom (in the default world
# of `marl` the swarm carries every learner): two learners in different groups,
# and a whole group learning, at 10r×3g, tested among the training teammates
# and the held-out ones. In every learner seat, too: the single-learner
# baselines (Double DQN and PPO, trained alone among scripted robots), the
# searched floor (`rule-search`, the best memoryless rule found with a learner's
# budget) and the scripted swarm itself (the reference).
for _task in ("unassisted", "paper"):
    MARL_PRESETS[f"marl-{_task}"] = MARLPreset(
        name=f"marl-{_task}",
        task=_task,
        teams=("10x3/k2/one-per-group", "10x3/k10/one-group"),
        algos=ALGOS,
        repetitions=10,
        episodes=100,
        # Held out: FL-ORCA's other rule set, and goal-seeking ORCA.
        teammates=(
            "fl-orca",
            "fl-orca-segswarm" if _task == "paper" else "fl-orca-paper",
            "goal-orca-own",
        ),
        comparisons=("ddqn", "ppo", "rule-search", "follow", "scripted"),
        settings={
            "value": {"total_frames": 200_000, "eval_episodes": 0},
            "ppo": {"total_frames": 200_000, "eval_episodes": 0},
            "ddqn": {
                "total_frames": 200_000,
                "eval_every": 200_000,
                "eval_episodes": 0,
            },
            "rule-search": {"total_frames": 200_000},
        },
    )
