"""The learner registry: a learner registered here runs through every study.

A toy learner (``tests/baselines/toy_learner.py``), registered only inside
these tests, is trained and tested by the smallest single-learner (paper),
suite and multi-agent presets, and shows up in their reports, with no other
file changed: the studies find algorithms through :mod:`baselines.learners`.
"""

from __future__ import annotations

import dataclasses
import sqlite3

import pytest

from baselines import learners
from baselines.engine import grid
from baselines.learners import Learner, get_learner, register, unregister

pytest.importorskip("torch")

TOY = Learner(
    "toy", "tests.baselines.toy_learner", "one", "toy", format="segswarm-toy-v1"
)
TOY_TEAM = Learner(
    "toy-team", "tests.baselines.toy_learner", "team", "toy", title="Toy team"
)
SETTINGS = {"toy": {"total_frames": 40, "max_steps": 15}}


@pytest.fixture
def toys():
    register(TOY)
    register(TOY_TEAM)
    yield
    unregister(TOY.name)
    unregister(TOY_TEAM.name)


def _rows(db, table, policy):
    con = sqlite3.connect(db)
    try:
        cur = con.execute(f"SELECT * FROM {table} WHERE policy = ?", (policy,))
        names = [d[0] for d in cur.description]
        return [dict(zip(names, r, strict=True)) for r in cur.fetchall()]
    finally:
        con.close()


def test_the_registry_refuses_what_it_cannot_run(toys):
    with pytest.raises(ValueError, match="already registered"):
        register(TOY)
    with pytest.raises(ValueError, match=r"unknown learner 'nobody'.*registered"):
        get_learner("nobody")
    # A team algorithm cannot take one seat, nor a one-seat learner a team.
    with pytest.raises(ValueError, match="for seats='one'"):
        get_learner("toy-team", seats="one")
    with pytest.raises(ValueError, match="seats must be one of"):
        Learner("x", "m", "many", "x")  # type: ignore[arg-type]
    assert learners.for_checkpoint({"format": "segswarm-ddqn-v1"}).name == "ddqn"
    with pytest.raises(ValueError, match="no registered learner"):
        learners.for_checkpoint({"format": "segswarm-other-v9"})


def test_the_built_in_entries_build_their_algorithms_configs():
    pytest.importorskip("torchrl")
    ddqn = get_learner("ddqn").config(3, "5x2", {"total_frames": 100})
    assert (type(ddqn).__name__, ddqn.setup, ddqn.seed) == ("DDQNConfig", "5x2", 3)
    ppo = get_learner("ppo").config(4, "5x2", {})
    assert (ppo.algo, ppo.team) == ("ippo", "5x2/k1/random")  # one seat: k1
    qmix = get_learner("qmix").config(5, "5x2/k2/random", {})
    assert (type(qmix).__name__, qmix.algo, qmix.team) == (
        "MARLValueConfig",
        "qmix",
        "5x2/k2/random",
    )


def test_a_registered_toy_runs_through_the_paper_study(toys, tmp_path):
    from baselines.studies.paper.report import report
    from baselines.studies.paper.study import PRESETS, STUDY

    preset = dataclasses.replace(
        PRESETS["tiny"], name="toy-paper", learner="toy", settings=SETTINGS
    )
    stats = grid.run(STUDY, preset, tmp_path, workers=0)
    assert stats["inserted"] > 0
    rows = _rows(tmp_path / grid.DB_NAME, "runs", "toy")
    # One learner per repetition, tested on every test setup of its training one.
    assert len(rows) == 2 * 2
    assert {r["test_setup"] for r in rows} == {"5x1", "5x2"}
    assert all(r["train_frames"] == 40 and r["explored_states"] > 0 for r in rows)
    assert (tmp_path / "checkpoints" / "toy-paper-toy-5x1-r0.pt").is_file()
    text = report(tmp_path / grid.DB_NAME, tmp_path)
    assert "toy@5r×1g" in text and "ddqn" not in text


def test_a_registered_toy_runs_through_the_suite_study(toys, tmp_path):
    from baselines.studies.suite.presets import SUITE_PRESETS
    from baselines.studies.suite.report import report
    from baselines.studies.suite.study import STUDY

    preset = dataclasses.replace(
        SUITE_PRESETS["suite-tiny"],
        name="toy-suite",
        cells=(("unassisted", "5x1"),),
        repetitions=1,
        learners=("toy",),
        settings=SETTINGS,
    )
    grid.run(STUDY, preset, tmp_path, workers=0)
    rows = _rows(tmp_path / grid.DB_NAME, "suite_runs", "toy")
    assert [(r["task"], r["split"], r["train_frames"]) for r in rows] == [
        ("unassisted", "test", 40)
    ]
    report(tmp_path / grid.DB_NAME, tmp_path)
    page = (tmp_path / "unassisted.md").read_text()
    assert "| toy |" in page


def test_a_registered_toy_team_runs_through_the_marl_study(toys, tmp_path):
    from baselines.studies.marl.presets import MARL_PRESETS
    from baselines.studies.marl.report import report
    from baselines.studies.marl.study import STUDY

    preset = dataclasses.replace(
        MARL_PRESETS["marl-tiny"],
        name="toy-marl",
        algos=("toy-team",),
        comparisons=("toy", "follow"),  # the one-seat toy deployed to every seat
        teammates=("fl-orca",),
        extra_tests=(),
        settings=SETTINGS,
    )
    grid.run(STUDY, preset, tmp_path, workers=0)
    db = tmp_path / grid.DB_NAME
    team_rows = _rows(db, "marl_runs", "toy-team")
    seat_rows = _rows(db, "marl_runs", "toy")
    assert [r["train_team"] for r in team_rows] == ["5x2/k2/one-per-group"]
    assert [r["train_team"] for r in seat_rows] == ["5x2/k1/random"]
    assert all(r["train_frames"] == 40 for r in team_rows + seat_rows)
    text = report(db, tmp_path)
    assert "toy-team" in text and "| toy |" in text


def test_an_unknown_learner_in_a_preset_is_refused_naming_the_registered():
    from baselines.studies.marl.presets import MARL_PRESETS
    from baselines.studies.paper.study import PRESETS
    from baselines.studies.suite.presets import SUITE_PRESETS

    with pytest.raises(ValueError, match="learners: unknown learner 'toy'"):
        dataclasses.replace(SUITE_PRESETS["suite-tiny"], learners=("toy",))
    with pytest.raises(ValueError, match="algos: unknown learner 'ddqn'"):
        dataclasses.replace(MARL_PRESETS["marl-tiny"], algos=("ddqn",))
    with pytest.raises(ValueError, match="unknown learner 'qmix' for seats='one'"):
        dataclasses.replace(PRESETS["tiny"], learner="qmix")
