"""Evaluation protocol 2: batched seat policies against lone-env rollouts.

(a) A deterministic policy gives, batched, the outcomes, steps, returns and
segregated fractions a lone env gives episode by episode; (b) a sampled
policy's row does not depend on the number of worlds nor on how the episodes
are split; (c) its draws are those of a lone rollout restarted per episode
from the episode's own seed (written out here by hand).
"""

from __future__ import annotations

import numpy as np
import pytest

torch = pytest.importorskip("torch")

from baselines.common import Setup, make_gym_env, world_config  # noqa: E402
from baselines.learners.nets import (  # noqa: E402
    EpsilonGreedyPolicy,
    GreedyPolicy,
    TeamGreedyPolicy,
    build_qnet,
    parse_hidden,
)
from baselines.learners.seat_batch import episode_seed, seat_batch  # noqa: E402
from baselines.scoring.batched import evaluate as batched  # noqa: E402
from baselines.scoring.evaluate import evaluate as lone  # noqa: E402
from baselines.scoring.heuristics import make_heuristic  # noqa: E402
from baselines.scoring.rules import DEFAULTS, RulePolicy  # noqa: E402

FIELDS = {
    "learner_avoidance": "none",
    "learner_in_group": "none",
    "learner_in_others": "none",
}
SETUP = Setup.parse("5x2")
SEEDS = list(range(7000, 7006))


def _config():
    return world_config({**SETUP.env_fields(), **FIELDS})


def _net(seed: int):
    torch.manual_seed(seed)
    cfg = _config()
    obs = make_gym_env(SETUP, **FIELDS).observation_space.shape[0]
    net = build_qnet(obs, cfg.n_actions, parse_hidden("16"), "symlog")
    with torch.no_grad():  # sharper logits: episodes of varied length
        net[-1].weight.mul_(20)
    return net


def _rows(records):
    return [(r.seed, r.outcome, r.steps, r.ret, r.segregated) for r in records]


@pytest.mark.parametrize("kind", ["keeper", "goal", "rule", "q", "net-greedy"])
def test_a_deterministic_policy_batched_is_the_lone_env_episode_by_episode(kind):
    cfg = _config()
    if kind in ("keeper", "goal"):
        policy = make_heuristic(kind, cfg.n_sectors, 0, action_set=cfg.action_set)
    elif kind == "rule":
        policy = RulePolicy.for_config(np.asarray(DEFAULTS), cfg)
    elif kind == "q":
        policy = GreedyPolicy(_net(1))
    else:
        policy = TeamGreedyPolicy(_net(2), mode="greedy")
    want = [
        (r.seed, r.outcome, r.steps, r.ret, r.segregated)
        for r in lone(
            policy if kind != "net-greedy" else (lambda o: int(policy(o))),
            SETUP,
            len(SEEDS),
            seed=SEEDS[0],
            **FIELDS,
        )
    ]
    assert len({w[2] for w in want}) > 1  # episodes of different lengths
    got = _rows(batched(seat_batch(policy, 4, run_seed=5), cfg, SEEDS, worlds=4))
    assert got == want


def _sampled(kind: str):
    cfg = _config()
    if kind == "net":
        return TeamGreedyPolicy(_net(3), mode="sample", seed=0)
    if kind == "epsilon":
        return EpsilonGreedyPolicy(GreedyPolicy(_net(4)), cfg.n_actions, 0.3, seed=0)
    return make_heuristic("random", cfg.n_sectors, 0, action_set=cfg.action_set)


@pytest.mark.parametrize("kind", ["net", "epsilon", "random"])
def test_a_sampled_row_is_the_same_for_any_batching(kind):
    cfg = _config()
    runs = [
        _rows(batched(seat_batch(_sampled(kind), w, 11), cfg, SEEDS, worlds=w))
        for w in (1, 3, 8)
    ]
    assert runs[0] == runs[1] == runs[2]
    # split over two "workers": the same episodes
    halves = [
        _rows(batched(seat_batch(_sampled(kind), 2, 11), cfg, part, worlds=2))
        for part in (SEEDS[:3], SEEDS[3:])
    ]
    assert halves[0] + halves[1] == runs[0]
    # and the draws are the run's: another run seed, other episodes
    other = _rows(batched(seat_batch(_sampled(kind), 3, 12), cfg, SEEDS, worlds=3))
    assert other != runs[0]


def test_the_sampled_draws_are_a_lone_rollout_restarted_per_episode():
    cfg = _config()
    net = _net(3)
    env = make_gym_env(SETUP, **FIELDS)
    want = []
    for s in SEEDS:  # by hand: one generator per episode, seeded by it
        gen = torch.Generator().manual_seed(episode_seed(11, s))
        obs, _ = env.reset(seed=s)
        steps, done = 0, False
        while not done:
            with torch.no_grad():
                probs = torch.softmax(net(torch.as_tensor(obs[None])), -1)[0]
            action = int(torch.multinomial(probs, 1, generator=gen))
            obs, _, term, trunc, info = env.step(action)
            steps += 1
            done = term or trunc
        want.append((s, int(info["outcome"]), steps))
    env.close()
    policy = TeamGreedyPolicy(net, mode="sample")
    got = batched(seat_batch(policy, 4, 11), cfg, SEEDS, worlds=4)
    assert [(r.seed, r.outcome, r.steps) for r in got] == want


def test_any_callable_runs_a_copy_per_world_reseeded_per_episode():
    cfg = _config()
    # the random heuristic (its rng attribute restarted per episode): each
    # episode that of a lone env with the heuristic made from the episode's
    # seed, for any batching
    made = [
        _rows(
            lone(
                make_heuristic(
                    "random",
                    cfg.n_sectors,
                    episode_seed(11, s),
                    action_set=cfg.action_set,
                ),
                SETUP,
                1,
                seed=s,
                **FIELDS,
            )
        )[0]
        for s in SEEDS
    ]
    obj = make_heuristic("random", cfg.n_sectors, 0, action_set=cfg.action_set)
    for w in (1, 4):
        assert _rows(batched(seat_batch(obj, w, 11), cfg, SEEDS, worlds=w)) == made
    # a plain function acts as it is
    constant = _rows(batched(seat_batch(lambda o: 3, 2, 0), cfg, SEEDS[:2], worlds=2))
    lone_constant = [
        (r.seed, r.outcome, r.steps, r.ret, r.segregated)
        for r in lone(lambda o: 3, SETUP, 2, seed=SEEDS[0], **FIELDS)
    ]
    assert constant == lone_constant
    with pytest.raises(TypeError, match="maps an observation to an action"):
        seat_batch(42, 2, 0)
