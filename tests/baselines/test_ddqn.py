"""Double DQN smoke test: a few hundred frames, evaluation, checkpoint round-trip."""

import pytest

torch = pytest.importorskip("torch")
pytest.importorskip("torchrl")

from baselines.common import CURVE_METRICS, Setup  # noqa: E402 - after importorskip
from baselines.learners.ddqn import DDQNConfig, train  # noqa: E402
from baselines.learners.nets import DDQN_FORMAT, load_policy  # noqa: E402
from baselines.scoring.evaluate import evaluate, summarise  # noqa: E402

TINY = dict(
    total_frames=400,
    worlds=5,
    init_random_frames=100,
    frames_per_batch=50,
    updates_per_frame=0.08,
    batch_size=32,
    eval_every=200,
    eval_episodes=2,
    progress=False,
    tensorboard=False,
)


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    out = tmp_path_factory.mktemp("ddqn")
    cfg = DDQNConfig(setup="5x1", seed=3, out=str(out), **TINY)
    return cfg, train(cfg), out


def test_training_runs_and_logs_train_eval_time_metrics(trained):
    _, ckpt, out = trained
    assert ckpt["frames"] == 400
    # 0.08 gradient steps per frame from the last random batch on: 350 frames.
    assert ckpt["updates"] == 28
    assert set(ckpt["stage_seconds"]) >= {"env", "policy", "replay", "update"}
    assert 0 < ckpt["explored_states"] <= 400
    names = {
        line.split(",")[1] for line in (out / "metrics.csv").read_text().split()[1:]
    }
    assert {"train/loss", "eval/success_rate", "time/fps"} <= names


def test_checkpoint_loads_with_weights_only_and_acts(trained):
    cfg, ckpt, out = trained
    raw = torch.load(out / "checkpoint.pt", weights_only=True)
    assert raw["format"] == DDQN_FORMAT
    # the machine it trained on, to tell whether it can be trained again here
    assert raw["machine"]["cpu_capability"] == torch.backends.cpu.get_cpu_capability()
    assert raw["machine"]["cpu"] and raw["machine"]["torch"] == torch.__version__
    assert raw["config"]["setup"] == "5x1"
    assert raw["config"]["total_frames"] == cfg.total_frames
    for k, v in raw["state_dict"].items():
        assert torch.equal(v, ckpt["state_dict"][k])
    policy = load_policy(out / "checkpoint.pt")
    assert policy(torch.zeros(16).numpy()) in range(9)
    records = evaluate(policy, Setup(5, 2), 2, seed=0)
    s = summarise(records)
    assert s["episodes"] == 2
    assert (
        sum(s[k] for k in ("success", "collision", "lost", "captured", "timeout")) == 2
    )


def test_the_checkpoint_keeps_the_logged_training_curve(trained):
    _, _, out = trained
    raw = torch.load(out / "checkpoint.pt", weights_only=True)
    logged = {}
    for line in (out / "metrics.csv").read_text().split()[1:]:
        step, name, value, _ = line.split(",")
        if name in CURVE_METRICS:
            steps, values = logged.setdefault(name, [[], []])
            if steps and steps[-1] == int(step):  # the final eval at the last
                values[-1] = float(value)  # periodic one's frame replaces it
            else:
                steps.append(int(step))
                values.append(float(value))
    assert {"train/loss", "eval/success_rate"} <= set(raw["curves"])
    assert set(raw["curves"]) == set(logged)
    for name, (steps, values) in logged.items():
        assert raw["curves"][name][0] == steps
        # the CSV holds 6 significant digits
        assert raw["curves"][name][1] == pytest.approx(values, rel=1e-5, abs=1e-9)


def test_batches_are_whole_steps_of_every_world_and_the_ratio_is_exact():
    cfg = {**TINY, "worlds": 6, "updates_per_frame": 0.07, "eval_episodes": 0}
    ckpt = train(DDQNConfig(setup="5x1", seed=1, **cfg))
    # 50 frames per batch -> 54 (9 steps of 6 worlds); 400 frames -> 8 batches;
    # random frames 100 -> 108; learning from the second batch on: 378 frames.
    assert ckpt["frames"] == 432
    assert ckpt["updates"] == int(0.07 * 378)


def test_same_seed_same_weights():
    a = train(DDQNConfig(setup="5x1", seed=5, **{**TINY, "eval_episodes": 0}))
    b = train(DDQNConfig(setup="5x1", seed=5, **{**TINY, "eval_episodes": 0}))
    for k in a["state_dict"]:
        assert torch.equal(a["state_dict"][k], b["state_dict"][k])


# -- keep: the final weights or the best evaluation's -------------------------------

# Seed 0 of this schedule scores its best evaluation (2 of 2 episodes) at frame
# 300 and none at the end, so keep="best" has something to choose.
_SELECT = {**TINY, "total_frames": 600, "eval_every": 100, "eval_episodes": 2}


def _logged_evals(out):
    """frame -> (success rate, return) of each evaluation in a run's metrics.csv."""
    evals: dict[int, dict[str, float]] = {}
    for line in (out / "metrics.csv").read_text().split()[1:]:
        step, name, value, _ = line.split(",")
        if name in ("eval/success_rate", "eval/episode_reward"):
            evals.setdefault(int(step), {})[name] = float(value)
    return {
        f: (e["eval/success_rate"], e["eval/episode_reward"]) for f, e in evals.items()
    }


