"""Wall time of experiment presets on the process pool against Ray.

Each run is the command line end to end, in a fresh process and a fresh output
folder (``--no-report``): ``pool`` is ``--workers N``, ``ray-local`` is ``--ray
local`` (a private Ray started and stopped by the run: what a one-off run on a
laptop pays), ``ray-cluster`` is ``--ray ADDRESS`` against a Ray of N CPUs
started once beforehand (what a run pays on a running cluster). The modes take
turns, ``--repeat`` rounds, so a machine whose load drifts spreads it over all
of them; the median and the range of each are printed::

    python -m benchmarks.bench_ray --presets tiny,marl-tiny --workers 2 --repeat 3

Needs the ``[ray]`` and ``[train]`` extras.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

MODES = ("pool", "ray-local", "ray-cluster")

_HOLD = """
import sys, time, ray
ray.init(address="local", num_cpus=int(sys.argv[1]), include_dashboard=False)
print(ray.get_runtime_context().gcs_address, flush=True)
sys.stdin.read()  # until the benchmark closes our stdin
ray.shutdown()
"""


def _run(command: list[str], env: dict[str, str]) -> float:
    t0 = time.perf_counter()
    subprocess.run(
        command, check=True, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE
    )
    return time.perf_counter() - t0


def main(argv: list[str] | None = None) -> dict[str, dict[str, list[float]]]:
    """Time every preset in every mode; print a table (and JSON with --json)."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--presets", default="tiny,marl-tiny")
    parser.add_argument("--modes", default=",".join(MODES))
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--json", default=None, help="also write the times here")
    args = parser.parse_args(argv)
    presets = args.presets.split(",")
    modes = args.modes.split(",")
    unknown = set(modes) - set(MODES)
    if unknown:
        parser.error(f"--modes: unknown {sorted(unknown)}; choose from {MODES}")
    env = {k: v for k, v in os.environ.items() if k != "RAY_ADDRESS"}
    holder = None
    address = ""
    if "ray-cluster" in modes:
        holder = subprocess.Popen(
            [sys.executable, "-c", _HOLD, str(args.workers)],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            stderr=subprocess.DEVNULL,
            text=True,
            env=env,
        )
        assert holder.stdout is not None
        address = holder.stdout.readline().strip()
    times: dict[str, dict[str, list[float]]] = {
        p: {m: [] for m in modes} for p in presets
    }
    try:
        for _ in range(args.repeat):
            for preset in presets:
                for mode in modes:
                    extra = {
                        "pool": ["--workers", str(args.workers)],
                        "ray-local": ["--ray", "local"],
                        "ray-cluster": ["--ray", address],
                    }[mode]
                    with tempfile.TemporaryDirectory() as out:
                        command = [sys.executable, "-m", "baselines.run"]
                        command += ["--preset", preset, "--out", out, "--no-report"]
                        seconds = _run([*command, *extra], env)
                    times[preset][mode].append(seconds)
                    print(f"{preset:10s} {mode:12s} {seconds:7.1f} s", flush=True)
    finally:
        if holder is not None:
            assert holder.stdin is not None
            holder.stdin.close()
            holder.wait(timeout=60)
    print(f"\nwall time (s), median [min-max] of {args.repeat}:")
    print(f"{'preset':10s} " + " ".join(f"{m:>20s}" for m in modes))
    for preset in presets:
        cells = []
        for mode in modes:
            ts = times[preset][mode]
            cells.append(f"{statistics.median(ts):6.1f} [{min(ts):.0f}-{max(ts):.0f}]")
        print(f"{preset:10s} " + " ".join(f"{c:>20s}" for c in cells))
    if args.json:
        Path(args.json).write_text(json.dumps(times, indent=2) + "\n")
    return times


if __name__ == "__main__":
    main()
