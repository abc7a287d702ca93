"""DoubleDQNLoss computes torchrl's DQNLoss(double_dqn=True), bit for bit."""

import copy

import pytest

torch = pytest.importorskip("torch")
pytest.importorskip("torchrl")

from tensordict import TensorDict  # noqa: E402 - after the importorskip
from torchrl.data import Categorical  # noqa: E402
from torchrl.modules import QValueActor  # noqa: E402
from torchrl.objectives import DQNLoss, HardUpdate, SoftUpdate  # noqa: E402

import baselines.learners.ddqn as ddqn  # noqa: E402
from baselines.learners.ddqn import DDQNConfig, train  # noqa: E402
from baselines.learners.ddqn_loss import DoubleDQNLoss, loss_tensors  # noqa: E402
from baselines.learners.nets import build_qnet  # noqa: E402

OBS, ACTIONS = 16, 9


def _pair(loss_function="smooth_l1", gamma=0.97, seed=0):
    """The same network under both losses (two copies: the updates mutate them)."""
    torch.manual_seed(seed)
    spec = Categorical(ACTIONS, dtype=torch.int64)
    qnet = build_qnet(OBS, ACTIONS, (32, 32), "symlog")
    ref_net = copy.deepcopy(qnet)
    ours = DoubleDQNLoss(
        QValueActor(qnet, in_keys=["observation"], spec=spec),
        qnet,
        loss_function,
        gamma,
    )
    ref = DQNLoss(
        QValueActor(ref_net, in_keys=["observation"], spec=spec),
        loss_function=loss_function,
        double_dqn=True,
        delay_value=True,
        action_space=spec,
    )
    ref.make_value_estimator(gamma=gamma)
    return ours, ref


def _batch(n=48, seed=1):
    g = torch.Generator().manual_seed(seed)
    return TensorDict(
        {
            "observation": torch.randn(n, OBS, generator=g) * 3,
            "action": torch.randint(0, ACTIONS, (n,), generator=g),
            ("next", "observation"): torch.randn(n, OBS, generator=g) * 3,
            ("next", "reward"): torch.randn(n, 1, generator=g),
            ("next", "terminated"): torch.rand(n, 1, generator=g) < 0.3,
            ("next", "done"): torch.rand(n, 1, generator=g) < 0.3,
        },
        batch_size=[n],
    )


def _grads(module):
    return [p.grad.clone() for p in module.parameters()]


@pytest.mark.parametrize("loss_function", ["smooth_l1", "l2", "l1"])
def test_loss_and_gradients_are_dqnloss_bit_for_bit(loss_function):
    ours, ref = _pair(loss_function)
    assert [p.shape for p in ours.parameters()] == [p.shape for p in ref.parameters()]
    for seed in range(4):
        batch = _batch(seed=seed)
        ours.zero_grad()
        ref.zero_grad()
        a = ours(batch.clone())["loss"]
        b = ref(batch.clone())["loss"]
        a.backward()
        b.backward()
        assert torch.equal(a, b), (a.item(), b.item())
        for ga, gb in zip(_grads(ours), _grads(ref), strict=True):
            assert torch.equal(ga, gb)


@pytest.mark.parametrize("kind", ["hard", "soft"])
def test_target_network_follows_torchrl_updaters_like_dqnloss(kind):
    ours, ref = _pair()
    make = (
        (lambda m: HardUpdate(m, value_network_update_interval=2))
        if kind == "hard"
        else (lambda m: SoftUpdate(m, eps=0.9))
    )
    updaters = make(ours), make(ref)
    opts = [torch.optim.Adam(m.parameters(), lr=1e-2) for m in (ours, ref)]
    losses = []
    for step in range(7):  # the last step moves the online network only
        batch = _batch(seed=10 + step)
        row = []
        for module, opt, updater in zip((ours, ref), opts, updaters, strict=True):
            opt.zero_grad()
            loss = module(batch.clone())["loss"]
            loss.backward()
            opt.step()
            updater.step()
            row.append(loss.detach())
        losses.append(row)
    # The same losses at every step means the same targets: the target
    # network moved exactly as DQNLoss's did.
    for a, b in losses:
        assert torch.equal(a, b)
    for a, b in zip(
        ours.target_value_network_params.values(True, True),
        ref.target_value_network_params.values(True, True),
        strict=True,
    ):
        assert torch.equal(a, b)
    # And it is not the online network (the updates are delayed).
    online = list(ours.value_network_params.values(True, True))
    target = list(ours.target_value_network_params.values(True, True))
    assert any(not torch.equal(a, b) for a, b in zip(online, target, strict=True))


