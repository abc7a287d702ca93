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
