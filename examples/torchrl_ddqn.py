"""torchrl: Double DQN for one learner of segswarm, end to end in one page.

    python examples/torchrl_ddqn.py --frames 30000 --groups 2 --robots-per-group 5

The single-learner Gymnasium env wrapped by torchrl's ``GymWrapper``; a
``QValueActor`` explored epsilon-greedily by ``EGreedyModule``; a ``Collector``;
a uniform ``ReplayBuffer``; ``DQNLoss(double_dqn=True)`` with a soft-updated
target network; then a greedy evaluation on fresh seeds. ``baselines/learners/ddqn.py``
is the full version (logging, checkpoints, every hyper-parameter).
"""

from __future__ import annotations

import gymnasium
import torch
from _common import parser  # examples/ is on sys.path when a script runs
from tensordict.nn import TensorDictSequential
from torchrl.collectors import Collector
from torchrl.data import LazyTensorStorage, ReplayBuffer
from torchrl.envs import GymWrapper
from torchrl.modules import MLP, EGreedyModule, QValueActor
from torchrl.objectives import DQNLoss, SoftUpdate

import segswarm  # registers segswarm/Segregation-v1
from segswarm import OUTCOMES


def main(argv: list[str] | None = None) -> dict[str, float]:
    """Train, then evaluate greedily; return the success rate and updates."""
    p = parser(__doc__.splitlines()[0])
    p.add_argument("--frames", type=int, default=30_000, help="training frames")
    p.add_argument("--episodes", type=int, default=20, help="evaluation episodes")
    args = p.parse_args(argv)
    torch.manual_seed(args.seed)
    size = {"n_groups": args.groups, "robots_per_group": args.robots_per_group}
    size["max_steps"] = args.max_steps
    env = GymWrapper(gymnasium.make(segswarm.ENV_ID, **size))
    env.set_seed(args.seed)
    spec = env.action_spec
    obs_size = env.observation_spec["observation"].shape[-1]
    qnet = MLP(in_features=obs_size, out_features=spec.shape[-1], num_cells=[64, 64])
    actor = QValueActor(qnet, in_keys=["observation"], spec=spec)
    greedy = EGreedyModule(spec, eps_end=0.05, annealing_num_steps=args.frames // 2)
    explore = TensorDictSequential(actor, greedy)
    collector = Collector(env, explore, frames_per_batch=200, total_frames=args.frames,
                          auto_register_policy_transforms=False)  # fmt: skip
    buffer = ReplayBuffer(storage=LazyTensorStorage(50_000), batch_size=128)
    loss = DQNLoss(actor, double_dqn=True, delay_value=True, action_space=spec)
    loss.make_value_estimator(gamma=0.99)
    target = SoftUpdate(loss, eps=0.99)  # target <- 0.99 target + 0.01 online
    optim, updates = torch.optim.Adam(loss.parameters(), lr=1e-3), 0
    for batch in collector:
        buffer.extend(batch.reshape(-1))
        greedy.step(batch.numel())
        for _ in range(10 if len(buffer) >= min(1000, args.frames // 2) else 0):
            value = loss(buffer.sample())["loss"]
            optim.zero_grad()
            value.backward()
            optim.step()
            target.step()
            updates += 1
    collector.shutdown()
    # Greedy evaluation on the plain Gymnasium env, on seeds training never saw.
    ev, outcomes = gymnasium.make(segswarm.ENV_ID, **size), []
    for k in range(args.episodes):
        obs, info = ev.reset(seed=10_000 + k)
        done = False
        while not done:
            with torch.no_grad():
                action = int(qnet(torch.as_tensor(obs)).argmax())
            obs, _, term, trunc, info = ev.step(action)
            done = term or trunc
        outcomes.append(OUTCOMES[int(info["outcome"])])
    rate = outcomes.count("success") / len(outcomes)
    print(f"{args.frames} frames: greedy success {rate:.2f} over {len(outcomes)}")
    return {"success_rate": rate, "updates": updates, "episodes": len(outcomes)}


if __name__ == "__main__":
    main()