def test_ties_go_to_the_first_action_as_torchrl_breaks_them():
    ours, ref = _pair()
    # A network whose Q-values tie everywhere: every next action is action 0.
    for m in (ours, ref):
        for p in m.parameters():
            torch.nn.init.zeros_(p)
    batch = _batch()
    assert torch.equal(ours(batch.clone())["loss"], ref(batch.clone())["loss"])


class _TorchrlLoss(DQNLoss):
    """torchrl's own DQNLoss behind DoubleDQNLoss's constructor and .loss()."""

    def __init__(self, actor, qnet, loss_function, gamma):
        super().__init__(
            actor,
            loss_function=loss_function,
            double_dqn=True,
            delay_value=True,
            action_space=actor.spec,
        )
        self.make_value_estimator(gamma=gamma)

    def loss(self, obs, action, next_obs, reward, terminated):
        n = obs.shape[0]
        td = TensorDict(
            {
                "observation": obs,
                "action": action,
                ("next", "observation"): next_obs,
                ("next", "reward"): reward,
                ("next", "terminated"): terminated,
                ("next", "done"): terminated,
            },
            batch_size=[n],
        )
        return self(td)["loss"]


def test_training_gives_the_weights_of_training_with_dqnloss(monkeypatch):
    cfg = DDQNConfig(
        setup="5x1",
        seed=4,
        total_frames=500,
        worlds=5,
        init_random_frames=100,
        frames_per_batch=50,
        updates_per_frame=0.1,
        batch_size=32,
        hard_update_interval=5,
        eval_episodes=0,
        progress=False,
        tensorboard=False,
    )
    ours = train(cfg)
    monkeypatch.setattr(ddqn, "DoubleDQNLoss", _TorchrlLoss)
    theirs = train(cfg)
    assert ours["updates"] == theirs["updates"] > 0
    for k, v in ours["state_dict"].items():
        assert torch.equal(v, theirs["state_dict"][k]), k


def test_loss_tensors_reads_the_sampled_keys():
    batch = _batch(n=5)
    obs, action, next_obs, reward, terminated = loss_tensors(batch)
    assert torch.equal(obs, batch["observation"])
    assert torch.equal(action, batch["action"])
    assert torch.equal(next_obs, batch["next", "observation"])
    assert torch.equal(reward, batch["next", "reward"])
    assert torch.equal(terminated, batch["next", "terminated"])


def test_target_network_stays_bound_after_a_cast():
    # .double() (or .to(device)) gives the target parameters new tensors: the
    # target network must use them, and the updaters must still reach it.
    ours, ref = _pair()
    ours, ref = ours.double(), ref.double()
    for m in (ours, ref):
        for p in m.parameters():
            with torch.no_grad():
                p.add_(0.05)  # online moves away from the target
    batch = _batch().apply(lambda t: t.double() if t.is_floating_point() else t)
    assert torch.equal(ours(batch.clone())["loss"], ref(batch.clone())["loss"])
    HardUpdate(ours, value_network_update_interval=1).step()
    HardUpdate(ref, value_network_update_interval=1).step()
    assert torch.equal(ours(batch.clone())["loss"], ref(batch.clone())["loss"])
    target = ours._nets[1]
    assert all(p.dtype == torch.float64 for p in target.parameters())


def test_a_qnet_outside_the_actor_is_refused():
    actor = QValueActor(
        build_qnet(OBS, ACTIONS, (8,), "symlog"),
        in_keys=["observation"],
        spec=Categorical(ACTIONS, dtype=torch.int64),
    )
    with pytest.raises(ValueError, match="qnet must be a module of actor"):
        DoubleDQNLoss(actor, build_qnet(OBS, ACTIONS, (8,), "symlog"), "l2", 0.9)
