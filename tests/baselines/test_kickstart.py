"""Kickstarting: the rule's own steps, an actor fitted to them, PPO started there."""

from __future__ import annotations

import numpy as np
import pytest

torch = pytest.importorskip("torch")
pytest.importorskip("torchrl")

from baselines.common import world_config  # noqa: E402
from baselines.learners.kickstart import fit_actor, rule_pairs, task_rule  # noqa: E402
from baselines.learners.nets import build_qnet, parse_hidden  # noqa: E402
from baselines.learners.ppo import MARLPPOConfig, train  # noqa: E402
from baselines.scoring.rules import start_vector  # noqa: E402
from baselines.scoring.search import TRAIN_SEEDS  # noqa: E402

WORLD = world_config({"task": "unassisted", "robots_per_group": 5, "n_groups": 2})


def test_the_pairs_are_the_rules_own_actions_on_the_states_it_visits():
    rule = task_rule("unassisted", WORLD)
    assert np.array_equal(rule.params, start_vector("unassisted", "prior"))
    obs, act = rule_pairs(rule, WORLD, 700, seed=3, worlds=4)
    assert obs.shape == (700, WORLD.obs_size) and act.shape == (700,)
    # every label is what the rule does in that observation (recomputed here)
    assert np.array_equal(rule.act(obs), act)
    # the worlds moved: not one state repeated 700 times
    assert len(np.unique(obs, axis=0)) > 50
    # the same seed gives the same pairs; another seed other ones
    again = rule_pairs(rule, WORLD, 700, seed=3, worlds=4)
    assert np.array_equal(again[0], obs) and np.array_equal(again[1], act)
    other = rule_pairs(rule, WORLD, 700, seed=4, worlds=4)
    assert not np.array_equal(other[0], obs)


def test_pairs_need_one_learner_and_a_positive_count():
    rule = task_rule("unassisted", WORLD)
    two = world_config({"task": "unassisted", "n_learners": 2})
    with pytest.raises(ValueError, match="one learner per world"):
        rule_pairs(rule, two, 10, seed=0)
    with pytest.raises(ValueError, match="steps"):
        rule_pairs(rule, WORLD, 0, seed=0)


def test_the_fitted_actor_acts_as_the_rule_on_its_states():
    rule = task_rule("unassisted", WORLD)
    obs, act = rule_pairs(rule, WORLD, 3000, seed=0, worlds=8)
    torch.manual_seed(0)
    actor = build_qnet(WORLD.obs_size, WORLD.n_actions, parse_hidden("64,64"), "symlog")
    with torch.no_grad():
        before = float((actor(torch.as_tensor(obs)).argmax(1).numpy() == act).mean())
    agreement = fit_actor(
        actor,
        obs,
        act,
        epochs=15,
        batch_size=256,
        lr=1e-3,
        generator=torch.Generator().manual_seed(0),
    )
    with torch.no_grad():
        greedy = actor(torch.as_tensor(obs)).argmax(1).numpy()
    assert agreement == pytest.approx(float((greedy == act).mean()))
    assert agreement > 0.85 > before + 0.3


def test_a_kickstarted_ppo_counts_the_rules_steps_and_checks_its_options():
    with pytest.raises(ValueError, match="kickstart"):
        MARLPPOConfig(kickstart="mine", task="unassisted")
    with pytest.raises(ValueError, match="set task"):
        MARLPPOConfig(kickstart="prior")
    # a task with no stored rule: not the family's defaults in disguise
    with pytest.raises(
        ValueError, match="no searched rule is stored for task 'ad-hoc'"
    ):
        MARLPPOConfig(kickstart="prior", task="ad-hoc", team="5x2/k1/random")
    with pytest.raises(ValueError, match="one learner per world"):
        MARLPPOConfig(kickstart="prior", task="unassisted", team="5x2/k2/random")
    cfg = MARLPPOConfig(
        algo="ippo",
        team="5x2/k1/random",
        task="unassisted",
        kickstart="prior",
        kickstart_frames=600,
        kickstart_epochs=3,
        total_frames=200,
        frames_per_batch=200,
        worlds=4,
        epochs=1,
        eval_episodes=0,
        seed=2,
    )
    ckpt = train(cfg)
    assert ckpt["kickstart_frames"] == 600
    assert ckpt["frames"] == 600 + 200
    assert 0.0 <= ckpt["kickstart_agreement"] <= 1.0
    assert ckpt["kickstart_rule"] == start_vector("unassisted", "prior").tolist()
    # and it is deterministic
    again = train(cfg)
    for k, v in ckpt["state_dict"].items():
        assert torch.equal(v, again["state_dict"][k])
    assert TRAIN_SEEDS > 10**9  # its episodes are apart from every test seed


def test_a_kickstart_only_rule_leaves_the_search_start_alone():
    import json

    from baselines.scoring.rules import DEFAULTS, STARTS_FILE, kickstart_rule

    stored = json.loads(STARTS_FILE.read_text())
    only = set(stored["kickstart"]) - set(stored["tasks"])
    assert only, "a kickstart-only rule is stored"
    for task in only:
        # the floor searches of such a task started from the defaults: still so
        np.testing.assert_array_equal(start_vector(task, "prior"), DEFAULTS)
        np.testing.assert_array_equal(
            kickstart_rule(task), stored["kickstart"][task]["vector"]
        )
        rule = task_rule(
            task, world_config({"task": task, "robots_per_group": 10, "n_groups": 3})
        )
        assert rule.params.shape == (len(DEFAULTS),)
    # where the search has a prior, kickstarting starts from that one
    for task in stored["tasks"]:
        np.testing.assert_array_equal(kickstart_rule(task), start_vector(task, "prior"))
    assert kickstart_rule("assisted") is None


