"""Same seed, same training, bit for bit: in one process and across processes.

Every baseline trains a tiny run (several batched worlds, random frames then
learning) twice here and once in a fresh interpreter; the digest covers the
final weights and what the run saw (its logged training metrics, episodes,
updates, explored states).
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("torch")
pytest.importorskip("torchrl")

ALGOS = ("ddqn", "iql", "vdn", "qmix", "mappo", "ippo")
ROOT = Path(__file__).resolve().parents[2]


def run_digest(algo: str, out: str) -> str:
    """Train ``algo`` tiny, seeded; the sha256 of its weights and its log."""
    import hashlib

    from baselines.learners import ddqn
    from baselines.learners import ppo as marl_ppo
    from baselines.learners import value as marl_value

    common = dict(seed=4, progress=False, tensorboard=False, out=out)
    if algo == "ddqn":
        cfg: object = ddqn.DDQNConfig(
            setup="5x2",
            total_frames=360,
            worlds=6,
            frames_per_batch=60,
            init_random_frames=120,
            updates_per_frame=0.05,
            batch_size=16,
            eval_every=240,
            eval_episodes=1,
            **common,
        )
        ckpt = ddqn.train(cfg)  # type: ignore[arg-type]
    elif algo in marl_value.ALGOS:
        cfg = marl_value.MARLValueConfig(
            algo=algo,
            total_frames=360,
            worlds=6,
            frames_per_batch=60,
            init_random_frames=120,
            updates_per_frame=0.05,
            batch_size=16,
            eval_episodes=1,
            **common,
        )
        ckpt = marl_value.train(cfg)  # type: ignore[arg-type]
    else:
        cfg = marl_ppo.MARLPPOConfig(
            algo=algo,
            total_frames=240,
            worlds=6,
            frames_per_batch=120,
            epochs=2,
            minibatch_size=64,
            eval_episodes=1,
            **common,
        )
        ckpt = marl_ppo.train(cfg)  # type: ignore[arg-type]
    h = hashlib.sha256()
    for key in ("state_dict", "mixer_state_dict", "critic_state_dict"):
        for name, tensor in sorted(ckpt.get(key, {}).items()):
            h.update(name.encode())
            h.update(tensor.numpy().tobytes())
    for key in ("frames", "updates", "episodes", "explored_states", "final_eval"):
        h.update(repr(ckpt.get(key)).encode())
    # What the run logged, bar the clocks.
    rows = (Path(out) / "metrics.csv").read_text().splitlines()[1:]
    for row in rows:
        step, name, value, _ = row.split(",")
        if not name.startswith("time/"):
            h.update(f"{step},{name},{value}".encode())
    return h.hexdigest()


@pytest.fixture(scope="module")
def in_process(tmp_path_factory):
    out = {}
    for algo in ALGOS:
        runs = [run_digest(algo, str(tmp_path_factory.mktemp(algo))) for _ in "ab"]
        out[algo] = runs
    return out


@pytest.mark.parametrize("algo", ALGOS)
def test_same_seed_same_run_twice_in_one_process(in_process, algo):
    first, second = in_process[algo]
    assert first == second


def test_same_seed_same_run_in_another_process(in_process, tmp_path):
    code = (
        "import sys; from tests.baselines.test_training_determinism import "
        "run_digest, ALGOS; "
        "print(' '.join(run_digest(a, sys.argv[1] + '/' + a) for a in ALGOS))"
    )
    done = subprocess.run(
        [sys.executable, "-c", code, str(tmp_path)],
        cwd=ROOT,
        capture_output=True,
        text=True,
        check=True,
    )
    other = done.stdout.split()[-len(ALGOS) :]
    assert other == [in_process[a][0] for a in ALGOS]
