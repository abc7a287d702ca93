"""The teammate zoo: scripted group behaviours for ad-hoc-teamwork tests.

Each member is a registered scripted policy (``scripted_policy=NAME``): FL-ORCA
and goal-seeking ORCA with other defaults, and the differential-potential swarm
(:mod:`segswarm.policies.potential`). A learner trained among the
:data:`TRAIN` teammates is scored among the held-out :data:`TEST` ones (the
``ad-hoc`` task of :mod:`segswarm.tasks`); the split puts whole rule families
(the paper's FL-ORCA rules, the potential field) and unseen perturbations on
the test side only. ``docs/tasks.md`` measures every member's swarm quality.

Every member's config is its base policy's config with other defaults, so its
parameters can still be changed through ``policy_params``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

from segswarm.policies.base import PolicyConfig
from segswarm.policies.florca import FLOrcaConfig, FLOrcaPolicy
from segswarm.policies.goal import GoalOrcaConfig, GoalOrcaPolicy
from segswarm.policies.potential import PotentialPolicy


@dataclass(frozen=True)
class FLOrcaPaperConfig(FLOrcaConfig):
    """FL-ORCA with the paper's rules: ``variant="paper"`` by default."""

    variant: str = "paper"


@dataclass(frozen=True)
class FLOrcaTightConfig(FLOrcaConfig):
    """FL-ORCA (segswarm rules) with a stronger pull to a smaller group core."""

    group_cohesion: float = 2.0
    cohesion_slack: float = 0.1
    alignment: float = 1.0


@dataclass(frozen=True)
class FLOrcaSlowConfig(FLOrcaConfig):
    """FL-ORCA (segswarm rules) preferring 70 % of the robots' speed."""

    speed_factor: float = 0.7


@dataclass(frozen=True)
class FLOrcaSwerveConfig(FLOrcaConfig):
    """FL-ORCA (segswarm rules) that reacts late and turns hard."""

    veer_angle: float = 75.0
    conflict_radius: float = 1.0
    repulsion_radius: float = 1.0
    repulsion: float = 3.0


@dataclass(frozen=True)
class FLOrcaLooseConfig(FLOrcaConfig):
    """FL-ORCA (segswarm rules): a weak, slack pull, little alignment, 85 % speed."""

    group_cohesion: float = 0.6
    cohesion_slack: float = 0.25
    alignment: float = 0.2
    speed_factor: float = 0.85


@dataclass(frozen=True)
class GoalOrcaFlockConfig(GoalOrcaConfig):
    """Goal-seeking ORCA with a pull to the own-group neighbours' mean."""

    cohesion: float = 2.0


class FLOrcaPaperPolicy(FLOrcaPolicy):
    """``fl-orca-paper``: FL-ORCA with the paper's rules."""

    name: ClassVar[str] = "fl-orca-paper"
    config_cls: ClassVar[type[PolicyConfig]] = FLOrcaPaperConfig

    def __init__(self, config: FLOrcaConfig | None = None) -> None:
        super().__init__(config or FLOrcaPaperConfig())


class FLOrcaTightPolicy(FLOrcaPolicy):
    """``fl-orca-tight``: :class:`FLOrcaTightConfig`."""

    name: ClassVar[str] = "fl-orca-tight"
    config_cls: ClassVar[type[PolicyConfig]] = FLOrcaTightConfig

    def __init__(self, config: FLOrcaConfig | None = None) -> None:
        super().__init__(config or FLOrcaTightConfig())


class FLOrcaSlowPolicy(FLOrcaPolicy):
    """``fl-orca-slow``: :class:`FLOrcaSlowConfig`."""

    name: ClassVar[str] = "fl-orca-slow"
    config_cls: ClassVar[type[PolicyConfig]] = FLOrcaSlowConfig

    def __init__(self, config: FLOrcaConfig | None = None) -> None:
        super().__init__(config or FLOrcaSlowConfig())


class FLOrcaSwervePolicy(FLOrcaPolicy):
    """``fl-orca-swerve``: :class:`FLOrcaSwerveConfig`."""

    name: ClassVar[str] = "fl-orca-swerve"
    config_cls: ClassVar[type[PolicyConfig]] = FLOrcaSwerveConfig

    def __init__(self, config: FLOrcaConfig | None = None) -> None:
        super().__init__(config or FLOrcaSwerveConfig())


class FLOrcaLoosePolicy(FLOrcaPolicy):
    """``fl-orca-loose``: :class:`FLOrcaLooseConfig`."""

    name: ClassVar[str] = "fl-orca-loose"
    config_cls: ClassVar[type[PolicyConfig]] = FLOrcaLooseConfig

    def __init__(self, config: FLOrcaConfig | None = None) -> None:
        super().__init__(config or FLOrcaLooseConfig())


class GoalOrcaFlockPolicy(GoalOrcaPolicy):
    """``goal-orca-flock``: :class:`GoalOrcaFlockConfig`."""

    name: ClassVar[str] = "goal-orca-flock"
    config_cls: ClassVar[type[PolicyConfig]] = GoalOrcaFlockConfig

    def __init__(self, config: GoalOrcaConfig | None = None) -> None:
        super().__init__(config or GoalOrcaFlockConfig())


#: Zoo member classes, by registered name (the default ``fl-orca`` is one too).
MEMBERS: tuple[Any, ...] = (
    FLOrcaPaperPolicy,
    FLOrcaTightPolicy,
    FLOrcaSlowPolicy,
    FLOrcaSwervePolicy,
    FLOrcaLoosePolicy,
    GoalOrcaFlockPolicy,
    PotentialPolicy,
)
#: Teammates a learner may train among.
TRAIN = ("fl-orca", "fl-orca-tight", "fl-orca-slow", "goal-orca-flock")
#: Held-out teammates it is scored among (none of them is in TRAIN).
TEST = ("fl-orca-paper", "fl-orca-swerve", "fl-orca-loose", "potential")

__all__ = [
    "MEMBERS",
    "TEST",
    "TRAIN",
    "FLOrcaLooseConfig",
    "FLOrcaPaperConfig",
    "FLOrcaSlowConfig",
    "FLOrcaSwerveConfig",
    "FLOrcaTightConfig",
    "GoalOrcaFlockConfig",
]
