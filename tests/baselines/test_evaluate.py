"""Evaluation: the per-episode records, the summary's columns, the command line."""

from __future__ import annotations

import json
import math

import pytest

from baselines.cli import evaluate_main as main
from baselines.cli import make_policy
from baselines.common import Setup
from baselines.scoring.evaluate import (
    EpisodeRecord,
    evaluate,
    summarise,
)
from baselines.scoring.heuristics import FollowGroupPolicy, GoalPolicy
from segswarm.sim.outcomes import Outcome


def record(outcome, steps=10, ret=0.5, segregated=1.0):
    return EpisodeRecord(0, int(outcome), steps, ret, segregated)


def test_summary_counts_one_episode_of_each_outcome_in_its_column():
    # success, collision, lost, captured, timeout, obstacle
    outcomes = list(Outcome)[1:]
    s = summarise([record(o, steps=10 * i) for i, o in enumerate(outcomes, 1)])
    assert s["episodes"] == 6
    assert {o.label: s[o.label] for o in outcomes} == dict.fromkeys(
        (o.label for o in outcomes), 1
    )
    assert s["success_rate"] == 1 / 6
    assert s["mean_steps"] == 35
    assert [record(o).outcome_name for o in outcomes] == [o.label for o in outcomes]


def test_summary_of_lost_and_captured_episodes_keeps_them_apart():
    s = summarise([record(Outcome.LOST), record(Outcome.CAPTURED), record(3)])
    assert (s["lost"], s["captured"], s["timeout"], s["success"]) == (2, 1, 0, 0)
    assert math.isnan(summarise([])["success_rate"])


def test_same_seeds_same_episodes_and_each_ends_once():
    a = evaluate(GoalPolicy(), Setup(5, 1), 2, seed=4)
    b = evaluate(GoalPolicy(), Setup(5, 1), 2, seed=4)
    assert a == b
    assert [r.seed for r in a] == [4, 5]
    for r in a:
        assert Outcome(r.outcome) is not Outcome.RUNNING
        assert r.steps >= 1 and 0.0 <= r.segregated <= 1.0
    # With one group, the goal heuristic walks the learner home with its group.
    assert all(r.outcome == Outcome.SUCCESS for r in a)


def test_policies_by_name_and_from_files():
    assert isinstance(make_policy("follow"), FollowGroupPolicy)
    assert make_policy("goal")(None) == 8
    from segswarm.policies.learned import shipped_checkpoints

    shipped = sorted(shipped_checkpoints().values())
    npz = [p for p in map(str, shipped) if p.endswith(".npz")]
    if npz:
        assert make_policy(npz[0])([0.0] * 16) in range(9)


def test_command_line_prints_a_json_summary(tmp_path, capsys):
    out = tmp_path / "episodes.json"
    assert (
        main(
            [
                "--policy",
                "goal",
                "--setup",
                "5r×1g",
                "--episodes",
                "2",
                "--episodes-out",
                str(out),
            ]
        )
        == 0
    )
    summary = json.loads(capsys.readouterr().out)
    assert summary["episodes"] == 2 and summary["success"] == 2
    assert [e["seed"] for e in json.loads(out.read_text())] == [0, 1]


def test_unknown_policy_name_is_an_error():
    with pytest.raises(FileNotFoundError):
        make_policy("nobody")
