"""The task suite: named, versioned configurations of the segregation task.

A benchmark must tell a good learner from a bad one. Under the default config
(``segswarm/Segregation-v1``) the swarm carries the learner -- scripted robots
take all of the ORCA avoidance towards it, other groups make way for it -- and
a three-line heuristic succeeds almost always. Every way the swarm helps is a
config switch (``learner_avoidance``, ``learner_in_group``,
``learner_in_others``), as is the action set (``action_set``) and the
teammates (``scripted_policy``, ``teammates``); a :class:`Task` fixes them,
with the setups it is scored on, a training budget, and its *floor* (the best
of a fixed family of heuristics) and *ceiling* (the scripted policy driving the
learner's seat) at each setup, read from the stored results file
``task_scores.json`` (``python -m baselines store``).

>>> import segswarm
>>> env = segswarm.make_task("reciprocal")
>>> env.config.learner_avoidance, env.config.n_groups, env.config.robots_per_group
('reciprocal', 2, 5)
>>> env = segswarm.parallel_env(task="paper", robots_per_group=10, n_groups=3)
>>> env.config.policy_config().variant
'paper'
>>> TASKS["ad-hoc"].config(split="test").teammates == zoo.TEST
True

A learner's *normalised score* on a task at a setup is (success - floor) /
(ceiling - floor): 0 is the floor, 1 the ceiling (:func:`normalised_score`).
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from importlib import resources
from typing import Any

from segswarm.config import SegregationConfig
from segswarm.policies import zoo
from segswarm.setups import parse_setup_key, setup_key

SPLITS = ("train", "test")
SCORES_FILE = "task_scores.json"


def parse_setup(text: str) -> tuple[int, int]:
    """``"10x3"`` (a stored key) or ``"10r×3g"`` -> (robots per group, groups).

    See :mod:`segswarm.setups` for the notation.
    """
    return parse_setup_key(text)


@dataclass(frozen=True)
class Score:
    """A task's floor and ceiling at one setup, as measured.

    Attributes:
        floor: Success rate of the best heuristic of the floor family.
        floor_policy: Which heuristics reach it (``+``-joined; ``all`` if
            every one does).
        ceiling: Success rate of the scripted policy in the learner's seat.
        ceiling_discrete: The same, snapped to the task's actions.
        episodes: Episodes per measurement.
        heuristics: Every heuristic's success rate (the inapplicable left out).
    """

    floor: float
    floor_policy: str
    ceiling: float
    ceiling_discrete: float
    episodes: int
    heuristics: Mapping[str, float] = field(default_factory=dict)


@dataclass(frozen=True)
class Task:
    """One task of the suite: a configuration with a card and its scores.

    Attributes:
        name: Registry key (``make_task(name)``), kebab-case.
        title: CamelCase name in the registered ids
            (``segswarm/Segregation-<title>-v1``).
        rung: Place on the ladder, 1 = easiest.
        summary: One line.
        tests: What the task tests (the card's body).
        cite_for: What a paper should cite it for.
        fields: Config fields of the task (training split).
        setups: Setups it is scored on, by key (``"10x3"`` is ``10r×3g``, see
            :mod:`segswarm.setups`); the first is the
            default size of its env.
        train_frames: Recommended training budget (env steps) per learner.
        test_fields: Config fields that replace ``fields`` for scoring (the
            ``test`` split); empty when training and scoring worlds agree.
        scores: Floor and ceiling per setup, from the stored results file
            (empty until measured).
        measured: Where those numbers come from (episodes, seeds, version).
        candidate: A candidate claim task, designed after the searched floor
            left too little room on the others: measured by the
            ``claim-screen`` preset (and, where the screen showed room, by
            ``floor-search``), not yet part of the standard suite (no stored
            scores).
    """

    name: str
    title: str
    rung: int
    summary: str
    tests: str
    cite_for: str
    fields: Mapping[str, Any]
    setups: tuple[str, ...]
    train_frames: int
    test_fields: Mapping[str, Any] = field(default_factory=dict)
    scores: Mapping[str, Score] = field(default_factory=dict)
    measured: str = ""
    candidate: bool = False

    @property
    def id(self) -> str:
        """The registered id, ``segswarm/Segregation-<title>-v1``."""
        return f"segswarm/Segregation-{self.title}-v1"

    def env_fields(
        self, split: str = "train", setup: str | None = None
    ) -> dict[str, Any]:
        """The config fields of ``split`` at ``setup`` (default: the first setup)."""
        if split not in SPLITS:
            raise ValueError(f"split must be one of {SPLITS}: got {split!r}")
        robots, groups = parse_setup(setup or self.setups[0])
        out: dict[str, Any] = {"n_groups": groups, "robots_per_group": robots}
        out.update(self.fields)
        if split == "test":
            out.update(self.test_fields)
        return out

    def config(
        self, split: str = "train", setup: str | None = None, **overrides: Any
    ) -> SegregationConfig:
        """The validated config of ``split`` at ``setup``, with ``overrides``."""
        return SegregationConfig.from_kwargs(
            **{**self.env_fields(split, setup), **overrides}
        )

    def normalised(self, setup: str, success: float) -> float:
        """(success - floor) / (ceiling - floor) at ``setup`` (NaN if unmeasured)."""
        s = self.scores.get(setup_key(*parse_setup_key(setup)))
        if s is None:
            return math.nan
        return normalised_score(success, s.floor, s.ceiling)


def normalised_score(success: float, floor: float, ceiling: float) -> float:
    """(success - floor) / (ceiling - floor): 0 at the floor, 1 at the ceiling.

    NaN where the ceiling does not clear the floor by 0.05 (the setup cannot
    tell a learner from a heuristic, so no score is reported there).

    >>> normalised_score(0.75, 0.5, 1.0)
    0.5
    >>> normalised_score(0.9, 0.98, 1.0)
    nan
    """
    if ceiling - floor < 0.05:
        return math.nan
    return (success - floor) / (ceiling - floor)


_PAPER = {"policy_params": {"variant": "paper"}}
# The swarm ignores the learner: no ORCA towards it, no flocking term with it.
_UNASSISTED = {
    "learner_avoidance": "none",
    "learner_in_group": "none",
    "learner_in_others": "none",
}

_DEFINITIONS: tuple[Task, ...] = (
    Task(
        name="assisted",
        title="Assisted",
        rung=1,
        summary="Today's default world: the swarm carries the learner.",
        tests=(
            "The default config of segswarm/Segregation-v1: FL-ORCA with the "
            "segswarm rules, scripted robots taking all of the ORCA avoidance "
            "towards the learner, other groups making way for it, the goal "
            "action available. A sanity check and a smoke test: simple "
            "heuristics solve it."
        ),
        cite_for=(
            "Reproducing results on segswarm/Segregation-v1; checking that a "
            "training pipeline works. Not for claims that a learner keeps "
            "cohesion: the floor is near the ceiling."
        ),
        fields={},
        setups=("5x2", "10x3", "10x8"),
        train_frames=60_000,
    ),
    Task(
        name="reciprocal",
        title="Reciprocal",
        rung=2,
        summary="Scripted robots share collision avoidance with the learner.",
        tests=(
            "The default swarm, but scripted robots take half of the ORCA "
            "avoidance towards the learner, as they do towards each other: the "
            "learner must do its half."
        ),
        cite_for=(
            "Cohesion and collision avoidance learned together, in a swarm "
            "that still reacts to the learner."
        ),
        fields={"learner_avoidance": "reciprocal"},
        setups=("5x2", "10x3", "10x8"),
        train_frames=200_000,
    ),
    Task(
        name="ad-hoc",
        title="AdHoc",
        rung=3,
        summary="Trained among some teammate behaviours, scored among others.",
        tests=(
            "Reciprocal avoidance; each episode's scripted robots run a "
            "behaviour drawn from the teammate zoo: training among "
            "segswarm.policies.zoo.TRAIN, scoring among the held-out "
            "segswarm.policies.zoo.TEST (the paper's rules, a differential-"
            "potential swarm, FL-ORCA variants never seen in training)."
        ),
        cite_for=(
            "Ad-hoc teamwork proper: generalisation to unseen teammates (train "
            "with split='train', report split='test')."
        ),
        fields={"learner_avoidance": "reciprocal", "teammates": zoo.TRAIN},
        test_fields={"teammates": zoo.TEST},
        setups=("5x2", "10x3", "10x8"),
        train_frames=300_000,
    ),
    Task(
        name="paper",
        title="Paper",
        rung=4,
        summary="The paper's FL-ORCA rules, read literally.",
        tests=(
            "The swarm of 'Stand by me' as segswarm reads it: FL-ORCA's "
            "paper rules (every robot decides from what is ahead of it; groups "
            "stretch and interleave at the centre), scripted robots avoiding "
            "the learner as an obstacle, the goal action available. Going "
            "straight to the goal works on small setups; beyond them the "
            "heuristics mostly end in collisions (the paper's groups bunch "
            "and slow down where they cross, a learner always moves at full "
            "speed)."
        ),
        cite_for=(
            "Comparisons with the paper (Fixed and Extrapolation on the paper "
            "grid): the closest reading of its setting."
        ),
        fields=_PAPER,
        setups=("5x2", "10x3", "10x8"),
        train_frames=200_000,
    ),
    Task(
        name="no-goal",
        title="NoGoal",
        rung=5,
        summary="The paper's rules and only the q directions of its eq. 3.",
        tests=(
            "The paper task without the goal action: the q sector directions "
            "of the paper's eq. 3 (its q + 1 actions have no formula for the "
            "extra one) and the paper's observation, which holds no goal. "
            "Going straight to the goal, which solves the paper task's small "
            "setups, is impossible: the learner reaches its goal only by moving "
            "with its group, in a swarm whose groups stretch and interleave."
        ),
        cite_for=(
            "Learning to follow a group from local sector counts alone, the "
            "paper's literal MDP (q directions, no goal in the state)."
        ),
        fields={**_PAPER, "action_set": "sectors"},
        setups=("5x2", "10x3", "10x8"),
        train_frames=200_000,
    ),
    Task(
        name="unassisted",
        title="Unassisted",
        rung=6,
        summary="The swarm ignores the learner: only physics stops it.",
        tests=(
            "Scripted robots leave the learner out of ORCA and out of every "
            "flocking term, its own group's and the others': they move as if "
            "it were not there and only pymunk's contacts stop them. The "
            "learner must keep up with a group that does not wait for it and "
            "dodge robots that do not dodge it."
        ),
        cite_for=(
            "Ad-hoc teamwork with non-reacting teammates: the learner alone is "
            "responsible for cohesion and safety."
        ),
        fields=_UNASSISTED,
        setups=("5x2", "10x3", "10x8"),
        train_frames=300_000,
    ),
    Task(
        name="crowded",
        title="Crowded",
        rung=7,
        summary="200 robots, the paper's rules: 8 groups of 25.",
        tests=(
            "The paper task at the largest setup of the paper's grid, where "
            "the paper reports capture growing with the number of robots: "
            "dense groups stretched into lines crossing at the centre (the "
            "scripted robots themselves touch there). The paper's actions all "
            "move at full speed: the scripted policy snapped to them "
            "(ceiling_discrete) reaches about the floor here, so a learner "
            "must find another way through the crowd than slowing down."
        ),
        cite_for=(
            "Scaling claims and capture at high density (the paper's Fig. 8a "
            "regime); Extrapolation tests of learners trained on smaller "
            "setups."
        ),
        fields=_PAPER,
        setups=("25x8",),
        train_frames=300_000,
    ),
    Task(
        name="doorway",
        title="Doorway",
        rung=8,
        summary="Three groups queue through one 1.2 m gap in a wall.",
        tests=(
            "The reciprocal task on the doorway map: a wall between the "
            "groups' starts and goals with one gap, which every group must "
            "pass in turn, in a walled box. The learner sees each sector's "
            "nearest obstacle and its goal along the map's route; touching a "
            "wall ends its episode (outcome obstacle). Keeping with the group "
            "means queueing, yielding to the other groups at the gap and "
            "re-forming behind it."
        ),
        cite_for=(
            "Cohesion through a bottleneck: claims that a learner queues and "
            "re-forms with its group where no simple rule does."
        ),
        fields={
            "learner_avoidance": "reciprocal",
            "map": "doorway",
            "observation": "paper+goal+obstacles",
        },
        setups=("10x3",),
        train_frames=300_000,
    ),
    Task(
        name="pillars",
        title="Pillars",
        rung=9,
        summary="Three groups cross a field of 24 round pillars.",
        tests=(
            "The reciprocal task on the pillars map: 24 pillars (the same "
            "field in every episode) between the starts and the goals, which "
            "split and squeeze the groups as they cross. The learner sees "
            "each sector's nearest obstacle and its goal along the map's "
            "route; touching a pillar ends its episode (outcome obstacle)."
        ),
        cite_for=(
            "Cohesion in clutter: keeping with a group that splits around "
            "obstacles, without being pushed into them."
        ),
        fields={
            "learner_avoidance": "reciprocal",
            "map": "pillars",
            "observation": "paper+goal+obstacles",
        },
        setups=("10x3",),
        train_frames=300_000,
    ),
    Task(
        name="unassisted-stay",
        title="UnassistedStay",
        rung=10,
        summary="The unassisted swarm; q directions and a stay action, no goal.",
        tests=(
            "The unassisted task (scripted robots ignore the learner: only "
            "physics stops them) with the paper's q sector directions and a "
            "stay action in place of the goal action, and no goal in the "
            "observation: the learner reaches its goal only with its group, "
            "and may stop to let crossing robots pass - the one way to "
            "slow down in a discrete action set that otherwise moves at full "
            "speed."
        ),
        cite_for=(
            "Ad-hoc cohesion from local counts alone among teammates that do "
            "not react; timing (when to wait) as well as direction."
        ),
        fields={
            **_UNASSISTED,
            "action_set": "sectors+stay",
        },
        setups=("10x3", "10x8", "20x3"),
        train_frames=300_000,
        candidate=True,
    ),
    Task(
        name="unassisted-doorway",
        title="UnassistedDoorway",
        rung=11,
        summary="The doorway map with a swarm that ignores the learner.",
        tests=(
            "The doorway map (three groups queue through one 1.2 m gap) with "
            "the unassisted swarm: scripted robots neither avoid nor wait for "
            "the learner, which must find its place in its group's queue "
            "through the gap without touching a wall (outcome obstacle) or a "
            "robot."
        ),
        cite_for=(
            "Cohesion through a bottleneck when the teammates do not make "
            "room: queueing without help."
        ),
        fields={
            **_UNASSISTED,
            "map": "doorway",
            "observation": "paper+goal+obstacles",
        },
        setups=("10x3",),
        train_frames=300_000,
        candidate=True,
    ),
    Task(
        name="unassisted-doorway-stay",
        title="UnassistedDoorwayStay",
        rung=12,
        summary="The unassisted doorway with a stay action: queue without help.",
        tests=(
            "The unassisted doorway (three groups queue through one 1.2 m gap; "
            "scripted robots neither avoid nor wait for the learner) with the "
            "q sector directions and a stay action in place of the goal "
            "action; the goal stays in the observation. Queueing needs "
            "waiting: the stay action is the one way to let the robots ahead "
            "pass the gap first."
        ),
        cite_for=(
            "Queueing through a bottleneck among teammates that do not make "
            "room: when to wait as well as where to go."
        ),
        fields={
            **_UNASSISTED,
            "map": "doorway",
            "observation": "paper+goal+obstacles",
            "action_set": "sectors+stay",
        },
        setups=("10x3",),
        train_frames=300_000,
        candidate=True,
    ),
    Task(
        name="unassisted-pillars-stay",
        title="UnassistedPillarsStay",
        rung=13,
        summary="The pillars map, a swarm that ignores the learner, a stay action.",
        tests=(
            "The pillars map (24 pillars between starts and goals) with the "
            "unassisted swarm and the stay action of unassisted-stay; the "
            "goal and each sector's nearest obstacle in the observation. The "
            "learner keeps with a group that splits around pillars and does "
            "not avoid it, without touching a pillar (outcome obstacle)."
        ),
        cite_for=("Cohesion in clutter without help from the teammates."),
        fields={
            **_UNASSISTED,
            "map": "pillars",
            "observation": "paper+goal+obstacles",
            "action_set": "sectors+stay",
        },
        setups=("10x3",),
        train_frames=300_000,
        candidate=True,
    ),
)


def load_scores() -> dict[str, Any]:
    """The stored results file (``{"meta": ..., "tasks": ...}``), or empty."""
    path = resources.files("segswarm").joinpath(SCORES_FILE)
    if not path.is_file():
        return {}
    data: dict[str, Any] = json.loads(path.read_text(encoding="utf-8"))
    return data


def _with_scores(tasks: tuple[Task, ...], stored: Mapping[str, Any]) -> dict[str, Task]:
    meta = stored.get("meta", {})
    measured = (
        f"{meta.get('episodes')} episodes per setup, seeds {meta.get('seed')}+, "
        f"segswarm {meta.get('version')}: {meta.get('note', '')}".strip()
        if meta
        else ""
    )
    out = {}
    for task in tasks:
        cells = stored.get("tasks", {}).get(task.name, {})
        scores = {setup: Score(**cell) for setup, cell in cells.items()}
        out[task.name] = Task(
            **{
                **{f: getattr(task, f) for f in task.__dataclass_fields__},
                "scores": scores,
                "measured": measured if scores else "",
            }
        )
    return out


#: Every task, by name, in ladder order, with the stored floors and ceilings.
TASKS: dict[str, Task] = _with_scores(_DEFINITIONS, load_scores())


def get_task(name: str) -> Task:
    """The task registered under ``name`` (a ValueError naming the valid ones)."""
    if name not in TASKS:
        raise ValueError(f"task must be one of {tuple(TASKS)}: got {name!r}")
    return TASKS[name]


def task_config(name: str, split: str = "train", **overrides: Any) -> SegregationConfig:
    """The config of task ``name`` (its first setup), with ``overrides``."""
    return get_task(name).config(split, **overrides)


__all__ = [
    "SPLITS",
    "TASKS",
    "Score",
    "Task",
    "get_task",
    "load_scores",
    "normalised_score",
    "parse_setup",
    "task_config",
]
