"""Evaluation throughput: a suite row's test episodes, lone (protocol 1) vs batched (2).

    python -m benchmarks.bench_eval --task unassisted --setup 10r×3g --episodes 48 \\
        --policies keeper,net-sample,rule --worlds 1,8,16 --repeat 3

For each policy, the same seeded episodes run the way protocol 1 ran them (a
lone Gymnasium env, one episode after another, the policy called once per
observation) and through batched worlds (``--worlds``: the suite's protocol 2,
:func:`baselines.studies.suite.study.measure`); the rounds alternate so a
busy machine slows both alike. Reported: world-steps/s (the learner's steps,
summed over episodes) and the ratio to the lone run of the same round.
``net-sample`` is a randomly initialised 64,64 policy network sampling its
actions (PPO's tested form, with an untrained policy's short episodes:
``--net`` loads a kept PPO checkpoint instead).
"""

from __future__ import annotations

import argparse
import json
import time
from typing import Any

import numpy as np

from baselines.common import Setup, world_config
from baselines.learners.nets import (
    TeamGreedyPolicy,
    build_qnet,
    load_checkpoint,
    parse_hidden,
    team_policy_from_checkpoint,
)
from baselines.learners.seat_batch import seat_batch
from baselines.scoring.batched import evaluate as batched
from baselines.scoring.evaluate import evaluate as lone
from baselines.scoring.heuristics import make_heuristic
from baselines.scoring.rules import RulePolicy, start_vector
from segswarm.files import atomic_write_json
from segswarm.tasks import get_task


def _policy(name: str, task: str, config: Any, net: str) -> tuple[Any, Any]:
    """(the lone callable, the batched form's argument) of policy ``name``."""
    q, acts = config.n_sectors, config.action_set
    if name in ("keeper", "follow", "goal", "random"):
        made = make_heuristic(
            name, q, 0, action_set=acts, observation=config.observation
        )
        return made, made
    if name == "rule":
        rule = RulePolicy.for_config(start_vector(task, "prior"), config)
        return rule, rule
    if name == "net-sample":
        if net:
            pol = team_policy_from_checkpoint(load_checkpoint(net), mode="sample")
        else:
            import torch

            torch.manual_seed(0)
            obs = config.observation_size if hasattr(config, "observation_size") else 0
            model = build_qnet(obs, config.n_actions, parse_hidden("64,64"), "symlog")
            pol = TeamGreedyPolicy(model, config.observation, mode="sample")
        return (lambda o: int(pol(o))), pol
    raise SystemExit(f"unknown policy {name!r}")


def main(argv: list[str] | None = None) -> int:
    """Command line: time lone against batched evaluation."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    ap.add_argument("--task", default="unassisted")
    ap.add_argument("--setup", default="10r×3g")
    ap.add_argument("--episodes", type=int, default=48)
    ap.add_argument("--policies", default="keeper,net-sample,rule")
    ap.add_argument("--worlds", default="1,8,16")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--seed", type=int, default=1_000_000_000)
    ap.add_argument("--net", default="", help="a PPO checkpoint for net-sample")
    ap.add_argument("--out", default="", help="write the results as JSON here")
    args = ap.parse_args(argv)
    import torch

    torch.set_num_threads(1)  # as the suite evaluates: one thread per worker
    size = Setup.from_input(args.setup)
    setup = f"{size.robots}x{size.groups}"
    env = get_task(args.task).env_fields("test", setup)
    config = world_config({**size.env_fields(), **env})
    seeds = list(range(args.seed, args.seed + args.episodes))
    results = []
    for name in args.policies.split(","):
        single, batch_arg = _policy(name, args.task, _obs_sized(config), args.net)
        for rnd in range(args.repeat):
            t0 = time.perf_counter()
            recs = lone(single, size, args.episodes, seed=args.seed, **env)
            base = time.perf_counter() - t0
            steps = sum(r.steps for r in recs)
            row = {"policy": name, "round": rnd, "steps": steps, "lone_s": base}
            for w in (int(x) for x in args.worlds.split(",")):
                t0 = time.perf_counter()
                got = batched(seat_batch(batch_arg, w, 0), config, seeds, worlds=w)
                row[f"batched{w}_s"] = time.perf_counter() - t0
                assert sum(r.steps for r in got) > 0
            results.append(row)
            shown = ", ".join(
                f"{k[:-2]} {steps / v:,.0f} steps/s ({base / v:.2f}x)"
                for k, v in row.items()
                if k.endswith("_s")
            )
            print(f"{name} round {rnd}: {steps} steps; {shown}", flush=True)
    summary = {}
    for name in args.policies.split(","):
        rows = [r for r in results if r["policy"] == name]
        keys = [k for k in rows[0] if k.endswith("_s") and k != "lone_s"]
        summary[name] = {
            k[:-2]: float(np.median([r["lone_s"] / r[k] for r in rows])) for k in keys
        }
    print(json.dumps({"median ratio to lone": summary}, indent=1))
    if args.out:
        atomic_write_json(args.out, {"args": vars(args), "rounds": results})
    return 0


def _obs_sized(config: Any) -> Any:
    """``config`` with its observation size attached (for the random network)."""
    from segswarm.vector import SegregationVectorEnv

    venv = SegregationVectorEnv(1, config)
    shape = venv.single_observation_space.shape
    assert shape is not None
    size = shape[0]
    venv.close()
    object.__setattr__(config, "observation_size", size)
    return config


if __name__ == "__main__":
    raise SystemExit(main())
