"""The searched floor's rule family and its search (baselines.scoring)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

import segswarm
from baselines.scoring import rules, search
from baselines.scoring.rules import DEFAULTS, PARAM_NAMES, RulePolicy
from segswarm.actions import ACTION_SETS
from segswarm.config import OBSERVATIONS

Q = 8
COMBOS = [(a, o) for a in ACTION_SETS for o in OBSERVATIONS]


def random_obs(rng, n, observation, q=Q):
    """n observations of the env's layout, with plausible values."""
    s = rng.integers(-3, 4, size=(n, 2 * q)).astype(np.float32)
    s[rng.random(s.shape) < 0.5] = 0.0  # most sectors empty, as in the env
    parts = [s]
    if "+goal" in observation:
        ang = rng.uniform(-math.pi, math.pi, n)
        parts.append(np.stack([np.cos(ang), np.sin(ang), rng.uniform(0, 9, n)], 1))
    if observation.endswith("+obstacles"):
        d = rng.random((n, q))
        d[rng.random(d.shape) < 0.6] = 1.0
        parts.append(d)
    return np.concatenate(parts, axis=1).astype(np.float32)


def param_vector(**weights):
    """A parameter vector that is zero except for ``weights``."""
    vec = np.zeros(len(PARAM_NAMES))
    for name, value in weights.items():
        vec[PARAM_NAMES.index(name)] = value
    return vec


@pytest.mark.parametrize(("action_set", "observation"), COMBOS)
def test_batched_equals_row_by_row_and_actions_are_valid(action_set, observation):
    rng = np.random.default_rng(0)
    obs = random_obs(rng, 300, observation)
    cfg = segswarm.SegregationConfig(action_set=action_set, observation=observation)
    for trial in range(4):
        params = DEFAULTS if trial == 0 else rng.normal(0, 2, len(PARAM_NAMES))
        rule = RulePolicy(params, Q, action_set, observation)
        batch = rule.act(obs)
        assert batch.shape == (300,)
        assert batch.tolist() == [rule(row) for row in obs]
        assert ((batch >= 0) & (batch < cfg.n_actions)).all()
        assert rule.n_actions == cfg.n_actions and rule.obs_size == cfg.obs_size


def test_sectors_only_never_takes_action_q_and_the_extra_action_is_reachable():
    rng = np.random.default_rng(1)
    obs = random_obs(rng, 200, "paper")
    assert (RulePolicy(DEFAULTS, Q, "sectors", "paper").act(obs) < Q).all()
    # A large bias makes action q (goal move or stay) win everywhere.
    big = param_vector(x_bias=100.0)
    for action_set in ("sectors+goal", "sectors+stay"):
        assert (RulePolicy(big, Q, action_set, "paper").act(obs) == Q).all()


