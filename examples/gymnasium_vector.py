"""Gymnasium single-learner view, batched two ways.

    python examples/gymnasium_vector.py --num-envs 4

* ``gymnasium.make_vec(..., vectorization_mode="vector_entry_point")`` builds
  segswarm's own batched env (:class:`segswarm.vector.SegregationVectorEnv`:
  one scripted-policy and one ORCA call for all worlds);
* ``gymnasium.vector.SyncVectorEnv`` of ``gymnasium.make`` envs, Gymnasium's
  generic loop over worlds, here in the same auto-reset mode (``SAME_STEP``: a
  finished world is reset inside the step that ended it).

With the same seeds and actions both give the same rewards, world by world.
"""

from __future__ import annotations

import gymnasium
import numpy as np
from _common import parser  # examples/ is on sys.path when a script runs

import segswarm


def run(venv: gymnasium.vector.VectorEnv, steps: int, seed: int) -> np.ndarray:
    """Step ``venv`` with random actions; return the summed reward per world."""
    venv.reset(seed=seed)
    venv.action_space.seed(seed)
    total = np.zeros(venv.num_envs)
    for _ in range(steps):
        _obs, rewards, _terminations, _truncations, _infos = venv.step(
            venv.action_space.sample()
        )
        total += rewards
    venv.close()
    return total


def main(argv: list[str] | None = None) -> dict[str, np.ndarray]:
    """Run both vector envs for ``--steps``; return their summed rewards."""
    p = parser(__doc__.splitlines()[0])
    p.add_argument("--num-envs", type=int, default=4, help="worlds per vector env")
    p.add_argument("--steps", type=int, default=30, help="vector steps")
    args = p.parse_args(argv)
    fields = {
        "n_groups": args.groups,
        "robots_per_group": args.robots_per_group,
        "max_steps": args.max_steps,
    }
    batched = gymnasium.make_vec(
        segswarm.ENV_ID,
        num_envs=args.num_envs,
        vectorization_mode="vector_entry_point",
        **fields,
    )
    sync = gymnasium.vector.SyncVectorEnv(
        [lambda: gymnasium.make(segswarm.ENV_ID, **fields)] * args.num_envs,
        autoreset_mode=gymnasium.vector.AutoresetMode.SAME_STEP,
    )
    out = {}
    for name, venv in (("make_vec", batched), ("SyncVectorEnv", sync)):
        print(f"{name}: {type(venv).__name__}, obs {venv.observation_space.shape}")
        out[name] = run(venv, args.steps, args.seed)
        print(f"  summed reward per world: {np.round(out[name], 3)}")
    return out


if __name__ == "__main__":
    main()
