"""Fixtures of the baselines' tests: a stand-in for Ray, a staggered team episode."""

from __future__ import annotations

import contextlib
import sys

import numpy as np
import pytest


class Ref:
    """A hashable stand-in for a Ray ObjectRef."""

    def __init__(self, value):
        self.value = value


class FakeRay:
    """Just enough of Ray's API, run synchronously, to drive the --ray path."""

    class exceptions:  # stands in for the module ray.exceptions
        class RayError(Exception):
            pass

        class RayTaskError(RayError):
            pass

    def __init__(self):
        self.address = None
        self.cpus = None
        self.retries = None
        self.runtime_env = None
        self.running = False
        self.shipped = []  # every task sent to a "remote" worker

    def is_initialized(self):
        return self.running

    def init(self, address=None, runtime_env=None, include_dashboard=None):
        self.address = address
        self.runtime_env = runtime_env
        self.running = True

    def shutdown(self):
        self.running = False

    def cluster_resources(self):
        return {"CPU": 1.0}

    def remote(self, num_cpus, max_retries):
        self.cpus = num_cpus
        self.retries = max_retries
        shipped = self.shipped

        def wrap(fn):
            class Remote:
                @staticmethod
                def remote(*args):
                    shipped.append(args[0])
                    return Ref(fn(*args))

            return Remote

        return wrap

    def wait(self, refs, num_returns=1, timeout=None):
        return refs[:num_returns], refs[num_returns:]

    def get(self, ref):
        return ref.value

    def cancel(self, ref, force=False):
        pass


@pytest.fixture
def fake_ray(monkeypatch):
    """``import ray`` gives a synchronous stand-in for the test's duration."""
    # torchrl's modules probe for ray when first imported: let them see none,
    # whichever test of this worker is the first to train.
    with contextlib.suppress(ImportError):
        import baselines.learners.ddqn
        import baselines.learners.ppo
        import baselines.learners.value  # noqa: F401
    fake = FakeRay()
    monkeypatch.setitem(sys.modules, "ray", fake)
    return fake


def staggered_scene():
    """learner_0 has no mate within r2 (lost at step 1); learner_1 goes on."""
    pos = np.stack([60.0 + 5.0 * np.arange(10), np.full(10, -60.0)], axis=1)
    pos[0] = (0.0, 0.0)
    pos[5:10] = [(10.0 + 0.4 * i, 0.0) for i in range(5)]  # learner_1's group
    return {"positions": pos, "learner_robots": [0, 6]}


@pytest.fixture(scope="module")
def staggered():
    """9 rows of one team world on the staggered scene (episodes of 6 steps).

    learner_0 takes action 3, learner_1 heads for its goal (action 8); the
    second episode (rows 6-8) starts from a random scene.
    """
    torch = pytest.importorskip("torch")
    from baselines.learners.torchrl_env import TeamTorchEnv
    from baselines.teams import Team, team_transitions

    env = TeamTorchEnv(
        1, **Team.parse("5x2/k2/one-per-group").env_fields(), max_steps=6
    )
    env.set_reset_options(staggered_scene())
    env.set_seed(0)

    def policy(td):
        td["learner", "action"] = torch.tensor([[3, 8]])
        return td

    data = env.rollout(9, policy, break_when_any_done=False)
    return team_transitions(data)
