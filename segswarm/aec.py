"""The AEC form of the task: PettingZoo's ``parallel_to_aec`` over the ParallelEnv.

``segswarm.env(...)`` builds it; registered as the AEC entry of every env id.
"""

from __future__ import annotations

from typing import Any

from pettingzoo.utils.conversions import parallel_to_aec_wrapper
from pettingzoo.utils.wrappers import OrderEnforcingWrapper

from segswarm.actions import parse_action
from segswarm.config import SegregationConfig
from segswarm.env import parallel_env


def env(
    config: SegregationConfig | None = None,
    *,
    render_mode: str | None = None,
    **fields: Any,
) -> Any:
    """The AEC form: PettingZoo's ``parallel_to_aec(parallel_env(...))``.

    Its wrapper is PettingZoo's, but for one thing: each action is checked at
    its agent's turn. ``finished_agents="stay"`` is parallel-only (PettingZoo's
    AEC conversion expects done agents to leave ``agents``), and the AEC form
    needs ``n_learners >= 1``.
    """
    par = parallel_env(config, render_mode=render_mode, **fields)
    if par.config.num_learners == 0:
        # PettingZoo's AEC conversion selects the next agent modulo the agent
        # count: with no agent there is no turn to take.
        raise ValueError(
            "n_learners must be >= 1 for the AEC form (an AEC game needs an agent "
            "to act): use segswarm.parallel_env(n_learners=0, ...) for a purely "
            "scripted swarm"
        )
    if par.config.finished_agents == "stay":
        raise ValueError(
            "finished_agents='stay' is for the parallel API only (PettingZoo's AEC "
            "conversion needs done agents to leave env.agents): use "
            "segswarm.parallel_env(...), or finished_agents='leave'"
        )
    return OrderEnforcingWrapper(_CheckedAEC(par))


class _CheckedAEC(parallel_to_aec_wrapper):
    """PettingZoo's ``parallel_to_aec`` wrapper, checking each action as given.

    The wrapper hands the actions to the ParallelEnv only once every agent has
    acted: an invalid action of an earlier agent would raise at the last one's
    turn and stay stored, so that every later step raised as well.
    """

    def step(self, action: Any) -> None:
        """Check the selected live agent's action, then take it."""
        agent = self.agent_selection
        if not (self.terminations[agent] or self.truncations[agent]):
            parse_action(agent, action, self.env.config.n_actions)
        super().step(action)


__all__ = ["env"]
