"""The numpy greedy Q-network (segswarm.policies.learned), by hand-computed values."""

from __future__ import annotations

import json

import numpy as np
import pytest

from segswarm.policies.learned import (
    NumpyGreedyPolicy,
    load_npz,
    shipped_checkpoints,
    shipped_policy,
)

# A 2 -> 2 -> 3 network: hidden = relu(W0 x + b0), Q = W1 hidden + b1.
W0 = np.array([[1.0, -1.0], [0.5, 2.0]], dtype=np.float32)
B0 = np.array([0.0, -1.0], dtype=np.float32)
W1 = np.array([[1.0, 0.0], [0.0, 1.0], [-1.0, 1.0]], dtype=np.float32)
B1 = np.array([0.0, 0.5, 0.0], dtype=np.float32)


def net(transform="none"):
    return NumpyGreedyPolicy([W0, W1], [B0, B1], transform, {"observation": "paper"})


def test_q_values_by_hand():
    # x = (2, 1): hidden = relu(2 - 1, 1 + 2 - 1) = (1, 2); Q = (1, 2.5, 1).
    q = net().q_values(np.array([2.0, 1.0]))
    np.testing.assert_allclose(q, [1.0, 2.5, 1.0])
    assert net()(np.array([2.0, 1.0])) == 1
    # x = (-1, 0): hidden = relu(-1, -1.5) = (0, 0); Q = b1 -> action 1.
    np.testing.assert_allclose(net().q_values(np.array([-1.0, 0.0])), [0.0, 0.5, 0.0])


def test_symlog_input_transform():
    # symlog(x) = sign(x) log(1 + |x|): (e - 1, 0) -> (1, 0); hidden = relu(1, -0.5).
    x = np.array([np.e - 1.0, 0.0])
    np.testing.assert_allclose(net("symlog").q_values(x), [1.0, 0.5, -1.0], rtol=1e-6)
    np.testing.assert_allclose(net().q_values(x)[0], np.e - 1.0, rtol=1e-6)


def test_batch_of_observations():
    q = net().q_values(np.array([[2.0, 1.0], [-1.0, 0.0]]))
    assert q.shape == (2, 3) and q.argmax(axis=1).tolist() == [1, 1]


def test_load_npz_round_trip(tmp_path):
    meta = {"config": {"obs_transform": "symlog", "observation": "paper+goal"}}
    path = tmp_path / "tiny.npz"
    np.savez(path, w0=W0, b0=B0, w1=W1, b1=B1, meta=json.dumps(meta))
    policy = load_npz(path)
    assert policy.symlog and policy.observation == "paper+goal"
    x = np.array([3.0, -0.5])
    np.testing.assert_allclose(policy.q_values(x), net("symlog").q_values(x))


def test_shipped_learners_load_and_act():
    found = shipped_checkpoints()
    assert {"ddqn-5x1", "ddqn-5x2"} <= set(found)
    policy = shipped_policy("ddqn-5x2")
    assert policy.observation == "paper"
    assert policy.weights[0].shape[1] == 16  # 2q sector counts
    action = policy(np.zeros(16, dtype=np.float32))
    assert 0 <= action < 9 and policy.q_values(np.zeros(16)).shape == (9,)


def test_unknown_shipped_learner():
    with pytest.raises(ValueError, match="ddqn-5x2"):
        shipped_policy("no-such-learner")


def test_a_foreign_npz_names_the_file_and_what_it_lacks(tmp_path):
    path = tmp_path / "weights.npz"
    np.savez(path, layer0=W0, bias0=B0)
    with pytest.raises(
        ValueError, match=r"weights\.npz .*missing \['meta', 'w0', 'b0'\]"
    ):
        load_npz(path)
    np.savez(path, w0=W0, b0=B0, w1=W1, meta="{}")
    with pytest.raises(ValueError, match=r"missing \['b1'\]"):
        load_npz(path)
    np.savez(path, w0=W0, b0=B0, meta="not json")
    with pytest.raises(ValueError, match=r"weights\.npz: its meta is not"):
        load_npz(path)
    path.write_bytes(b"garbage" * 10)
    with pytest.raises(ValueError, match=r"weights\.npz is not an \.npz file"):
        load_npz(path)


def test_a_network_for_another_action_count_is_refused_at_load(tmp_path):
    # 16 inputs, 3 outputs: not a network for the 9 actions of 8 sectors.
    w0, w1 = np.zeros((4, 16), np.float32), np.zeros((3, 4), np.float32)
    arrays = {"w0": w0, "b0": np.zeros(4), "w1": w1, "b1": np.zeros(3)}
    path = tmp_path / "three.npz"
    meta = {"config": {"obs_transform": "none"}, "obs_size": 16, "n_actions": 9}
    np.savez(path, **arrays, meta=json.dumps(meta))
    with pytest.raises(ValueError, match=r"3 outputs but its meta records .* 9"):
        load_npz(path)
    meta.pop("n_actions")
    np.savez(path, **arrays, meta=json.dumps(meta))
    assert load_npz(path).q_values(np.zeros(16)).shape == (3,)
    with pytest.raises(
        ValueError, match=r"three\.npz: .*3 outputs but the env has .* 9"
    ):
        load_npz(path, n_actions=9)
    with pytest.raises(ValueError, match="layer 1 takes 4 inputs, layer 0 gives 5"):
        np.savez(path, **{**arrays, "w0": np.zeros((5, 16)), "b0": np.zeros(5)},
                 meta=json.dumps(meta))  # fmt: skip
        load_npz(path)


def test_a_shipped_learner_is_checked_against_the_env():
    with pytest.raises(ValueError, match=r"9 outputs but the env has .* 7"):
        shipped_policy("ddqn-5x2", n_actions=7)
    assert shipped_policy("ddqn-5x2", n_actions=9, obs_size=16)(np.zeros(16)) < 9