@pytest.mark.parametrize("action_set", ACTION_SETS)
def test_goal_alignment_alone_picks_the_sector_nearest_the_goal(action_set):
    rule = RulePolicy(param_vector(goal=1.0), Q, action_set, "paper+goal")
    # Angles off every sector boundary and centre's mirror, all round.
    angles = np.linspace(-math.pi, math.pi, 97, endpoint=False) + 0.013
    obs = np.zeros((len(angles), 2 * Q + 3), np.float32)
    obs[:, 2 * Q] = np.cos(angles)
    obs[:, 2 * Q + 1] = np.sin(angles)
    # Whatever the counts: goal alignment is the only weighted term.
    obs[:, :Q] = np.random.default_rng(2).integers(-2, 3, (len(angles), Q))
    want = []
    for a in angles:
        # Sector j spans [-pi + j 2pi/q, -pi + (j+1) 2pi/q): the goal's own sector.
        want.append(int(((a + math.pi) // (2 * math.pi / Q)) % Q))
    got = rule.act(obs)
    # With "sectors+goal" the goal move scores as that sector and ties with it:
    # the sector (the lower index) wins.
    assert got.tolist() == want


def test_alignment_to_the_mates_mass():
    rule = RulePolicy(param_vector(mass=1.0), Q, "sectors", "paper")
    obs = np.zeros(2 * Q, np.float32)
    obs[Q + 1] = 2.0  # two mates in the ring, sector 1
    obs[Q + 2] = 1.0  # one in sector 2: the mass lies between, nearer 1
    assert rule(obs) == 1
    obs[Q + 2] = 3.0
    assert rule(obs) == 2


@pytest.mark.parametrize("action_set", ["sectors", "sectors+stay"])
@pytest.mark.parametrize("observation", OBSERVATIONS)
def test_a_strong_inner_mate_weight_never_moves_into_an_occupied_disc_sector(
    action_set, observation
):
    rng = np.random.default_rng(3)
    obs = random_obs(rng, 400, observation)
    s1 = obs[:, :Q]
    s1[:, 0] = 0.0  # at least one free disc sector in every observation
    s1[:, 1] = np.maximum(s1[:, 1], 1.0)  # at least one occupied by a mate
    for _ in range(5):
        params = rng.uniform(-1, 1, len(PARAM_NAMES))
        params[PARAM_NAMES.index("own1")] = -1000.0
        acts = RulePolicy(params, Q, action_set, observation).act(obs)
        moved = acts < Q
        assert moved.any()
        assert (s1[np.flatnonzero(moved), acts[moved]] <= 0).all()


def test_params_as_mapping_and_validation():
    mapping = rules.as_mapping(DEFAULTS)
    assert list(mapping) == list(PARAM_NAMES)
    assert np.array_equal(rules.as_vector(mapping), DEFAULTS)
    assert len(rules.PARAMS) == len(PARAM_NAMES) == len(set(PARAM_NAMES))
    with pytest.raises(ValueError, match="20 numbers"):
        RulePolicy(DEFAULTS[:-1])
    with pytest.raises(ValueError, match="missing"):
        rules.as_vector({k: v for k, v in mapping.items() if k != "goal"})
    with pytest.raises(ValueError, match="finite"):
        RulePolicy(np.full(len(PARAM_NAMES), np.nan))
    with pytest.raises(ValueError, match="action_set"):
        RulePolicy(DEFAULTS, Q, "stay", "paper")
    with pytest.raises(ValueError, match="shape"):
        RulePolicy(DEFAULTS, Q, "sectors", "paper+goal").act(np.zeros((2, 2 * Q)))


def lone_rollouts(rule, config, seeds):
    """The expectation: a lone ParallelEnv per seed, the rule on each observation."""
    env = segswarm.parallel_env(config)
    out = []
    for seed in seeds:
        obs, info = env.reset(seed=seed)
        steps = 0
        while env.agents:
            obs, _, _, _, info = env.step({"learner_0": rule(obs["learner_0"])})
            steps += 1
        out.append((seed, info["learner_0"]["outcome"], steps))
    return out


@pytest.mark.parametrize(
    ("task", "setup", "params"),
    [
        ("unassisted", "5x2", DEFAULTS),
        ("paper", "5x2", param_vector(own2=1.0, x_bias=0.5, own1=-2.0)),
        ("doorway", "10x3", DEFAULTS),
    ],
)
def test_evaluation_equals_lone_env_rollouts(task, setup, params):
    cfg = segswarm.get_task(task).config("train", setup)
    rule = RulePolicy.for_config(params, cfg)
    # Repeated and unordered seeds, fewer worlds than episodes: worlds refill.
    seeds = [1_100_000_003, 1_100_000_001, 1_100_000_003, 1_100_000_000]
    if task == "doorway":
        seeds = seeds[:3]
    got = search.evaluate(rule, cfg, seeds, worlds=2)
    assert [(r.seed, r.outcome, r.steps) for r in got] == lone_rollouts(
        rule, cfg, seeds
    )
    assert all(0.0 <= r.progress <= 1.0 for r in got)


def test_summary_counts_outcomes():
    res = [
        search.EpisodeResult(1, int(segswarm.Outcome.SUCCESS), 10, 1.0),
        search.EpisodeResult(2, int(segswarm.Outcome.COLLISION), 5, 0.5),
    ]
    s = search.summarise(res)
    assert (s["success"], s["collision"], s["episodes"]) == (1, 1, 2)
    assert s["success_rate"] == 0.5
    assert s["objective"] == pytest.approx(0.5 + search.PROGRESS_WEIGHT * 0.75)


def test_budget_parse():
    b = search.Budget.parse("3x4x5", finalists=2, selection=6)
    assert (b.generations, b.population, b.episodes) == (3, 4, 5)
    assert b.episodes_per_task == 3 * 4 * 5 + 3 * 6
    for bad in ("3x4", "3x1x5", "0x4x5", "ax4x5"):
        with pytest.raises(ValueError):
            search.Budget.parse(bad)


def test_seed_ranges_are_apart():
    gens = [search.train_seeds(s, g, 30) for s in (0, 1) for g in (0, 29)]
    sel = search.selection_seeds(0, 100)
    held = search.held_out_seeds(100)
    every = [x for block in gens for x in block] + sel + held
    assert len(every) == len(set(every))
    assert min(every) > 10**9 + 10_000  # above every test seed the project uses


def test_search_is_deterministic_for_a_fixed_seed():
    budget = search.Budget.parse("2x3x2", finalists=1, selection=2)

    def run(seed):
        out = search.search(["paper"], "5x2", budget, seed=seed, worlds=2)
        for key in ("seconds",):
            out.pop(key)
        for h in out["history"]:
            h.pop("seconds")
        return out

    first = run(4)
    assert run(4) == first
    assert list(first["params"]) == list(PARAM_NAMES)
    assert first["budget"]["episodes_per_task"] == 2 * 3 * 2 + 2 * 2
    assert len(first["history"]) == 2 and len(first["finalists"]) == 2
    assert first["seeds"]["selection"][0] == search.selection_seeds(4, 2)[0]
    assert run(5)["history"] != first["history"]


def test_command_line_writes_json(tmp_path):
    out = tmp_path / "floors" / "paper.json"
    argv = [
        "--task",
        "paper",
        "--setup",
        "5x2",
        "--budget",
        "1x2x2",
        "--finalists",
        "1",
        "--selection",
        "2",
        "--held-out",
        "3",
        "--worlds",
        "2",
        "--out",
        str(out),
    ]
    assert search.main(argv) == 0
    data = json.loads(out.read_text())
    assert data["seeds"]["held_out"] == [
        search.HELD_OUT_SEEDS,
        search.HELD_OUT_SEEDS + 2,
    ]
    assert data["held_out"]["paper"]["episodes"] == 3
    assert list(tmp_path.joinpath("floors").iterdir()) == [out]  # no temp file left
    rule = RulePolicy(data["params"], Q, "sectors+goal", "paper")
    assert np.array_equal(rule.params, np.array(data["vector"]))
