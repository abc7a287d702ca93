"""torchrl: independent Q-learning for k learners, over ``PettingZooWrapper``.

    python examples/torchrl_marl_iql.py --learners 2 --frames 20000

The ParallelEnv with ``finished_agents="stay"`` (a fixed agent count: a
finished learner stays, frozen) wrapped by ``PettingZooWrapper``; its agents
form the group ``"learner"``. One Q-network shared by every learner
(``MultiAgentMLP``, decentralised), ``QValueModule`` + ``EGreedyModule``, a
``Collector``, ``DQNLoss`` keyed to the group's entries. ``baselines/marl_value``
is the full version: it masks a finished learner's frozen steps out of the
loss (here they stay in, as terminal transitions of reward 0), and adds the VDN
and QMIX mixers.
"""

from __future__ import annotations

import torch
from _common import parser  # examples/ is on sys.path when a script runs
from tensordict.nn import TensorDictModule, TensorDictSequential
from torchrl.collectors import Collector
from torchrl.data import LazyTensorStorage, ReplayBuffer
from torchrl.envs.libs.pettingzoo import PettingZooWrapper
from torchrl.modules import EGreedyModule, MultiAgentMLP, QValueModule
from torchrl.objectives import DQNLoss, SoftUpdate

import segswarm

G = "learner"  # the wrapper's agent group


def main(argv: list[str] | None = None) -> dict[str, float]:
    """Train; return the updates made and the last batch's mean reward."""
    p = parser(__doc__.splitlines()[0])
    p.add_argument("--learners", type=int, default=2, help="learning robots")
    p.add_argument("--frames", type=int, default=20_000, help="training frames")
    args = p.parse_args(argv)
    torch.manual_seed(args.seed)
    base = segswarm.parallel_env(
        n_groups=args.groups,
        robots_per_group=args.robots_per_group,
        n_learners=args.learners,
        max_steps=args.max_steps,
        finished_agents="stay",
    )
    env = PettingZooWrapper(base, categorical_actions=True, done_on_any=False)
    env.set_seed(args.seed)
    spec = env.full_action_spec_unbatched
    net = MultiAgentMLP(
        n_agent_inputs=env.observation_spec[G, "observation"].shape[-1],
        n_agent_outputs=spec[G, "action"].space.n,
        n_agents=args.learners,
        centralised=False,
        share_params=True,
        depth=2,
        num_cells=64,
    )
    keys = {"action": (G, "action"), "action_value": (G, "action_value")}
    qnet = TensorDictSequential(
        TensorDictModule(
            net, in_keys=[(G, "observation")], out_keys=[keys["action_value"]]
        ),
        QValueModule(
            action_value_key=keys["action_value"],
            spec=spec,
            action_space=None,
            out_keys=[keys["action"], keys["action_value"], (G, "chosen")],
        ),
    )
    greedy = EGreedyModule(
        spec,
        eps_end=0.05,
        annealing_num_steps=args.frames // 2,
        action_key=keys["action"],
    )
    collector = Collector(
        env,
        TensorDictSequential(qnet, greedy),
        frames_per_batch=200,
        total_frames=args.frames,
        auto_register_policy_transforms=False,
    )
    buffer = ReplayBuffer(storage=LazyTensorStorage(20_000), batch_size=128)
    loss = DQNLoss(qnet, delay_value=True, double_dqn=True, action_space="categorical")
    loss.set_keys(
        **keys,
        value=(G, "chosen"),
        reward=(G, "reward"),
        done=(G, "done"),
        terminated=(G, "terminated"),
    )
    loss.make_value_estimator(gamma=0.99)
    target = SoftUpdate(loss, eps=0.99)
    optim = torch.optim.Adam(loss.parameters(), lr=1e-3)
    reward, updates = 0.0, 0
    for batch in collector:
        buffer.extend(batch.reshape(-1))
        greedy.step(batch.numel())
        reward = float(batch["next", G, "reward"].mean())
        for _ in range(10 if len(buffer) >= min(1000, args.frames // 2) else 0):
            value = loss(buffer.sample())["loss"]
            optim.zero_grad()
            value.backward()
            optim.step()
            target.step()
            updates += 1
    collector.shutdown()
    print(
        f"{args.frames} frames, {args.learners} learners: last mean reward {reward:.3f}"
    )
    return {"updates": updates, "last_reward": reward}


if __name__ == "__main__":
    main()
