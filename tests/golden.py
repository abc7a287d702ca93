"""Golden trajectory hashes: the behaviour a refactor must not change.

Each case runs an env (or the vector env) for a fixed number of steps under a
fixed, env-independent action sequence and hashes everything the user sees:
``state()`` after every step, observations, rewards, done flags and infos. The
stored hashes (``tests/data/golden.json``) were recorded before the step core
was split out of ``env.py``; a change that alters any trajectory fails
``tests/test_golden.py``. Re-record (only for a change that is *meant* to alter
trajectories, with an env version bump) with::

    python -m tests.golden --write
"""

from __future__ import annotations

import argparse
import hashlib
import json
import sqlite3
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

import segswarm
from segswarm.vector import SegregationVectorEnv

DATA = Path(__file__).parent / "data" / "golden.json"

# (name, config fields, steps): a spread of sizes, policies, sensing, observations,
# layouts, learner counts and finished-agent modes.
ENV_CASES: tuple[tuple[str, dict[str, Any], int], ...] = (
    ("2x5-default", {}, 120),
    ("4x10-florca", {"n_groups": 4, "robots_per_group": 10}, 150),
    (
        "3x10-paper-variant",
        {"n_groups": 3, "robots_per_group": 10, "policy_params": {"variant": "paper"}},
        150,
    ),
    (
        "3x8-goal-orca",
        {"n_groups": 3, "robots_per_group": 8, "scripted_policy": "goal-orca"},
        150,
    ),
    (
        "2x10-global-goalobs",
        {
            "n_groups": 2,
            "robots_per_group": 10,
            "sensing": "global",
            "observation": "paper+goal",
        },
        120,
    ),
    ("3x6-line", {"n_groups": 3, "robots_per_group": 6, "layout": "line"}, 120),
    ("4x5-k4-leave", {"n_groups": 4, "robots_per_group": 5, "n_learners": 4}, 150),
    (
        "4x5-k4-stay",
        {
            "n_groups": 4,
            "robots_per_group": 5,
            "n_learners": 4,
            "finished_agents": "stay",
        },
        150,
    ),
    ("3x4-all", {"n_groups": 3, "robots_per_group": 4, "n_learners": "all"}, 80),
    ("5x4-scripted", {"n_groups": 5, "robots_per_group": 4, "n_learners": 0}, 150),
    (
        "2x6-short-episodes",
        {"n_groups": 2, "robots_per_group": 6, "max_steps": 40},
        60,
    ),
)


def _digest_update(h: Any, value: Any) -> None:
    if isinstance(value, np.ndarray) and value.dtype == object:
        h.update(repr(value.shape).encode())
        _digest_update(h, list(value.ravel()))
    elif isinstance(value, np.ndarray):
        h.update(str(value.dtype).encode())
        h.update(np.ascontiguousarray(value).tobytes())
    elif isinstance(value, dict):
        for k in sorted(value):
            h.update(str(k).encode())
            _digest_update(h, value[k])
    elif isinstance(value, (list, tuple)):
        for v in value:
            _digest_update(h, v)
    else:
        h.update(repr(value).encode())


def env_case_hash(fields: dict[str, Any], steps: int, seed: int = 7) -> str:
    """Hash of one seeded episode (restarted when it ends) under fixed actions."""
    env = segswarm.parallel_env(**fields)
    actions = np.random.default_rng(seed + 1000).integers(
        0, env.config.n_sectors + 1, size=(steps, max(1, len(env.possible_agents)))
    )
    h = hashlib.sha256()
    obs, infos = env.reset(seed=seed)
    _digest_update(h, [obs, infos, env.state()])
    for t in range(steps):
        if env.episode_over:
            obs, infos = env.reset()
            _digest_update(h, ["reset", obs, infos, env.state()])
            continue
        act = {a: int(actions[t, i]) for i, a in enumerate(env.possible_agents)}
        out = env.step(act)
        _digest_update(h, [*out, env.state(), env.agents])
    return h.hexdigest()


