"""Rendering (Figure-2 look) and the command line."""

from __future__ import annotations

import json
import re

import numpy as np
import pytest

import segswarm
from segswarm.cli import main
from segswarm.render import group_colour

pytest.importorskip("pygame")


def test_rgb_array_draws_groups_learner_and_goals():
    env = segswarm.parallel_env(n_groups=2, robots_per_group=4, render_mode="rgb_array")
    env.reset(seed=0)
    frame = env.render()
    assert frame.shape == (640, 640, 3) and frame.dtype == np.uint8
    renderer = env._renderer
    colours = {tuple(c) for c in frame.reshape(-1, 3)}
    assert group_colour(0) in colours and group_colour(1) in colours
    # The learner is black at its centre pixel; goal squares are in group colours.
    lx, ly = renderer._px(env.positions[env.learner_robots[0]]).astype(int)
    assert tuple(frame[ly, lx]) == (0, 0, 0)
    gx, gy = renderer._px(env.goals[1]).astype(int)
    assert tuple(frame[gy, gx]) == group_colour(1)
    # The sensing disc is shaded: darker than the white background near the learner.
    sx = int(lx + 0.3 * 640 / (2 * renderer.extent))
    assert frame[ly + 3, sx].mean() < 255


def test_render_without_mode_warns_and_returns_none():
    env = segswarm.parallel_env()
    env.reset(seed=0)
    with pytest.warns(UserWarning, match="without a render_mode"):
        assert env.render() is None


def test_demo_writes_gif(tmp_path):
    out = tmp_path / "d.gif"
    assert (
        main(
            [
                "demo",
                "--groups",
                "2",
                "--robots-per-group",
                "4",
                "--steps",
                "20",
                "--out",
                str(out),
            ]
        )
        == 0
    )
    import imageio.v3 as iio

    frames = iio.imread(out)
    assert frames.ndim == 4 and frames.shape[0] >= 5


def test_swarm_report_and_bench(tmp_path, capsys):
    js = tmp_path / "r.json"
    assert (
        main(
            [
                "swarm-report",
                "--robots",
                "5",
                "--groups",
                "2",
                "--seeds",
                "1",
                "--max-steps",
                "60",
                "--json",
                str(js),
            ]
        )
        == 0
    )
    rows = json.loads(js.read_text())
    assert {r["policy"] for r in rows} == {"fl-orca", "goal-orca"}
    assert all(0.0 <= r["mixing"] <= 1.0 for r in rows)
    # Goal-seeking groups drive straight through the crossing point.
    goal = next(r for r in rows if r["policy"] == "goal-orca")
    assert goal["centre_approach"] < 0.2 and 0.0 < goal["exposure"] <= 1.0
    out = capsys.readouterr().out
    # A plain table that fits 100 columns, each column explained under it.
    assert "| " not in out and max(len(line) for line in out.splitlines()) <= 100
    assert out.splitlines()[0].split()[:3] == ["policy", "setup", "arr"]
    assert "fl-orca   5r×2g" in out and "  expo    fraction of robot-steps" in out
    capsys.readouterr()
    assert main(["bench", "--sizes", "5r×2g", "--steps", "5"]) == 0
    out = capsys.readouterr()
    assert "5r×2g" in out.out and "n=    10" in out.out and not out.err
    # The old spelling (groups x robots) reads the same setup, with a note.
    assert main(["bench", "--sizes", "2x5", "--steps", "5"]) == 0
    out = capsys.readouterr()
    assert "5r×2g" in out.out and "deprecated" in out.err and "5r×2g" in out.err


def test_cli_rejects_bad_arguments(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["demo", "--groups", "0"])
    assert exc.value.code == 2
    with pytest.raises(SystemExit):
        main(["demo", "--robots-per-group", "1", "--steps", "1", "--out", "/tmp/x.gif"])
    assert "robots_per_group" in capsys.readouterr().err


def test_demo_with_shipped_learner(tmp_path, capsys):
    out = tmp_path / "l.gif"
    assert (
        main(
            [
                "demo",
                "--groups",
                "2",
                "--robots-per-group",
                "5",
                "--steps",
                "30",
                "--learner-policy",
                "ddqn-5x2",
                "--out",
                str(out),
            ]
        )
        == 0
    )
    assert out.exists() and "learner_0" in capsys.readouterr().out


def test_shipped_learner_acts_on_observations():
    from segswarm.policies.learned import shipped_checkpoints, shipped_policy

    assert {"ddqn-5x1", "ddqn-5x2"} <= set(shipped_checkpoints())
    policy = shipped_policy("ddqn-5x2")
    obs = np.zeros(16, dtype=np.float32)
    q = policy.q_values(obs)
    assert q.shape == (9,) and policy(obs) == int(np.argmax(q))
    with pytest.raises(ValueError, match="ddqn-5x1"):
        shipped_policy("ddqn-9x9")


@pytest.mark.parametrize(
    ("argv", "match"),
    [
        (["demo", "--out", "x.txt"], "--out: the output must end in .gif, .mp4, .png"),
        (["demo", "--out", "."], "--out: the output must end in .gif, .mp4, .png"),
        (["demo", "--fps", "0"], r"--fps: expected an int in \[1, 100\], got 0"),
        (["demo", "--learners", "-1"], "--learners: expected an int >= 0, got -1"),
        (["demo", "--seed", "-2"], "--seed: expected an int >= 0, got -2"),
        (["demo", "--learner-policy", "x"], "--learner-policy: expected one of goal"),
        (["bench", "--sizes", "8x"], "--sizes: expected a comma list of setups"),
        (["bench", "--sizes", "10r×8r"], "--sizes: expected a comma list of setups"),
        (["demo", "--policy", "boids"], "--policy: invalid choice: 'boids'"),
        (["bench", "--json", "."], "--json: expected a file path"),
        (["swarm-report", "--robots", "5,,6"], "--robots: expected a comma list"),
        (["swarm-report", "--policies", ","], "--policies: expected a comma list"),
    ],
)
def test_cli_refuses_bad_arguments_before_running(
    argv, match, capsys, tmp_path, monkeypatch
):
    monkeypatch.chdir(tmp_path)  # where demo.gif would go
    with pytest.raises(SystemExit) as exc:
        main(argv)
    assert exc.value.code == 2
    assert re.search(match, capsys.readouterr().err)
    assert list(tmp_path.iterdir()) == []


def test_write_gif_checks_its_arguments(tmp_path):
    from segswarm.render import write_gif

    frame = np.zeros((4, 4, 3), np.uint8)
    with pytest.raises(ValueError, match=r"path must end in \.gif"):
        write_gif([frame], str(tmp_path / "a.mp4"))
    with pytest.raises(ValueError, match=r"fps must be in \[0\.01, 100\]: got 0"):
        write_gif([frame], str(tmp_path / "a.gif"), fps=0)
    with pytest.raises(ValueError, match="frames must hold at least one frame"):
        write_gif([], str(tmp_path / "a.gif"))
    assert list(tmp_path.iterdir()) == []
    write_gif([frame, frame], tmp_path / "a.GIF", fps=np.float32(5))
    assert (tmp_path / "a.GIF").stat().st_size > 0
