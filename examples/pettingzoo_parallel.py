"""PettingZoo Parallel API: every learner acts at once, random actions.

    python examples/pettingzoo_parallel.py --groups 2 --robots-per-group 5 --learners 2

Runs one episode, prints each learner's return and outcome, and runs
PettingZoo's own ``parallel_api_test`` on a fresh env.
"""

from __future__ import annotations

import warnings

from _common import parser  # examples/ is on sys.path when a script runs

import segswarm
from segswarm import OUTCOMES

with warnings.catch_warnings():
    # Importing pettingzoo.test loads PettingZoo's classic games, which warn
    # about PettingZoo's old env creation API; segswarm does not use it.
    warnings.filterwarnings("ignore", "The old environment", DeprecationWarning)
    from pettingzoo.test import parallel_api_test


def main(argv: list[str] | None = None) -> dict[str, str]:
    """Play one episode; return each learner's outcome name."""
    p = parser(__doc__.splitlines()[0])
    p.add_argument("--learners", type=int, default=2, help="learning robots")
    args = p.parse_args(argv)
    fields = {
        "n_groups": args.groups,
        "robots_per_group": args.robots_per_group,
        "n_learners": args.learners,
        "max_steps": args.max_steps,
    }
    parallel_api_test(segswarm.parallel_env(**fields), num_cycles=20)

    env = segswarm.parallel_env(**fields)
    env.reset(seed=args.seed)
    for agent in env.agents:
        env.action_space(agent).seed(args.seed + env.possible_agents.index(agent))
    returns = dict.fromkeys(env.possible_agents, 0.0)
    outcomes: dict[str, str] = {}
    while env.agents:
        actions = {a: env.action_space(a).sample() for a in env.agents}
        _obs, rewards, terminations, truncations, infos = env.step(actions)
        for agent, reward in rewards.items():
            returns[agent] += float(reward)
            if terminations[agent] or truncations[agent]:
                outcomes[agent] = OUTCOMES[int(infos[agent]["outcome"])]
    env.close()
    for agent in env.possible_agents:
        print(f"{agent}: return {returns[agent]:+.3f}, outcome {outcomes[agent]}")
    return outcomes


if __name__ == "__main__":
    main()
