"""Checkpoint reuse: a learner is trusted only when its record matches the task."""

from __future__ import annotations

import dataclasses
import os

import pytest

from baselines.engine import checkpoints, grid, results


def learner_task(**kw):
    fields = dict(
        preset="p", policy="algo", train="5x1", repetition=0, tests=(), episodes=1,
        seed=3,
    )  # fmt: skip
    return grid.Task(**{**fields, **kw})


def fake_training(calls, **config):
    import torch

    def train():
        calls.append(1)
        return {
            "format": "segswarm-test-v1",
            "config": {"seed": 3, **config},
            "state_dict": {"0.weight": torch.zeros(2, 2)},
        }

    return train


def test_a_learner_is_trained_once_saved_then_loaded(tmp_path):
    pytest.importorskip("torch")
    path = tmp_path / "ckpt" / "a.pt"
    task = learner_task(checkpoint=str(path))
    calls: list[int] = []
    config = {"fields": {"lr": 0.1}}
    ckpt, for_driver = checkpoints.learner_checkpoint(
        task, fake_training(calls), config
    )
    assert calls == [1] and not for_driver and path.exists()
    assert ckpt["provenance"]["config_hash"] == checkpoints.config_hash(config)
    again, for_driver = checkpoints.learner_checkpoint(
        task, fake_training(calls), config
    )
    assert calls == [1] and not for_driver
    assert again["provenance"] == ckpt["provenance"]
    assert [p.name for p in path.parent.iterdir()] == ["a.pt"]  # no temporary left


@pytest.mark.parametrize(
    ("change", "field"),
    [
        ({"config": {"fields": {"lr": 0.2}}}, r"config\.fields\.lr \(saved 0\.1"),
        ({"preset": "q"}, r"preset \(saved 'p', wanted 'q'\)"),
        ({"train": "5x2"}, "train"),
        ({"repetition": 1}, "repetition"),
        ({"seed": 4}, "seed"),
    ],
)
def test_a_learner_trained_otherwise_is_retrained_or_refused(tmp_path, change, field):
    pytest.importorskip("torch")
    path = tmp_path / "a.pt"
    calls: list[int] = []
    config = {"fields": {"lr": 0.1}}
    checkpoints.learner_checkpoint(
        learner_task(checkpoint=str(path)), fake_training(calls), config
    )
    config = change.pop("config", config)
    task = learner_task(checkpoint=str(path), **change)
    refuse = dataclasses.replace(task, on_mismatch="refuse")
    with pytest.raises(ValueError, match=rf"checkpoint {path}.*{field}"):
        checkpoints.learner_checkpoint(refuse, fake_training(calls), config)
    assert calls == [1]
    with pytest.warns(results.GridWarning, match=field):
        ckpt, _ = checkpoints.learner_checkpoint(task, fake_training(calls), config)
    assert calls == [1, 1]
    assert ckpt["provenance"] == checkpoints.provenance(task, config)
    # Saved over the old one: the next run reuses the new learner.
    checkpoints.learner_checkpoint(task, fake_training(calls), config)
    assert calls == [1, 1]


def test_a_checkpoint_without_a_record_is_not_trusted(tmp_path):
    torch = pytest.importorskip("torch")
    path = tmp_path / "a.pt"
    # A segswarm checkpoint of an older runner (no provenance) copied in.
    torch.save({"format": "segswarm-ddqn-v1", "config": {}, "state_dict": {}}, path)
    calls: list[int] = []
    with pytest.warns(results.GridWarning, match="provenance"):
        checkpoints.learner_checkpoint(
            learner_task(checkpoint=str(path)), fake_training(calls), {}
        )
    assert calls == [1]


def test_a_worker_without_our_disk_sends_its_learner_back(tmp_path):
    pytest.importorskip("torch")
    calls: list[int] = []
    ckpt, for_driver = checkpoints.learner_checkpoint(
        learner_task(), fake_training(calls), {}
    )
    assert for_driver and calls == [1]
    shipped = learner_task(preloaded=ckpt)
    same, for_driver = checkpoints.learner_checkpoint(shipped, fake_training(calls), {})
    assert same is ckpt and not for_driver and calls == [1]
    other = learner_task(preloaded=ckpt, seed=9)
    with pytest.warns(results.GridWarning, match="shipped with the task"):
        _, for_driver = checkpoints.learner_checkpoint(other, fake_training(calls), {})
    assert for_driver and calls == [1, 1]


