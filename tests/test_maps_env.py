"""Maps in the env: scripted swarms around obstacles, determinism, CLI, render."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

import segswarm
from segswarm.config import SegregationConfig
from segswarm.sim.maps import map_centres, resolve_map
from segswarm.sim.obstacles import obstacle_distance
from segswarm.sim.routes import Navigator, plan_grid


def _run(policy, world_map="doorway", steps=400, seed=0, nav=True, **kw):
    env = segswarm.parallel_env(
        n_groups=2, robots_per_group=5, n_learners=0, map=world_map,
        scripted_policy=policy, max_steps=steps, **kw,
    )  # fmt: skip
    env.reset(seed=seed)
    if not nav:
        env._episode.navigator = None  # the straight-line pull of the empty map
    cfg = env.config
    # Each robot's own radius: its clearance is measured past its own disc.
    radii = np.asarray(cfg.radii_by_group)[env.groups]
    worst = np.inf
    arrived = np.zeros(cfg.n_groups, bool)
    trace = []
    while not env.episode_over:
        env.step({})
        pos = env.positions
        trace.append(pos)
        d, _ = obstacle_distance(env._episode.map, pos)
        worst = min(worst, float((d - radii).min()))
        for g in range(cfg.n_groups):
            mean = np.linalg.norm(pos[env.groups == g] - env.goals[g], axis=1).mean()
            arrived[g] |= mean < cfg.r2
        if arrived.all():
            break
    return env, arrived, worst, np.array(trace)


@pytest.mark.parametrize("policy", ["fl-orca", "goal-orca"])
def test_scripted_groups_pass_the_doorway_without_touching_it(policy):
    env, arrived, worst, _ = _run(policy)
    assert arrived.all()
    assert env.obstacle_contacts_so_far == 0 and env.collisions_so_far == 0
    assert worst > 0.0  # every robot's disc kept off the walls, every step


@pytest.mark.parametrize("policy", ["fl-orca", "goal-orca"])
def test_groups_of_different_radii_pass_the_doorway_without_touching_it(policy):
    # A group of 0.1 m discs and one of 0.15 m discs: the map is built and
    # routed for the larger, each robot's ORCA obstacle lines and physics use
    # its own radius. Both arrive, no robot touches a wall or another robot.
    env, arrived, worst, _ = _run(policy, group_radii=(0.1, 0.15))
    assert env.config.radii_by_group == (0.1, 0.15)
    assert env._episode._grid.robot_radius == 0.15
    assert arrived.all()
    assert env.obstacle_contacts_so_far == 0 and env.collisions_so_far == 0
    assert worst > 0.0


def test_without_routes_the_groups_stay_behind_the_wall():
    # The straight-line pull drives the groups into the wall beside the gap:
    # the physics stops them there, and no group arrives.
    env, arrived, worst, _ = _run("goal-orca", nav=False, steps=200)
    assert not arrived.any()
    assert worst > -env.config.collision_slop


def test_same_seed_same_trajectory_on_a_map():
    a = _run("fl-orca", world_map="pillars", steps=60)[3]
    b = _run("fl-orca", world_map="pillars", steps=60)[3]
    assert np.array_equal(a, b)


def test_navigator_goes_straight_in_the_open_and_around_walls():
    cfg = SegregationConfig(n_groups=2, robots_per_group=10, n_learners=0,
                            map="doorway")  # fmt: skip
    m = resolve_map(cfg)
    starts, goals = map_centres(m, cfg)
    nav = Navigator(plan_grid(m, starts, goals, cfg.robot_radius), goals)
    # Group 0's goal is at (x, y0) right of the wall; the gap is at y = 0.
    gx, gy = goals[0]
    pos = np.array([[gx - 1.0, gy + 0.3], [-2.0, gy], [-0.5, 0.0]])
    unit, dist = nav.directions(pos, np.zeros(3, dtype=np.int64))
    to_goal = goals[0] - pos
    euclid = np.linalg.norm(to_goal, axis=1)
    # In sight of the goal: exactly the straight line.
    np.testing.assert_allclose(unit[0], to_goal[0] / euclid[0], atol=1e-12)
    assert dist[0] == pytest.approx(euclid[0])
    # Behind the wall (gy < 0): the route bends up towards the gap at y = 0,
    # and is longer than the straight line.
    assert gy < -0.5 and unit[1, 1] > 0.3 and dist[1] > euclid[1] + 0.1
    # In front of the gap: through it, towards +x.
    assert unit[2, 0] > 0.5
    np.testing.assert_allclose(np.linalg.norm(unit, axis=1), 1.0, atol=1e-12)


def test_swarm_report_on_a_map(tmp_path, capsys):
    from segswarm.cli import main

    js = tmp_path / "r.json"
    argv = ["swarm-report", "--robots", "5", "--groups", "2", "--seeds", "1",
            "--max-steps", "40", "--map", "pillars", "--policies", "goal-orca",
            "--json", str(js)]  # fmt: skip
    assert main(argv) == 0
    (row,) = json.loads(js.read_text())
    assert row["map"] == "pillars" and row["obstacle_contacts"] == 0
    head = capsys.readouterr().out.splitlines()[0].split()
    assert head[:3] == ["map", "obst", "policy"]  # the map's columns first
    from segswarm.report import format_table

    assert "| map | obstacle contacts |" in format_table([row])


def test_demo_draws_the_map(tmp_path):
    pytest.importorskip("pygame")
    iio = pytest.importorskip("imageio.v3")
    from segswarm.cli import main
    from segswarm.render import OBSTACLE_COLOUR

    out = tmp_path / "d.gif"
    argv = ["demo", "--groups", "2", "--robots-per-group", "5", "--steps", "4",
            "--map", "doorway", "--out", str(out)]  # fmt: skip
    assert main(argv) == 0
    assert iio.imread(out).shape[0] >= 2
    env = segswarm.parallel_env(n_groups=2, robots_per_group=5, map="doorway",
                                render_mode="rgb_array")  # fmt: skip
    env.reset(seed=0)
    frame = env.render()
    r = env._renderer
    # The wall at x = 0 above the gap is grey; the gap at (0, 0) is not.
    x, y = r._px(np.array([0.0, 1.5])).astype(int)
    assert tuple(frame[y, x]) == OBSTACLE_COLOUR
    x, y = r._px(np.array([0.0, 0.0])).astype(int)
    assert tuple(frame[y, x]) == (255, 255, 255)


def test_obstacle_contact_onsets_are_counted():
    # Every robot driven at full speed towards +x: the doorway's wall stops
    # most of them (onsets counted once per robot and obstacle while touching).
    env = segswarm.parallel_env(n_groups=2, robots_per_group=5, n_learners=0,
                                map="doorway")  # fmt: skip
    env.reset(seed=0)
    ep = env._episode
    push = np.tile([env.config.speed, 0.0], (env.config.n_robots, 1))
    touching = set()
    for _ in range(70):
        ep.advance(push)
        touching |= {tuple(x) for x in ep.last_obstacle_contacts.tolist()}
        d, _ = obstacle_distance(ep.map, ep.positions)
        assert d.min() >= env.config.robot_radius - env.config.collision_slop
    # Robots that do not line up with the gap meet the wall (obstacles 0 and
    # 1, the two halves); every pair seen touching started once at least.
    assert len(touching) >= 5
    assert env.obstacle_contacts_so_far >= len(touching)
    assert {o for _, o in touching} <= {0, 1}


# Robots 2-9 wait in two rows far from the scene (out of its r2).
OTHERS = [[-2.5 - 0.5 * i, y] for y in (-1.0, -1.8) for i in range(4)]


def _wall_scene(mate: bool, goal_direction: str = "straight"):
    # The doorway's upper wall fills x in [-0.1, 0.1], y in [0.6, 2.78]. The
    # learner (robot 0, radius 0.1) waits at x = -0.25, y = 1.5 and is driven
    # straight to a goal beyond the wall at 1 m/s: 0.1 m in the step, past the
    # x = -0.2 where its disc meets the wall's face. Its mate (robot 1) waits
    # 0.65 m behind it (within r2), or, without one, 2 m away (not).
    pos = np.array([[-0.25, 1.5], [-0.9 if mate else -2.25, 1.5], *OTHERS])
    goals = np.array([[4.0, 1.5], [4.0, -1.5]])
    env = segswarm.parallel_env(n_groups=2, robots_per_group=5, n_learners=1,
                                map="doorway", scripted_policy="goal-orca",
                                goal_direction=goal_direction)  # fmt: skip
    env.reset(seed=0, options={"positions": pos, "goals": goals,
                               "learner_robots": [0]})  # fmt: skip
    goal_action = env.config.n_sectors  # the action to the goal
    _, rew, term, _, info = env.step({"learner_0": goal_action})
    return env, rew["learner_0"], term["learner_0"], info["learner_0"]


@pytest.mark.parametrize("mate", [True, False], ids=["with-mate", "lost-too"])
def test_a_learner_touching_a_wall_fails_by_obstacle(mate):
    env, rew, term, info = _wall_scene(mate)
    # Obstacle outranks lost (no mate within r2 in the second scene).
    assert info["outcome"] == segswarm.Outcome.OBSTACLE
    assert term and rew == -env.config.reward_scale
    assert env.agents == []  # a terminal failure: the learner left
    assert env.obstacle_contacts_so_far >= 1


def test_the_goal_action_follows_the_route_around_the_wall():
    # The wall scene with goal_direction="route" (the default): the goal
    # action heads along the route towards the gap at y = 0 (down and right),
    # not into the wall, so the learner runs on; its velocity is the
    # navigator's direction at its start, at full speed.
    pos = np.array([[-0.25, 1.5], [-0.9, 1.5], *OTHERS])
    goals = np.array([[4.0, 1.5], [4.0, -1.5]])
    env = segswarm.parallel_env(n_groups=2, robots_per_group=5, n_learners=1,
                                map="doorway", scripted_policy="goal-orca",
                                observation="paper+goal")  # fmt: skip
    obs, _ = env.reset(seed=0, options={"positions": pos, "goals": goals,
                                        "learner_robots": [0]})  # fmt: skip
    unit, dist = env._episode.navigator.directions(pos[:1], np.array([0]))
    q = env.config.n_sectors
    # The observation's goal part is the route's direction and length.
    np.testing.assert_allclose(obs["learner_0"][2 * q : 2 * q + 2], unit[0], atol=1e-6)
    assert obs["learner_0"][2 * q + 2] == pytest.approx(dist[0], rel=1e-6)
    assert dist[0] > np.linalg.norm(goals[0] - pos[0]) + 0.5  # a detour
    assert unit[0, 1] < -0.5 and unit[0, 0] > 0  # towards the gap below
    np.testing.assert_allclose(
        env._episode.learner_velocities(np.array([0]), np.array([q]))[0],
        env.config.speed * unit[0],
    )
    _, _, term, _, info = env.step({"learner_0": q})
    assert info["learner_0"]["outcome"] == segswarm.Outcome.RUNNING
    assert not term["learner_0"]


def test_goal_direction_is_the_same_on_the_empty_map():
    # No obstacles, no route: "route" and "straight" run bit-identical episodes.
    def run(goal_direction):
        env = segswarm.parallel_env(n_groups=2, robots_per_group=5,
                                    observation="paper+goal",
                                    goal_direction=goal_direction)  # fmt: skip
        obs, _ = env.reset(seed=4)
        out = [obs["learner_0"]]
        while env.agents:
            obs, *_ = env.step({"learner_0": env.config.n_sectors})
            out.extend(obs.values())
        return np.array(out), env.positions

    (a, pa), (b, pb) = run("route"), run("straight")
    assert a.tobytes() == b.tobytes() and pa.tobytes() == pb.tobytes()


def test_obstacle_outcome_never_happens_on_the_empty_map():
    # The same drive on the empty map: no wall, the learner runs on.
    pos = np.array([[-0.25, 1.5], [-0.9, 1.5], *OTHERS])
    env = segswarm.parallel_env(n_groups=2, robots_per_group=5, n_learners=1)
    goals = np.array([[4.0, 1.5], [4.0, -1.5]])
    env.reset(seed=0, options={"positions": pos, "learner_robots": [0],
                               "goals": goals})  # fmt: skip
    _, _, term, _, info = env.step({"learner_0": env.config.n_sectors})
    assert info["learner_0"]["outcome"] == segswarm.Outcome.RUNNING
    assert not term["learner_0"]


def _doorway(**params):
    env = segswarm.parallel_env(n_groups=2, robots_per_group=5, n_learners=0,
                                map="doorway", policy_params=params)  # fmt: skip
    env.reset(seed=0)
    return env


@pytest.mark.parametrize("slack", [0.5, 1e3], ids=["default", "no-detour-rule"])
def test_a_straggler_behind_the_wall_follows_its_route_to_its_group(slack):
    # Four robots of group 0 near their goal right of the wall, the fifth
    # left of it, against the wall just below the gap. Its straight pull to
    # the centroid points into the wall, its route round through the gap: a
    # detour, so it follows the route and is through at once. Without the
    # rule (a slack no detour exceeds) the pull pins it against the wall.
    env = _doorway(detour_slack=slack)
    pos = env.positions.copy()
    g0 = np.flatnonzero(env.groups == 0)
    gx, gy = env.goals[0]
    pos[g0[:4]] = [[gx - a, gy + b] for a in (1.5, 2.1) for b in (-0.4, 0.4)]
    pos[g0[4]] = (-0.3, -1.0)
    env.reset(seed=0, options={"positions": pos})
    xs = []
    for _ in range(100):
        env.step({})
        xs.append(env.positions[g0[4], 0])
    assert env.obstacle_contacts_so_far == 0
    if slack == 0.5:
        assert xs[59] > 0.0  # through the gap within 6 s
    else:
        assert max(xs) < -0.2  # still pinned behind the wall after 10 s


@pytest.mark.parametrize("angle", [60.0, 0.0], ids=["default", "disabled"])
def test_robots_queueing_for_one_passage_raise_no_conflict(angle):
    # Robot a of group 0 behind robot b of group 1, both in front of the gap
    # and routed through it; b stands still (it queues). b is ahead, near
    # and slow, which raises a's conflict flag in the open; on a map its
    # route runs a's way, so it does not (unless same_way_angle=0).
    env = _doorway(same_way_angle=angle)
    pos = env.positions.copy()
    a = int(np.flatnonzero(env.groups == 0)[0])
    b = int(np.flatnonzero(env.groups == 1)[0])
    pos[a], pos[b] = (-1.5, 0.0), (-0.8, 0.0)
    env.reset(seed=0, options={"positions": pos})
    ep = env._episode
    view = ep.policy_view()
    ghat, _ = view.nav.directions(view.positions, view.groups)
    assert ghat[a] @ ghat[b] > math.cos(math.radians(60.0))  # the same way
    ep.policy.preferred(view)
    assert ep.policy.conflict[a] == (angle == 0.0)
