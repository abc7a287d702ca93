"""Whole-crossing demos: the epilogue, the learner's ring, legend and outputs."""

from __future__ import annotations

import sys

import numpy as np
import pytest

import segswarm
from segswarm.cli import main
from segswarm.demo import run_crossing
from segswarm.render import Overlay, check_out_path, strip, write_frames

pytest.importorskip("pygame")
pytest.importorskip("imageio")


def _env(**kw):
    fields = {"n_groups": 2, "robots_per_group": 4, "max_steps": 300}
    return segswarm.parallel_env(**{**fields, **kw}, render_mode="rgb_array")


def test_the_swarm_goes_on_after_the_learner_finishes_until_every_group_arrives():
    env = _env()
    q = env.config.n_sectors
    c = run_crossing(env, lambda obs: q, steps=300, seed=0)  # q: head for the goal
    _, step = c.outcomes["learner_0"]
    assert step == c.episode_steps < c.steps  # the epilogue ran
    assert c.arrived and c.steps < 300
    # Independently: every group's mean distance to its goal is under r2.
    pos, groups, goals = env.positions, env.groups, env.goals
    for g in range(2):
        d = np.linalg.norm(pos[groups == g] - goals[g], axis=1).mean()
        assert d < env.config.r2
    # The frames cover the whole run: the first, every 1st step, the last.
    assert len(c.frames) == c.steps + 1


def test_a_timed_out_crossing_stops_at_the_budget():
    env = _env(max_steps=5)
    c = run_crossing(env, lambda obs: 0, steps=5, seed=0)
    assert c.steps == 5 and not c.arrived
    assert c.outcomes["learner_0"] == ("timeout", 5)


def test_the_learner_stays_ringed_after_it_finished():
    env = _env()
    env.reset(seed=0)
    env.render()
    r = int(env.learner_robots[0])
    snap = env.snapshot()
    snap["learners"] = snap["learners"][:0]  # as after it finished
    plain = env._renderer.draw(snap)
    marked = env._renderer.draw(snap, Overlay(marked=[r], notes=["learner_0: x"]))
    x, y = env._renderer._px(env.positions[r])
    rad = max(
        2.0, env.config.robot_radius * env._renderer.size / (2 * env._renderer.extent)
    )
    # Black pixels outside the robot's disc (the ring) only when it is marked.
    yy, xx = np.mgrid[: plain.shape[0], : plain.shape[1]]
    dist = np.hypot(xx - x, yy - y)
    ring = (dist > rad + 1) & (dist < rad + 6)
    black = (marked == 0).all(axis=2)
    assert black[ring].sum() > 10 and not (plain == 0).all(axis=2)[ring].any()
    # The note is written under the step counter: dark pixels in its band.
    assert (marked[28:44, 8:80] < 100).any() and not (plain[28:44, 8:80] < 100).any()


def test_legend_is_drawn_bottom_left_only_when_asked():
    env = _env()
    env.reset(seed=0)
    env.render()
    snap = env.snapshot()
    with_legend = env._renderer.draw(snap, Overlay(legend=True))
    without = env._renderer.draw(snap, Overlay())
    size = env._renderer.size
    box = (slice(size - 100, size - 8), slice(8, 198))
    assert (with_legend[box] != without[box]).any()
    assert (with_legend[: size - 110] == without[: size - 110]).all()


def test_png_strip_and_out_suffixes(tmp_path):
    frames = [np.full((8, 10, 3), i, np.uint8) for i in range(20)]
    s = strip(frames, count=6)
    # Six halved frames (4 x 5) parted by five 4-column white gaps.
    assert s.shape == (4, 6 * 5 + 5 * 4, 3)
    assert s[0, 0, 0] == 0 and s[0, -1, 0] == 19  # first and last frame kept
    write_frames(frames, tmp_path / "s.png")
    import imageio.v3 as iio

    assert iio.imread(tmp_path / "s.png").shape == s.shape
    write_frames(frames, tmp_path / "s.gif", fps=10)
    assert iio.imread(tmp_path / "s.gif").shape[0] == 20
    with pytest.raises(ValueError, match=r"must end in \.gif, \.mp4, \.png"):
        check_out_path(tmp_path / "s.avi")


def test_mp4_without_the_encoder_is_a_clear_error(monkeypatch, tmp_path):
    monkeypatch.setitem(sys.modules, "imageio_ffmpeg", None)
    with pytest.raises(ValueError, match="pip install imageio-ffmpeg"):
        check_out_path(tmp_path / "v.mp4", "the output")
    assert list(tmp_path.iterdir()) == []


def test_mp4_is_written_with_the_encoder(tmp_path):
    pytest.importorskip("imageio_ffmpeg")
    frames = [np.full((17, 33, 3), 10 * i, np.uint8) for i in range(5)]
    write_frames(frames, tmp_path / "v.mp4", fps=5)
    import imageio.v3 as iio

    video = iio.imread(tmp_path / "v.mp4", plugin="FFMPEG")
    assert video.shape[0] == 5 and video.shape[1:3] == (16, 32)


def test_demo_cli_reports_the_whole_crossing(tmp_path, capsys):
    out = tmp_path / "d.png"
    argv = ["demo", "--groups", "2", "--robots-per-group", "4", "--steps", "300"]
    assert main([*argv, "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert (
        "every group arrived by step" in text and "learner_0: success at step" in text
    )
    assert out.stat().st_size > 1000


def test_record_writes_the_crossing_as_json_the_viewer_reads(tmp_path, capsys):
    import json

    out = tmp_path / "ep.json"
    argv = ["record", "--groups", "2", "--robots-per-group", "4", "--steps", "300"]
    assert main([*argv, "--seed", "3", "--out", str(out)]) == 0
    doc = json.loads(out.read_text())
    assert doc["format"] == "segswarm-episode/1" and doc["setup"] == "4r×2g"
    assert [f["step"] for f in doc["frames"]] == list(range(doc["steps"] + 1))
    outcome = doc["outcomes"]["learner_0"]
    assert f"learner_0: {outcome['outcome']} at step {outcome['step']}" in (
        capsys.readouterr().out
    )
    # The learner acts until its outcome's step, not after.
    active = [f["active"][0] for f in doc["frames"]]
    assert active == [True] * outcome["step"] + [False] * (
        len(active) - outcome["step"]
    )
    # The positions are the env's own: a rendered run of the same seed agrees.
    env = _env()
    seen = []
    run_crossing(
        env,
        lambda obs: env.config.n_sectors,
        steps=300,
        seed=3,
        capture=lambda e, c: seen.append(e.positions.copy()),
    )
    assert len(seen) == len(doc["frames"])
    np.testing.assert_allclose(doc["frames"][-1]["pos"], seen[-1], atol=5e-4)
    r = doc["robot_radius"]
    assert doc["extent"] >= np.abs(np.array(doc["frames"][0]["pos"])).max() + r


def test_record_refuses_a_non_json_output(tmp_path, capsys):
    with pytest.raises(SystemExit):
        main(["record", "--out", str(tmp_path / "ep.gif")])
    assert "--out: expected a .json file" in capsys.readouterr().err
