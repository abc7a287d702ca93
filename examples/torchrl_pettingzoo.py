"""torchrl: wrap the ParallelEnv with ``PettingZooWrapper`` and check its specs.

    python examples/torchrl_pettingzoo.py --learners 2

``use_mask=True`` because learners leave ``env.agents`` when they finish;
``done_on_any=False`` so the episode goes on until every learner is done;
``return_state=True`` adds the global ``state()`` for centralised critics.
``--finished-agents stay`` keeps a fixed agent count instead: a finished learner
stays, frozen, and ``("learner", "info", "active")`` says which ones still act.
Needs the ``train`` extra (torch, torchrl).
"""

from __future__ import annotations

from _common import parser  # examples/ is on sys.path when a script runs
from torchrl.envs.libs.pettingzoo import PettingZooWrapper
from torchrl.envs.utils import check_env_specs

import segswarm


def make_env(
    groups: int, robots: int, learners: int, max_steps: int, finished: str = "leave"
) -> object:
    """The segswarm ParallelEnv as a torchrl env (one group "learner")."""
    return PettingZooWrapper(
        segswarm.parallel_env(
            n_groups=groups,
            robots_per_group=robots,
            n_learners=learners,
            max_steps=max_steps,
            finished_agents=finished,
        ),
        use_mask=True,
        done_on_any=False,
        return_state=True,
        categorical_actions=True,
    )


def main(argv: list[str] | None = None) -> object:
    """Check the specs, then roll out random actions; return the rollout."""
    p = parser(__doc__.splitlines()[0])
    p.add_argument("--learners", type=int, default=2, help="learning robots")
    p.add_argument("--steps", type=int, default=20, help="rollout length")
    p.add_argument(
        "--finished-agents",
        default="leave",
        choices=("leave", "stay"),
        help="what a finished learner becomes",
    )
    args = p.parse_args(argv)
    env = make_env(
        args.groups,
        args.robots_per_group,
        args.learners,
        args.max_steps,
        args.finished_agents,
    )
    check_env_specs(env, seed=args.seed)
    rollout = env.rollout(args.steps)
    print(rollout)
    print("reward per step:", rollout["next", "learner", "reward"].sum(-2).squeeze(-1))
    env.close()
    return rollout


if __name__ == "__main__":
    main()
