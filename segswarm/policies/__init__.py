"""Scripted group policies: the robots a learner joins.

``POLICIES`` maps a ``scripted_policy`` name to its class; every class has a
``config_cls`` (a frozen dataclass of its parameters), ``reset(n)``,
``preferred(view)`` and ``avoid(view, pref)``. See :mod:`segswarm.policies.base`.
"""

from __future__ import annotations

from typing import Any

from segswarm.policies.base import PolicyConfig, ScriptedPolicy, SwarmView
from segswarm.policies.florca import FLOrcaConfig, FLOrcaPolicy
from segswarm.policies.goal import GoalOrcaConfig, GoalOrcaPolicy
from segswarm.policies.potential import PotentialConfig, PotentialPolicy
from segswarm.policies.zoo import MEMBERS

POLICIES: dict[str, Any] = {
    FLOrcaPolicy.name: FLOrcaPolicy,
    GoalOrcaPolicy.name: GoalOrcaPolicy,
    # The teammate zoo (segswarm.policies.zoo), potential field included.
    **{cls.name: cls for cls in MEMBERS},
}


def make_policy(name: str, config: PolicyConfig | None = None) -> ScriptedPolicy:
    """Instantiate the scripted policy registered under ``name``."""
    if name not in POLICIES:
        raise ValueError(
            f"scripted_policy must be one of {sorted(POLICIES)}: got {name!r}"
        )
    policy: ScriptedPolicy = POLICIES[name](config)
    return policy


__all__ = [
    "POLICIES",
    "FLOrcaConfig",
    "FLOrcaPolicy",
    "GoalOrcaConfig",
    "GoalOrcaPolicy",
    "PolicyConfig",
    "PotentialConfig",
    "PotentialPolicy",
    "ScriptedPolicy",
    "SwarmView",
    "make_policy",
]
