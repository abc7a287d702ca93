"""Run a trained learner without torch: the Q-network's weights as numpy arrays.

:func:`export_npz` turns a Double DQN checkpoint (``.pt``) into an ``.npz`` of the
network's layers plus its config as JSON; :func:`load_policy` reads either form
(a ``.pt`` needs torch, an ``.npz`` only numpy) and returns an ``obs -> action``
callable that gives the same actions as :class:`baselines.learners.nets.GreedyPolicy`.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from baselines.common import atomic_write
from segswarm.policies.learned import (
    NumpyGreedyPolicy,
    load_npz,
    shipped_checkpoints,
    shipped_policy,
)

__all__ = [
    "NumpyGreedyPolicy",
    "export_npz",
    "load_policy",
    "shipped_checkpoints",
    "shipped_policy",
]


def export_npz(ckpt: dict[str, Any], path: str | Path) -> Path:
    """Write a checkpoint dict's network as ``.npz`` (atomically)."""
    sd = ckpt["state_dict"]
    layers = sorted(
        {int(k.split(".")[0]) for k in sd if k.endswith(".weight")},
    )
    arrays: dict[str, np.ndarray] = {}
    for i, idx in enumerate(layers):
        arrays[f"w{i}"] = sd[f"{idx}.weight"].numpy()
        arrays[f"b{i}"] = sd[f"{idx}.bias"].numpy()
    meta = {k: v for k, v in ckpt.items() if k != "state_dict"}
    arrays["meta"] = np.array(json.dumps(meta))

    def write(tmp: str) -> None:
        with open(tmp, "wb") as fh:
            np.savez(fh, **arrays)  # type: ignore[arg-type] # numpy stubs: allow_pickle

    return atomic_write(path, write)


def load_policy(path: str | Path) -> Any:
    """An ``obs -> action`` callable from a ``.npz`` (numpy) or ``.pt`` (torch).

    A ``.pt`` is any registered learner's checkpoint (:mod:`baselines.learners`
    finds the learner by its format and algorithm); it acts as in the studies'
    tests (a sampling policy seeded with 0).
    """
    path = Path(path)
    if path.suffix == ".pt":
        from baselines.learners import for_checkpoint
        from baselines.learners.nets import load_checkpoint

        ckpt = load_checkpoint(path)
        return for_checkpoint(ckpt).policy(ckpt, 0)
    return load_npz(path)


def main(argv: list[str] | None = None) -> int:
    """Command line: export a ``.pt`` checkpoint to ``.npz`` and a config JSON."""
    import argparse

    from baselines.learners.nets import load_checkpoint

    parser = argparse.ArgumentParser(description="Export a checkpoint for numpy.")
    parser.add_argument("checkpoint", help="a Double DQN .pt checkpoint")
    parser.add_argument("out", help="the .npz to write (a .json config beside it)")
    args = parser.parse_args(argv)
    ckpt = load_checkpoint(args.checkpoint)
    out = export_npz(ckpt, args.out)
    meta = {k: v for k, v in ckpt.items() if k != "state_dict"}
    out.with_suffix(".json").write_text(json.dumps(meta, indent=1) + "\n")
    print(f"wrote {out} and {out.with_suffix('.json')}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