@pytest.fixture(scope="module")
def selected(tmp_path_factory):
    out = {k: tmp_path_factory.mktemp(k) for k in ("best", "final")}
    runs = {
        k: train(DDQNConfig(setup="5x1", seed=0, keep=k, out=str(out[k]), **_SELECT))
        for k in out
    }
    unevaluated = train(
        DDQNConfig(setup="5x1", seed=0, **{**_SELECT, "eval_episodes": 0})
    )
    return runs, out, unevaluated


def test_evaluating_during_training_does_not_change_the_training(selected):
    runs, _, unevaluated = selected
    # The evaluations draw no random number of the training's: keep="final"
    # ends with the weights of the same run without any evaluation.
    for k, v in unevaluated["state_dict"].items():
        assert torch.equal(runs["final"]["state_dict"][k], v)
    assert runs["final"]["kept_frames"] == runs["final"]["frames"] == 600


def test_keep_best_keeps_the_weights_of_the_best_logged_evaluation(selected):
    runs, out, _ = selected
    best, final = runs["best"], runs["final"]
    logged = _logged_evals(out["best"])
    assert sorted(logged) == [100, 200, 300, 400, 500, 600]
    # the same training, so the same evaluations as keep="final"'s
    assert logged == _logged_evals(out["final"])
    top = max(logged.values())  # success rate first, then return
    first_top = min(f for f, v in logged.items() if v == top)
    assert first_top < 600, "the schedule must leave keep='best' a choice"
    assert best["kept_frames"] == first_top
    kept = best["kept_eval"]
    assert (kept["eval/success_rate"], kept["eval/episode_reward"]) == pytest.approx(
        top, rel=1e-5
    )
    assert any(
        not torch.equal(best["state_dict"][k], final["state_dict"][k])
        for k in final["state_dict"]
    )
    # The kept weights, loaded from the file and tested again on the
    # evaluation's episodes, score what the evaluation logged.
    policy = load_policy(out["best"] / "checkpoint.pt")
    again = summarise(
        evaluate(policy, Setup(5, 1), 2, seed=10_000_000, observation="paper")
    )
    assert (again["success_rate"], again["mean_ret"]) == pytest.approx(top, rel=1e-5)


def test_keep_best_needs_evaluations():
    with pytest.raises(ValueError, match="eval_episodes >= 1"):
        DDQNConfig(keep="best", eval_episodes=0)


@pytest.mark.parametrize(
    "bad",
    [
        {"keep": "last"},
        {"eval_every": 0},
        {"sensing": "remote"},
        {"setup": "5by2"},
        {"eps_end": 2.0},
        {"batch_size": 0},
        {"worlds": 0},
        {"updates_per_frame": -0.5},
    ],
)
def test_config_rejects_bad_values(bad):
    with pytest.raises(ValueError):
        DDQNConfig(**bad)


# -- the world: task and env overrides ---------------------------------------------


def test_config_passes_task_and_env_to_the_env():
    cfg = DDQNConfig(task="no-goal", env={"max_steps": 50}, sensing="global")
    assert cfg.env_fields() == {
        "task": "no-goal",
        "sensing": "global",
        "observation": "paper",
        "max_steps": 50,
    }
    assert DDQNConfig().env_fields() == {"sensing": "local", "observation": "paper"}


@pytest.mark.parametrize("bad", [{"task": "easy"}, {"env": {"n_group": 2}}])
def test_config_rejects_a_bad_world(bad):
    with pytest.raises((ValueError, TypeError)):
        DDQNConfig(**bad)


def test_env_option_takes_json():
    import argparse

    from baselines.common import add_dataclass_args, dataclass_from_args

    parser = argparse.ArgumentParser()
    add_dataclass_args(parser, DDQNConfig)
    ns = parser.parse_args(
        ["--task", "paper", "--env", '{"learner_avoidance": "none"}']
    )
    cfg = dataclass_from_args(DDQNConfig, ns)
    assert cfg.env == {"learner_avoidance": "none"} and cfg.task == "paper"
    assert dataclass_from_args(DDQNConfig, parser.parse_args([])).env == {}
    with pytest.raises(SystemExit):
        parser.parse_args(["--env", "[1, 2]"])


def test_training_in_a_task_world_uses_its_action_set():
    cfg = DDQNConfig(setup="5x1", task="no-goal", **{**TINY, "eval_episodes": 1})
    ckpt = train(cfg)
    assert ckpt["n_actions"] == 8 and ckpt["config"]["task"] == "no-goal"


@pytest.mark.slow
def test_compiled_gradient_step_computes_the_eager_one():
    # Random actions only, then 12 gradient steps on the same minibatches.
    cfg = {**TINY, "total_frames": 300, "init_random_frames": 300, "eval_episodes": 0}
    cfg["updates_per_frame"] = 0.24
    cfg["hard_update_interval"] = 4  # the target moves under the compiled step too
    eager = train(DDQNConfig(setup="5x1", seed=2, **cfg))
    compiled = train(DDQNConfig(setup="5x1", seed=2, compile=True, **cfg))
    assert eager["updates"] == compiled["updates"] == 12
    for k, v in eager["state_dict"].items():
        torch.testing.assert_close(compiled["state_dict"][k], v, rtol=1e-4, atol=1e-5)
    init = train(DDQNConfig(setup="5x1", seed=2, **{**cfg, "updates_per_frame": 0}))
    assert init["updates"] == 0
    assert any(
        not torch.equal(v, init["state_dict"][k])
        for k, v in eager["state_dict"].items()
    ), "the steps must move the weights"
