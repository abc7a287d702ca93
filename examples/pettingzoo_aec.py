"""PettingZoo AEC API: learners act in turn (``segswarm.env()`` = parallel_to_aec).

    python examples/pettingzoo_aec.py --learners 2

The swarm's physics steps once per full round of learner actions. Also runs
PettingZoo's ``api_test`` on a fresh AEC env.
"""

from __future__ import annotations

import warnings

from _common import parser  # examples/ is on sys.path when a script runs

import segswarm

with warnings.catch_warnings():
    # Importing pettingzoo.test loads PettingZoo's classic games, which warn
    # about PettingZoo's old env creation API; segswarm does not use it.
    warnings.filterwarnings("ignore", "The old environment", DeprecationWarning)
    from pettingzoo.test import api_test


def main(argv: list[str] | None = None) -> int:
    """Play one episode with the agent iterator; return the number of turns."""
    p = parser(__doc__.splitlines()[0])
    p.add_argument("--learners", type=int, default=2, help="learning robots")
    args = p.parse_args(argv)
    fields = {
        "n_groups": args.groups,
        "robots_per_group": args.robots_per_group,
        "n_learners": args.learners,
        "max_steps": args.max_steps,
    }
    api_test(segswarm.env(**fields), num_cycles=20)

    env = segswarm.env(**fields)
    env.reset(seed=args.seed)
    turns = 0
    for agent in env.agent_iter():
        _observation, _reward, termination, truncation, _info = env.last()
        # A finished agent must be stepped with None once, to leave env.agents.
        action = None if termination or truncation else env.action_space(agent).sample()
        env.step(action)
        turns += 1
    env.close()
    print(f"{turns} turns")
    return turns


if __name__ == "__main__":
    main()
