"""The task-suite study's presets: which cells, how many repetitions, which learners.

A :class:`SuitePreset` fixes a study (:mod:`baselines.studies.suite.study`): its
(task, setup) cells, the repetitions and test episodes, the learners and their
budgets, the floor family and the ceilings. :data:`SUITE_PRESETS` holds the
named ones, and :data:`STANDARD` the four that together cover every task of
the ladder once - the standard suite.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from baselines.common import Setup
from baselines.learners import get_learner
from baselines.scoring.heuristics import HEURISTICS, applicable
from segswarm.tasks import get_task

LEARNER = "ddqn"
#: The learners a suite preset can train (``SuitePreset.learners``).
LEARNERS = ("ddqn", "ppo")
CEILINGS = ("ceiling", "ceiling_discrete")


@dataclass(frozen=True)
class SuitePreset:
    """A suite study: cells, repetitions, episodes, the learner's budget.

    Attributes:
        name: Preset name (part of every row's key).
        cells: (task, setup) pairs; a learner is trained and tested on each.
        repetitions: Independent trainings per cell (>= 10 for claims).
        episodes: Test episodes per (cell, split, repetition, policy).
        frames: Training frames per task (absent: the task's
            ``train_frames``); a learner's ``total_frames`` setting wins
            over both.
        learners: The learners trained (registered one-seat learners,
            :func:`baselines.learners.get_learner`); none in a floors preset
            (:func:`baselines.studies.suite.floors.floors_preset`).
        heuristics: The floor family (those applicable to a task's action set
            and observation are run).
        ceilings: ``ceiling`` (commanded) and/or ``ceiling_discrete``.
        settings: Each learner's config overrides, under its registry entry's
            ``settings`` key (:mod:`baselines.learners`; ``ddqn``: fields of
            :class:`~baselines.learners.ddqn.DDQNConfig`, ``ppo``: of
            :class:`~baselines.learners.ppo.MARLPPOConfig`).
        seed: Base seed of the whole grid.
    """

    name: str
    cells: tuple[tuple[str, str], ...]
    repetitions: int
    episodes: int
    frames: dict[str, int] = field(default_factory=dict)
    heuristics: tuple[str, ...] = HEURISTICS
    ceilings: tuple[str, ...] = ("ceiling",)
    settings: Mapping[str, Mapping[str, Any]] = field(default_factory=dict)
    learners: tuple[str, ...] = (LEARNER,)
    seed: int = 0

    def __post_init__(self) -> None:
        """Validate the cells (tasks and setups) and the counts, naming the field."""
        for task, setup in self.cells:
            get_task(task)
            Setup.parse(setup)
        for name in ("repetitions", "episodes"):
            if getattr(self, name) < 1:
                raise ValueError(f"{name} must be >= 1: got {getattr(self, name)}")
        for h in self.heuristics:
            if h not in HEURISTICS:
                raise ValueError(f"heuristics: {h!r} is not one of {HEURISTICS}")
        for c in self.ceilings:
            if c not in CEILINGS:
                raise ValueError(f"ceilings: {c!r} is not one of {CEILINGS}")
        if not (self.learners or self.heuristics or self.ceilings):
            raise ValueError(
                "a preset must run something: learners, heuristics or ceilings "
                "(a floors preset has no learners)"
            )
        for ln in self.learners:
            try:
                get_learner(ln, seats="one")
            except ValueError as err:
                raise ValueError(f"learners: {err}") from None

    @property
    def tasks(self) -> tuple[str, ...]:
        """The preset's tasks, in order of first appearance."""
        return tuple(dict.fromkeys(t for t, _ in self.cells))

    def setups(self, task: str) -> tuple[str, ...]:
        """The setups of ``task`` in this preset."""
        return tuple(s for t, s in self.cells if t == task)

    def policies(self, task: str) -> tuple[str, ...]:
        """The comparison policies run on ``task``: applicable heuristics, ceilings."""
        cfg = get_task(task).config("test")
        heur = tuple(
            h for h in self.heuristics if applicable(h, cfg.action_set, cfg.observation)
        )
        return (*heur, *self.ceilings)

    def overrides(self, learner: str) -> dict[str, Any]:
        """The config overrides of ``learner`` (its entry's ``settings`` key)."""
        return dict(self.settings.get(get_learner(learner).settings, {}))

    def total_frames(self, task: str, learner: str = LEARNER) -> int:
        """A learner's training frames on ``task``."""
        own = self.overrides(learner)
        if "total_frames" in own:
            return int(own["total_frames"])
        return int(self.frames.get(task, get_task(task).train_frames))


def splits(task: str) -> tuple[str, ...]:
    """The splits a task is scored on: ``test``, and ``train`` where they differ."""
    return ("test", "train") if get_task(task).test_fields else ("test",)


#: The learners' settings in every suite preset (evaluation during training off:
#: the study tests them afterwards).
_DDQN = {"eval_episodes": 0}
_PPO = {"eval_episodes": 0}


def _settings(**by_key: dict[str, Any]) -> dict[str, dict[str, Any]]:
    """Learner settings by settings key, the suite's defaults under each."""
    base = {"ddqn": _DDQN, "ppo": _PPO}
    return {k: {**base.get(k, {}), **v} for k, v in {**base, **by_key}.items()}


#: Double DQN's schedule in the standard presets: one evaluation at the end.
_STANDARD = _settings(ddqn={"eval_every": 100_000})


def _learner_ablation(
    base: SuitePreset,
    name: str,
    learner: str,
    cells: tuple[tuple[str, str], ...] | None = None,
    **fields: Any,
) -> SuitePreset:
    """``base``'s ``learner`` with ``fields`` changed, on ``cells`` of ``base``'s.

    Its training seeds and test episodes are those of ``base`` (neither depends
    on the preset's name), so repetition r pairs with ``base``'s repetition r
    (``python -m baselines ablation``). Learner only: the comparison
    policies of those episodes are already in ``base``.
    """
    return SuitePreset(
        name=name,
        cells=base.cells if cells is None else cells,
        repetitions=base.repetitions,
        episodes=base.episodes,
        frames=base.frames,
        heuristics=(),
        ceilings=(),
        learners=(learner,),
        seed=base.seed,
        settings={get_learner(learner).settings: {**base.overrides(learner), **fields}},
    )


SUITE_PRESETS: dict[str, SuitePreset] = {
    "suite-tiny": SuitePreset(  # for tests: seconds
        name="suite-tiny",
        cells=(("unassisted", "5x1"), ("ad-hoc", "5x2")),
        repetitions=2,
        episodes=2,
        heuristics=("random", "goal", "keeper"),
        settings=_settings(
            ddqn={
                "total_frames": 200,
                "worlds": 10,  # whole batches of 50 frames: exactly 200
                "init_random_frames": 100,
                "frames_per_batch": 50,
                "updates_per_frame": 0.02,
                "batch_size": 16,
            },
            ppo={
                "total_frames": 200,
                "worlds": 10,
                "frames_per_batch": 100,
                "epochs": 1,
                "minibatch_size": 32,
            },
        ),
        learners=LEARNERS,
    ),
    # The README's main job: both learners on the unassisted task at 5x2 (the
    # swarm ignores the learner; the floor is far below the ceiling), 3
    # repetitions - a demonstration of the protocol, too few repetitions for a
    # claim (the page says so). ~6 minutes on 2 idle cores (--workers 2;
    # 5 min 39 s measured).
    "suite-quick": SuitePreset(
        name="suite-quick",
        cells=(("unassisted", "5x2"),),
        repetitions=3,
        episodes=100,
        frames={"unassisted": 100_000},
        settings=_STANDARD,
        learners=LEARNERS,
    ),
    # ~1.5-2 hours on 2 cores (--workers 2): 20 learners, 10 x 200k frames on
    # paper 10x3 and 10 x 300k on unassisted 10x3 (5 M frames, ~60 min at
    # ~1,400 frames/s), and 200 test episodes of 7 policies per cell and
    # repetition (28,000 episodes; measured 0.34 s per paper 10x3 episode and
    # 0.12 s per unassisted one on a loaded machine: <= 55 min on 2 cores).
    "suite": SuitePreset(
        name="suite",
        cells=(("paper", "10x3"), ("unassisted", "10x3")),
        repetitions=10,
        episodes=200,
        frames={"paper": 200_000, "unassisted": 300_000},
        settings=_STANDARD,
        learners=LEARNERS,
    ),
    # The ad-hoc task, scored among held-out and among training teammates.
    "suite-adhoc": SuitePreset(
        name="suite-adhoc",
        cells=(("ad-hoc", "10x3"),),
        repetitions=10,
        episodes=200,
        settings=_STANDARD,
        learners=LEARNERS,
    ),
    # The two map tasks (obstacle observation, routes): ~2 x the suite preset's
    # time per repetition on 2 cores (longer episodes behind the doorway).
    "suite-maps": SuitePreset(
        name="suite-maps",
        cells=(("doorway", "10x3"), ("pillars", "10x3")),
        repetitions=10,
        episodes=200,
        settings=_STANDARD,
        learners=LEARNERS,
    ),
    # The four tasks the presets above leave out, each at one setup: with
    # suite, suite-adhoc and suite-maps every task of the ladder is covered
    # once (STANDARD). ~30 min per repetition on 2 idle cores (estimated from
    # the 200-episode floors' timings and the training speeds).
    "suite-rest": SuitePreset(
        name="suite-rest",
        cells=(
            ("no-goal", "10x3"),
            ("crowded", "25x8"),
            ("reciprocal", "10x3"),
            ("assisted", "10x3"),
        ),
        repetitions=10,
        episodes=200,
        settings=_STANDARD,
        learners=LEARNERS,
    ),
    # Every task at every one of its setups: for a cluster.
    "suite-full": SuitePreset(
        name="suite-full",
        cells=tuple(
            (t, s)
            for t in (
                "assisted",
                "reciprocal",
                "ad-hoc",
                "paper",
                "no-goal",
                "unassisted",
                "crowded",
                "doorway",
                "pillars",
            )
            for s in get_task(t).setups
        ),
        repetitions=10,
        episodes=200,
        ceilings=CEILINGS,
        settings=_STANDARD,
        learners=LEARNERS,
    ),
}


# Ablations of PPO on the paper task: the `suite` preset's PPO with one field
# changed: three times the entropy bonus, and 0.3 x the learning rate (3e-4,
# PPO's common default). The collapsed repetitions lose their entropy in the
# first quarter of training: three times the bonus early, falling linearly to
# none at the end.
SUITE_PRESETS.update(
    {
        name: _learner_ablation(
            SUITE_PRESETS["suite"], name, "ppo", (("paper", "10x3"),), **change
        )
        for name, change in {
            "ablation-ppo-entropy": {"entropy_coef": 0.03},
            "ablation-ppo-lr": {"lr": 3e-4},
            "ablation-ppo-entropy-decay": {
                "entropy_coef": 0.03,
                "entropy_coef_end": 0.0,
            },
        }.items()
    }
)

# Model selection for Double DQN on the maps, where its final weights test far
# below what it scored while it trained: a 20-episode evaluation every 25,000
# frames (12 per run; episodes of their own, apart from the test's), keeping
# the best evaluation's weights. Evaluating does not change the training (it
# draws none of its random numbers; tested), so repetition r is the
# `suite-maps` learner of repetition r with another network kept.
SUITE_PRESETS["ablation-ddqn-best"] = _learner_ablation(
    SUITE_PRESETS["suite-maps"],
    "ablation-ddqn-best",
    "ddqn",
    keep="best",
    eval_episodes=20,
    eval_every=25_000,
)


# PPO kickstarted from the task's stored searched rule (its actor fitted to
# 20,000 of the rule's steps, then 280,000 frames of PPO: the suite's 300,000
# in all): can reinforcement learning improve on the best simple rule when it
# starts there? Repetition r pairs with the suite's PPO and the floor's (test
# episodes depend on the task, setup and repetition only, so the candidate
# task unassisted-stay, outside the suite, pairs with its floor-search rows).
_KICKSTART_CELLS = (("unassisted", "10x3"), ("unassisted-stay", "10x3"))
_KICKSTART = {"kickstart": "prior", "kickstart_frames": 20_000, "total_frames": 280_000}
SUITE_PRESETS["kickstart-ppo"] = _learner_ablation(
    SUITE_PRESETS["suite"], "kickstart-ppo", "ppo", _KICKSTART_CELLS, **_KICKSTART
)


# Kickstarted PPO that keeps to the rule until its returns pull it away: the
# actor fitted to 20,000 of the rule's steps (Adam at 1e-3), a critic warm-up
# of 20,000 frames with the actor held, then PPO at lr 3e-4 with a small
# entropy bonus (0.001) and a cross-entropy to the rule's action on PPO's own
# states, weight 1 falling to 0 at the last frame (Schmitt et al. 2018's
# kickstarting loss). Settings chosen on one training run's own success curve
# (unassisted 10r×3g, training episodes only); 300,000 frames in all.
SUITE_PRESETS["kickstart-distill-ppo"] = _learner_ablation(
    SUITE_PRESETS["suite"],
    "kickstart-distill-ppo",
    "ppo",
    _KICKSTART_CELLS,
    **_KICKSTART,
    kickstart_lr=1e-3,
    lr=3e-4,
    entropy_coef=0.001,
    critic_warmup=20_000,
    kickstart_coef=1.0,
)


# The searched floor (the `rule-search` learner: CMA-ES over a memoryless rule
# family with the learners' interaction budget, the best of it and the
# hand-written heuristics kept on training episodes) on the tasks where a
# learner was said to beat the hand-written floor. Its training seeds differ
# from the learners' (another learner, another tag), its test episodes are
# theirs: repetition r pairs with the standard presets' repetition r.
SUITE_PRESETS["floor-search"] = SuitePreset(
    name="floor-search",
    cells=(
        ("paper", "10x3"),
        ("unassisted", "10x3"),
        ("no-goal", "10x3"),
        ("doorway", "10x3"),
        ("pillars", "10x3"),
        # candidate claim tasks the claim screen showed room on
        ("unassisted-stay", "10x3"),
        ("unassisted-stay", "10x8"),
        ("unassisted-pillars-stay", "10x3"),
    ),
    repetitions=10,
    episodes=200,
    frames=SUITE_PRESETS["suite"].frames,
    heuristics=(),
    ceilings=(),
    learners=("rule-search",),
)
# The same search with twice the budget on repetitions 0-2: the floor must
# not move much (a search that stopped early is not a floor).
SUITE_PRESETS["floor-search-x2"] = dataclasses.replace(
    SUITE_PRESETS["floor-search"],
    name="floor-search-x2",
    repetitions=3,
    frames={
        task: 2 * SUITE_PRESETS["floor-search"].total_frames(task, "rule-search")
        for task in SUITE_PRESETS["floor-search"].tasks
    },
)

# An observation-limited reference on the same cells and test episodes: the
# scripted policy imitated from the learner's own observation (DAgger, 4
# rounds, 100,000 labelled seat steps per run). What a memoryless policy can
# reach by matching the swarm; not a floor, not a budget-matched learner.
SUITE_PRESETS["reference-imitation"] = dataclasses.replace(
    SUITE_PRESETS["floor-search"],
    name="reference-imitation",
    frames={},
    learners=("imitation",),
    settings={"imitation": {"total_frames": 100_000}},
)

# The scripted policy snapped to the learner's actions, on the same cells and
# test episodes (repetitions 0-2): the reference in the learner's action set
# that says how much room a cell leaves above the floor.
SUITE_PRESETS["reference-snapped"] = dataclasses.replace(
    SUITE_PRESETS["floor-search"],
    name="reference-snapped",
    repetitions=3,
    frames={},
    learners=(),
    ceilings=("ceiling_discrete",),
)

#: The presets that together cover every task of the ladder once (one setup
#: each): the standard suite, whose results pages a paper cites.
STANDARD = ("suite", "suite-adhoc", "suite-maps", "suite-rest")

# The standard learners (Double DQN and PPO with the suite's settings, seeds
# and test episodes: neither depends on the preset's name) and the floor
# family on the candidate claim tasks, outside the standard suite: what the
# confirmatory page tests against the searched floor there.
SUITE_PRESETS["suite-candidates"] = SuitePreset(
    name="suite-candidates",
    cells=(("unassisted-stay", "10x3"), ("unassisted-pillars-stay", "10x3")),
    repetitions=10,
    episodes=200,
    settings=_STANDARD,
    learners=LEARNERS,
)

#: Presets whose learners are the standard ones (their rows are labelled
#: plainly, ``ppo``, on the confirmatory page).
STANDARD_LEARNERS = (*STANDARD, "suite-candidates")

#: The presets the confirmatory page reads learners from by default.
LEARNER_PRESETS = (
    *STANDARD_LEARNERS,
    "suite-candidates@greedy",
    "kickstart-ppo",
    "kickstart-ppo@greedy",
    "kickstart-distill-ppo",
    "kickstart-distill-ppo@greedy",
)

# A first look at candidate claim tasks (denser crowds, a stay action, a
# bottleneck, a swarm that does not react): one repetition, the searched floor
# at a third of a learner's budget, the imitation reference, every applicable
# heuristic and both scripted references, on 100 test episodes. Screening
# only: a task that shows room here is then measured as the floor-search
# preset measures the others (10 repetitions, a learner's full budget).
SUITE_PRESETS["claim-screen"] = SuitePreset(
    name="claim-screen",
    cells=(
        ("unassisted-stay", "10x3"),
        ("unassisted-doorway", "10x3"),
        ("unassisted", "10x8"),
        ("unassisted-stay", "10x8"),
        ("unassisted", "5x2"),
        # a second round: a stay action where queueing or crowds need waiting
        ("unassisted-doorway-stay", "10x3"),
        ("unassisted-pillars-stay", "10x3"),
        ("unassisted-stay", "20x3"),
    ),
    repetitions=1,
    episodes=100,
    ceilings=CEILINGS,
    learners=("rule-search", "imitation"),
    settings={
        "rule-search": {"total_frames": 100_000},
        "imitation": {"total_frames": 100_000},
    },
)