def _loss_batch(n: int = 32, d: int = 16, a: int = 9, seed: int = 0) -> dict:
    g = torch.Generator().manual_seed(seed)
    return {
        "obs": torch.rand(n, d, generator=g) * 4,
        "action": torch.randint(0, a, (n,), generator=g),
        "logp": -torch.rand(n, generator=g) - 1.5,
        "adv": torch.randn(n, generator=g),
        "ret": torch.randn(n, generator=g),
        "critic_in": torch.rand(n, d, generator=g) * 4,
        "rule": torch.randint(0, a, (n,), generator=g),
    }


def test_the_distillation_term_is_the_cross_entropy_to_the_rule_by_hand():
    from baselines.learners.ppo_loss import Critic, distill_weight, ppo_loss

    torch.manual_seed(0)
    actor = build_qnet(16, 9, parse_hidden("8"), "symlog")
    critic = Critic(16, 0, parse_hidden("8"), central=False)
    cfg = MARLPPOConfig(team="5x2/k1/random", task="unassisted", kickstart="prior")
    batch = _loss_batch()
    plain, _ = ppo_loss(actor, critic, batch, cfg, 0.01)
    with_d, stats = ppo_loss(actor, critic, batch, cfg, 0.01, distill=0.7)
    logits = actor(batch["obs"])
    # -log softmax at the rule's action, averaged: the cross-entropy by hand
    logp = logits - torch.logsumexp(logits, dim=1, keepdim=True)
    by_hand = -logp[torch.arange(32), batch["rule"]].mean()
    assert float((with_d - plain).detach()) == pytest.approx(
        0.7 * float(by_hand), rel=1e-5
    )
    assert stats["train/distill_loss"] == pytest.approx(float(by_hand), rel=1e-5)
    # the weight falls on a straight line to 0 at the last frame
    cfg.kickstart_coef = 2.0
    assert distill_weight(cfg, 0, 100) == 2.0
    assert distill_weight(cfg, 25, 100) == pytest.approx(1.5)
    assert distill_weight(cfg, 100, 100) == 0.0
    cfg.kickstart_coef = 0.0
    assert distill_weight(cfg, 10, 100) == 0.0


def test_while_the_critic_warms_up_the_actor_gets_no_gradient():
    from baselines.learners.ppo_loss import Critic, ppo_loss

    torch.manual_seed(1)
    actor = build_qnet(16, 9, parse_hidden("8"), "symlog")
    critic = Critic(16, 0, parse_hidden("8"), central=False)
    cfg = MARLPPOConfig(team="5x2/k1/random")
    loss, _ = ppo_loss(actor, critic, _loss_batch(), cfg, 0.01, 1.0, actor_on=False)
    loss.backward()
    assert all(p.grad is None or not p.grad.any() for p in actor.parameters())
    assert any(p.grad is not None and p.grad.any() for p in critic.parameters())
    value = critic.net(_loss_batch()["critic_in"]).squeeze(-1)
    mse = torch.nn.functional.mse_loss(value, _loss_batch()["ret"])
    assert float(loss) == pytest.approx(cfg.value_coef * float(mse), rel=1e-6)


def test_distillation_and_warmup_options_are_checked_and_run():
    with pytest.raises(ValueError, match="kickstart_coef"):
        MARLPPOConfig(kickstart_coef=0.5)  # no rule to distil
    with pytest.raises(ValueError, match="kickstart_coef"):
        MARLPPOConfig(
            kickstart="prior",
            task="unassisted",
            kickstart_coef=-1.0,
            team="5x2/k1/random",
        )
    with pytest.raises(ValueError, match="kickstart_lr"):
        MARLPPOConfig(kickstart_lr=0.0)
    with pytest.raises(ValueError, match="critic_warmup"):
        MARLPPOConfig(critic_warmup=-1)
    base = dict(
        algo="ippo",
        team="5x2/k1/random",
        task="unassisted",
        kickstart="prior",
        kickstart_frames=200,
        kickstart_epochs=2,
        total_frames=400,
        frames_per_batch=200,
        worlds=4,
        epochs=1,
        eval_episodes=0,
        seed=3,
    )
    warm = train(MARLPPOConfig(**base, critic_warmup=10_000))
    longer = train(MARLPPOConfig(**{**base, "total_frames": 800}, critic_warmup=10_000))
    plain = train(MARLPPOConfig(**base))
    # the whole run warms the critic up: the actor stays as the rule fitted it,
    # however long it runs; without the warm-up PPO moves it
    for k, v in warm["state_dict"].items():
        assert torch.equal(v, longer["state_dict"][k]), k
    assert any(
        not torch.equal(v, plain["state_dict"][k])
        for k, v in warm["state_dict"].items()
    )
    assert any(
        not torch.equal(v, longer["critic_state_dict"][k])
        for k, v in warm["critic_state_dict"].items()
    )
    distilled = train(MARLPPOConfig(**base, kickstart_coef=1.0))
    assert any(
        not torch.equal(v, plain["state_dict"][k])
        for k, v in distilled["state_dict"].items()
    )