def vector_case_hash(steps: int = 150) -> str:
    """Hash of a 3-world vector env with auto-resets (short episodes)."""
    venv = SegregationVectorEnv(3, n_groups=2, robots_per_group=5, max_steps=50)
    actions = np.random.default_rng(99).integers(0, 9, size=(steps, 3))
    h = hashlib.sha256()
    _digest_update(h, list(venv.reset(seed=3)))
    for t in range(steps):
        _digest_update(h, list(venv.step(actions[t])))
    return h.hexdigest()


# Columns that measure the machine, not the behaviour.
_TIMING = {"created", "env_version", "train_seconds", "train_fps", "eval_seconds"}
# Outcome columns added after the hashes were recorded, with the value every
# row held before them: a column holding only that value is left out, so rows
# that are the same apart from it hash the same (an episode ending so changes
# the hash).
_LATER_COLUMNS = {"obstacle": 0, "eval_protocol": 1}


def rows_hash(db: Path) -> dict[str, str]:
    """Hash of every result table in a runner database, timing columns left out.

    Read with plain sqlite3, so the hash does not depend on the runner's own API.
    """
    con = sqlite3.connect(str(db))
    out = {}
    try:
        # The runner's lease table is bookkeeping (empty after a run), not results.
        tables = [
            r[0]
            for r in con.execute("SELECT name FROM sqlite_master WHERE type='table'")
            if r[0] != "leases"
        ]
        for table in sorted(tables):
            cols = [r[1] for r in con.execute(f"PRAGMA table_info({table})")]
            keep = [c for c in cols if c not in _TIMING and not c.startswith("lease")]
            keep = [
                c
                for c in keep
                if c not in _LATER_COLUMNS
                or con.execute(
                    f"SELECT COUNT(*) FROM {table} WHERE {c} IS NOT ?",
                    (_LATER_COLUMNS[c],),
                ).fetchone()[0]
            ]
            rows = sorted(
                con.execute(f"SELECT {', '.join(keep)} FROM {table}").fetchall(),
                key=repr,
            )
            h = hashlib.sha256()
            h.update(repr(sorted(keep)).encode())
            for row in rows:
                h.update(repr(dict(zip(keep, row, strict=True))).encode())
            out[f"{table}:{len(rows)}"] = h.hexdigest()
    finally:
        con.close()
    return out


def preset_hashes(command: list[str]) -> dict[str, str]:
    """Run the tiny single-learner, MARL and suite presets through a CLI; hash rows."""
    out = {}
    for preset in ("tiny", "marl-tiny", "suite-tiny"):
        with tempfile.TemporaryDirectory() as tmp:
            subprocess.run(
                [*command, "--preset", preset, "--out", tmp],
                check=True,
                stdout=subprocess.DEVNULL,
                stderr=subprocess.DEVNULL,
            )
            dbs = sorted(Path(tmp).rglob("*.sqlite"))
            for table, digest in rows_hash(dbs[0]).items():
                out[f"preset:{preset}:{table}"] = digest
    return out


def compute() -> dict[str, str]:
    """Every case's hash."""
    out = {name: env_case_hash(fields, steps) for name, fields, steps in ENV_CASES}
    out["vector-3x(2x5)"] = vector_case_hash()
    return out


def main() -> None:
    """Print (or with ``--write`` store) the hashes."""
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--write", action="store_true")
    parser.add_argument(
        "--presets", action="store_true", help="also the tiny presets' rows (slow)"
    )
    args = parser.parse_args()
    hashes = compute()
    if args.presets:
        hashes.update(preset_hashes([sys.executable, "-m", "baselines", "run"]))
    print(json.dumps(hashes, indent=2))
    if args.write:
        DATA.parent.mkdir(exist_ok=True)
        DATA.write_text(json.dumps(hashes, indent=2, sort_keys=True) + "\n")


if __name__ == "__main__":
    main()
