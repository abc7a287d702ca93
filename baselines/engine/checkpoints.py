"""Learner checkpoints: what a saved learner records, and when it is reused.

A task that trains saves its learner with a record of what it was trained for
(:func:`provenance`: preset, policy, training setup, repetition, seed, a hash
of the training config). :func:`learner_checkpoint` reuses a saved learner only
if that record matches its task; anything else is retrained with a
:class:`~baselines.engine.results.GridWarning`, or refused.
"""

from __future__ import annotations

import hashlib
import json
import warnings
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

from baselines.engine.executors import refuse_if_orphaned
from baselines.engine.results import GridWarning

if TYPE_CHECKING:
    from baselines.engine.grid import Task


def training_cells(ckpt: Mapping[str, Any]) -> dict[str, Any]:
    """A learner's training columns of a results row, from its checkpoint.

    They are :data:`~baselines.engine.results.TRAINING_COLUMNS`.
    """
    return {
        "train_frames": ckpt["frames"],
        "train_seconds": ckpt["train_seconds"],
        "train_fps": ckpt["fps"],
    }


def config_hash(config: Mapping[str, Any]) -> str:
    """A short hash of a JSON-able training config (key order does not matter)."""
    text = json.dumps(config, sort_keys=True, default=repr)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def provenance(task: Task, config: Mapping[str, Any]) -> dict[str, Any]:
    """What a learner of ``task`` trained with ``config`` records about itself."""
    return {
        "preset": task.preset,
        "policy": task.policy,
        "train": task.train,
        "repetition": task.repetition,
        "seed": task.seed,
        "config_hash": config_hash(config),
        # The config itself (JSON values), to name the fields that differ.
        "config": json.loads(json.dumps(config, sort_keys=True, default=repr)),
    }


#: Algorithm config fields added after learners were kept, with the value that
#: does what the code did before each existed (and is its default). A kept
#: learner whose record lacks such a field is reused when the field is wanted
#: at that value. Add a field here when you add it to an algorithm's config;
#: a test checks each value against the dataclass's default.
ADDED_FIELDS: dict[str, dict[str, Any]] = {
    "MARLPPOConfig": {
        "entropy_coef_end": None,
        "kickstart": "",
        "kickstart_frames": 20_000,
        "kickstart_epochs": 20,
        "kickstart_lr": None,
        "kickstart_coef": 0.0,
        "critic_warmup": 0,
    },
    "DDQNConfig": {"keep": "final"},
}

_ABSENT = object()


def _flat(value: Any, prefix: str = "") -> dict[str, Any]:
    # An empty mapping below the top is a value of its own, not an absence.
    if isinstance(value, Mapping) and (value or not prefix):
        out: dict[str, Any] = {}
        for k, v in value.items():
            out.update(_flat(v, f"{prefix}{k}."))
        return out
    return {prefix.rstrip("."): value}


def mismatches(ckpt: Mapping[str, Any], want: Mapping[str, Any]) -> dict[str, Any]:
    """``field: (saved, wanted)`` where a checkpoint's record differs from ``want``.

    A config field the saved record lacks does not count when it is an env
    field (each is added with the default that reproduces the env before it)
    or an algorithm field of :data:`ADDED_FIELDS` wanted at its listed value:
    either was added after the learner was saved and does what the code did.
    """
    saved = ckpt.get("provenance")
    if not isinstance(saved, Mapping):
        return {"provenance": ("none recorded", "this task's")}
    bad = {
        k: (saved.get(k), v)
        for k, v in want.items()
        if k != "config" and saved.get(k) != v
    }
    if "config_hash" in bad:
        config = want["config"]
        old, new = _flat(saved.get("config", {})), _flat(config)
        added = ADDED_FIELDS.get(config.get("algorithm", ""), {})
        fields = {
            f"config.{k}": (old.get(k, "absent"), new.get(k, "absent"))
            for k in sorted(old.keys() | new.keys())
            if old.get(k, _ABSENT) != new.get(k, _ABSENT)
            and not _added(k, old, new, added)
        }
        if not fields:
            # Only fields added to the config since it was saved differ, at
            # the values that do what the code did before they existed.
            del bad["config_hash"]
        bad.update(fields)
    return bad


def _added(
    key: str,
    saved: Mapping[str, Any],
    wanted: Mapping[str, Any],
    added: Mapping[str, Any],
) -> bool:
    """A field the saved record lacks, added since at its old behaviour's value.

    Every env config field is added with the default that reproduces what the
    env did before it existed (the golden trajectories check it), so a learner
    saved before the field existed trained in the same world; an algorithm
    field likewise when it is in :data:`ADDED_FIELDS` and wanted at its value.
    """
    if key in saved:
        return False
    if key.startswith("env."):
        return True
    name = key.removeprefix("fields.")
    return (
        key.startswith("fields.")
        and name in added
        and wanted.get(key, _ABSENT) == added[name]
    )


def learner_checkpoint(
    task: Task, train: Callable[[], dict[str, Any]], config: Mapping[str, Any]
) -> tuple[dict[str, Any], bool]:
    """The task's learner: shipped with it, saved by an earlier run, or trained now.

    A saved learner is reused only if its record (:func:`provenance`) matches
    the task's preset, policy, training setup, repetition, seed and the hash of
    ``config`` - every setting that affects training. One that does not, or a
    file that cannot be read as a segswarm checkpoint, is retrained with a
    :class:`GridWarning` (``task.on_mismatch == "refuse"``: a ``ValueError``
    naming the file and the fields). A learner trained now is saved at
    ``task.checkpoint`` when the task has one (local workers share the
    driver's disk), unless the worker's driver has died meanwhile.

    Args:
        task: The task.
        train: Trains the learner; returns its checkpoint dict.
        config: The training config (JSON values): the algorithm's config
            fields and the env settings it trains on.

    Returns:
        ``(checkpoint, for_driver)``: ``for_driver`` is true when the learner
        was trained here and not saved (the driver saves it).
    """
    want = provenance(task, config)
    where = task.checkpoint or "shipped with the task"
    ckpt = task.preloaded
    if ckpt is None and task.checkpoint and Path(task.checkpoint).exists():
        from baselines.learners.nets import load_checkpoint

        try:
            ckpt = load_checkpoint(task.checkpoint)
        except ValueError as err:
            if task.on_mismatch == "refuse":
                raise
            warnings.warn(f"{err}: retraining it", GridWarning, stacklevel=2)
    if ckpt is not None:
        bad = mismatches(ckpt, want)
        if not bad:
            return ckpt, False
        text = ", ".join(
            f"{k} (saved {a!r}, wanted {b!r})" for k, (a, b) in bad.items()
        )
        if task.on_mismatch == "refuse":
            raise ValueError(
                f"checkpoint {where} does not match its task: {text}; delete it, "
                "use another --out, or let the runner retrain it"
            )
        warnings.warn(
            f"checkpoint {where} does not match its task: {text}: retraining it",
            GridWarning,
            stacklevel=2,
        )
    ckpt = {**train(), "provenance": want}
    if task.checkpoint:
        from baselines.learners.nets import save_checkpoint

        save_checkpoint(ckpt, task.checkpoint, before_rename=refuse_if_orphaned)
        return ckpt, False
    return ckpt, True
