"""The shared helpers: setups, seeds, config CLI, files, logging."""

from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path

import numpy as np
import pytest

from baselines.common import (
    DistinctCounter,
    MetricLogger,
    Setup,
    add_dataclass_args,
    atomic_write,
    dataclass_from_args,
    derive_seed,
    field_,
    make_gym_env,
    parse_bool,
)


def test_setups_parse_name_and_order_by_size():
    assert Setup.parse(" 10 x 3 ") == Setup(10, 3)
    assert Setup(5, 2).name == "5x2"
    assert Setup(5, 2).label == "5r×2g"
    assert Setup.parse("5r×2g") == Setup.parse("2gx5r") == Setup(5, 2)
    with pytest.warns(DeprecationWarning, match="5r×2g"):
        assert Setup.from_input("5x2") == Setup(5, 2)
    assert Setup(5, 2).env_fields() == {"robots_per_group": 5, "n_groups": 2}
    assert Setup(10, 2).is_larger_or_equal(Setup(5, 2))
    assert not Setup(10, 1).is_larger_or_equal(Setup(5, 2))
    with pytest.raises(ValueError, match="ROBOTSr×GROUPSg"):
        Setup.parse("5by2")


def test_derived_seeds_are_stable_across_runs_and_distinguish_parts():
    assert derive_seed("a", 1) == 597968843  # not Python's salted hash()
    assert derive_seed("a", 1) != derive_seed("a", 2) != derive_seed(1, "a")
    assert 0 <= derive_seed("x" * 100) < 2**31


@dataclasses.dataclass
class Cfg:
    name: str = field_("x", "a name")
    n: int = field_(3, "a count")
    rate: float = field_(0.5, "a rate")
    on: bool = field_(True, "a switch")


def test_dataclass_options_round_trip_with_help():
    parser = argparse.ArgumentParser()
    add_dataclass_args(parser, Cfg)
    assert "a count (default: 3)" in parser.format_help()
    cfg = dataclass_from_args(
        Cfg, parser.parse_args(["--n", "7", "--rate", "0.25", "--on", "no"])
    )
    assert cfg == Cfg(name="x", n=7, rate=0.25, on=False)
    assert parse_bool("ON") and not parse_bool("0")
    with pytest.raises(argparse.ArgumentTypeError):
        parse_bool("maybe")


def test_atomic_write_keeps_the_old_file_when_the_writer_fails(tmp_path):
    path = tmp_path / "f.txt"
    atomic_write(path, lambda tmp: Path(tmp).write_text("old"))

    def broken(tmp):
        Path(tmp).write_text("half")
        raise RuntimeError("killed")

    with pytest.raises(RuntimeError):
        atomic_write(path, broken)
    assert path.read_text() == "old"
    assert [p.name for p in tmp_path.iterdir()] == ["f.txt"]


def test_distinct_counter_rounds_rows_and_stops_at_its_cap():
    c = DistinctCounter(cap=3)
    c.update(np.array([[1.0, 2.0], [1.0, 2.0], [1.0004, 2.0], [0.0, 0.0]]))
    assert len(c) == 2 and not c.capped
    c.update(np.array([[5.0, 5.0], [6.0, 6.0]]))
    assert len(c) == 3 and c.capped


def test_metric_logger_writes_long_form_csv(tmp_path):
    log = MetricLogger(tmp_path, tensorboard=False)
    log.log({"train/a": 1.0, "eval/b": 2.5}, 10)
    log.log({"train/c": 3}, 20)
    log.close()
    lines = (tmp_path / "metrics.csv").read_text().splitlines()
    assert lines[0] == "step,name,value,wall_time"
    assert [ln.split(",")[:3] for ln in lines[1:]] == [
        ["10", "train/a", "1"],
        ["10", "eval/b", "2.5"],
        ["20", "train/c", "3"],
    ]
    MetricLogger(None).log({"x": 1}, 0)  # no folder: nothing written, no error


def test_gym_env_of_a_setup():
    env = make_gym_env(Setup(5, 2), sensing="global")
    cfg = env.unwrapped.config
    assert (cfg.robots_per_group, cfg.n_groups, cfg.sensing) == (5, 2, "global")
    env.close()


def test_a_training_config_takes_its_tasks_observation_unless_told():
    from baselines.common import resolve_observation
    from baselines.learners.ddqn import DDQNConfig

    # The doorway task defines its observation; '' takes it, a value wins.
    assert resolve_observation("doorway", {}, "") == "paper+goal+obstacles"
    assert resolve_observation("doorway", {}, "paper+goal") == "paper+goal"
    assert resolve_observation("", {}, "") == "paper"
    assert resolve_observation("", {"observation": "paper+goal"}, "") == "paper+goal"
    assert DDQNConfig(task="doorway", setup="10x3").observation == (
        "paper+goal+obstacles"
    )
    assert DDQNConfig().observation == "paper"
    with pytest.raises(ValueError, match="observation must be one of"):
        DDQNConfig(observation="goal")