def test_a_worker_whose_driver_died_writes_no_checkpoint(tmp_path, monkeypatch):
    pytest.importorskip("torch")
    from baselines.engine import executors

    path = tmp_path / "a.pt"
    assert executors.driver_alive()
    monkeypatch.setattr(executors, "_DRIVER_PID", os.getppid() + 1_000_000)
    assert not executors.driver_alive()
    with pytest.raises(executors.DriverGone):
        checkpoints.learner_checkpoint(
            learner_task(checkpoint=str(path)), fake_training([]), {}
        )
    assert list(tmp_path.iterdir()) == []  # neither the file nor its temporary


# -- rows: only valid ones count ------------------------------------------------


def test_an_env_field_added_since_the_save_does_not_retrain(tmp_path):
    # A learner saved when the env config had no "goal_direction" trained in
    # the world that field's default reproduces: reused. A changed env value,
    # or a field the saved record has and the wanted one lacks, still counts.
    pytest.importorskip("torch")
    path = tmp_path / "a.pt"
    calls: list[int] = []
    before = {"fields": {"lr": 0.1}, "env": {"map": "empty"}}
    checkpoints.learner_checkpoint(
        learner_task(checkpoint=str(path)), fake_training(calls), before
    )
    later = {"fields": {"lr": 0.1}, "env": {"map": "empty", "goal_direction": "route"}}
    refuse = learner_task(checkpoint=str(path), on_mismatch="refuse")
    checkpoints.learner_checkpoint(refuse, fake_training(calls), later)
    assert calls == [1]
    changed = {"fields": {"lr": 0.1}, "env": {"map": "doorway"}}
    with pytest.raises(ValueError, match=r"config\.env\.map"):
        checkpoints.learner_checkpoint(refuse, fake_training(calls), changed)
    with pytest.raises(ValueError, match=r"config\.env\.map"):
        checkpoints.learner_checkpoint(
            refuse, fake_training(calls), {"fields": {"lr": 0.1}, "env": {}}
        )


@pytest.mark.parametrize(
    ("wanted", "reused"), [(0.5, True), (0.25, False), (None, False)]
)
def test_a_field_added_since_the_save_counts_only_off_its_old_value(
    tmp_path, monkeypatch, wanted, reused
):
    pytest.importorskip("torch")
    monkeypatch.setitem(checkpoints.ADDED_FIELDS, "Algo", {"decay": 0.5})
    path = tmp_path / "a.pt"
    calls: list[int] = []
    task = learner_task(checkpoint=str(path))
    saved = {"algorithm": "Algo", "fields": {"lr": 0.1}}
    checkpoints.learner_checkpoint(task, fake_training(calls), saved)
    config = {"algorithm": "Algo", "fields": {"lr": 0.1, "decay": wanted}}
    if reused:
        checkpoints.learner_checkpoint(task, fake_training(calls), config)
        assert calls == [1]
    else:  # None is not "absent": the field was not None before it existed
        with pytest.warns(results.GridWarning, match=r"config\.fields\.decay"):
            checkpoints.learner_checkpoint(task, fake_training(calls), config)
        assert calls == [1, 1]


def test_an_added_field_not_in_the_table_retrains():
    def record(fields):
        config = {"algorithm": "Algo", "fields": fields}
        return {"config_hash": checkpoints.config_hash(config), "config": config}

    ckpt = {"provenance": record({"lr": 0.1})}
    assert checkpoints.mismatches(ckpt, record({"lr": 0.1})) == {}
    bad = checkpoints.mismatches(ckpt, record({"lr": 0.1, "new": None}))
    assert bad["config.fields.new"] == ("absent", None) and "config_hash" in bad
    # an empty mapping is a value, not an absence
    bad = checkpoints.mismatches(ckpt, record({"lr": 0.1, "new": {}}))
    assert list(bad) == ["config_hash", "config.fields.new"]


def test_each_added_field_is_listed_at_its_config_default():
    pytest.importorskip("torch")
    from baselines.learners import ddqn
    from baselines.learners import ppo as marl_ppo
    from baselines.learners import value as marl_value

    configs = {
        c.__name__: c
        for c in (ddqn.DDQNConfig, marl_ppo.MARLPPOConfig, marl_value.MARLValueConfig)
    }
    assert set(checkpoints.ADDED_FIELDS) <= set(configs)
    for algo, added in checkpoints.ADDED_FIELDS.items():
        defaults = {f.name: f.default for f in dataclasses.fields(configs[algo])}
        for name, value in added.items():
            assert defaults[name] == value, f"{algo}.{name}"
