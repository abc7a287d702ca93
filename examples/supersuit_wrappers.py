"""SuperSuit wrappers on the ParallelEnv, and a SuperSuit vector env.

    python examples/supersuit_wrappers.py

* ``frame_stack_v2`` (the last 3 observations, concatenated), ``clip_reward_v0``
  and ``dtype_v0`` wrap the PettingZoo ParallelEnv directly;
* ``pettingzoo_env_to_vec_env_v1`` + ``concat_vec_envs_v1`` turn learners x
  worlds into one Gymnasium-style vector env (parameter sharing).

Needs ``pip install supersuit``.
"""

from __future__ import annotations

import numpy as np
import supersuit as ss
from _common import parser  # examples/ is on sys.path when a script runs

import segswarm


def main(argv: list[str] | None = None) -> tuple[tuple[int, ...], tuple[int, ...]]:
    """Run both; return the stacked observation shape and the vector obs shape."""
    p = parser(__doc__.splitlines()[0])
    p.add_argument("--stack", type=int, default=3, help="frames to stack")
    p.add_argument("--copies", type=int, default=2, help="worlds in the vector env")
    args = p.parse_args(argv)
    fields = {
        "n_groups": args.groups,
        "robots_per_group": args.robots_per_group,
        "max_steps": args.max_steps,
    }
    env = ss.frame_stack_v2(segswarm.parallel_env(**fields), args.stack)
    env = ss.clip_reward_v0(env, lower_bound=-1, upper_bound=1)
    env = ss.dtype_v0(env, np.float32)
    obs, _ = env.reset(seed=args.seed)
    stacked = obs["learner_0"].shape
    assert stacked == env.observation_space("learner_0").shape
    while env.agents:
        env.step({a: env.action_space(a).sample() for a in env.agents})
    print(f"frame-stacked observation: {stacked}")

    vec = ss.pettingzoo_env_to_vec_env_v1(segswarm.parallel_env(**fields))
    vec = ss.concat_vec_envs_v1(vec, args.copies, num_cpus=0, base_class="gymnasium")
    obs, _ = vec.reset(seed=args.seed)
    for _ in range(10):
        obs, _rewards, _terminations, _truncations, _infos = vec.step(
            np.full(vec.num_envs, 8)  # 8 = straight to the goal
        )
    print(f"vector env: {vec.num_envs} learners, observations {obs.shape}")
    vec.close()
    return stacked, obs.shape


if __name__ == "__main__":
    main()
