"""Helpers the baselines share: setups, env factories, seeds, CLI, logging.

Nothing here imports torch at module level, so the heuristics, the evaluation and
the analysis run without the ``[train]`` extra; torch helpers import it lazily.
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import functools
import json
import random
import time
import warnings
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TypeVar, get_args, get_origin, get_type_hints

import gymnasium
import numpy as np

import segswarm  # registers segswarm/Segregation-v1 on import
from segswarm.config import OBSERVATIONS, SegregationConfig
from segswarm.files import atomic_write as atomic_write  # the baselines write with it
from segswarm.setups import (
    ROBOTS_GROUPS,
    format_setup,
    parse_setup,
    parse_setup_key,
    setup_key,
)
from segswarm.tasks import task_config

ENV_ID = segswarm.ENV_ID  # the env the single-learner baselines train on

T = TypeVar("T")


# -- setups -------------------------------------------------------------------


@dataclass(frozen=True, order=True)
class Setup:
    """One world size of the paper's grid: robots per group x groups.

    Shown as ``"5r×2g"`` (:attr:`label`, the notation of
    :mod:`segswarm.setups`): two groups of five robots. Stored and named (result
    rows, checkpoint files, seeds) by its key :attr:`name`, ``"5x2"``.
    """

    robots: int
    groups: int

    @property
    def name(self) -> str:
        """The stored key, ``"{robots}x{groups}"``."""
        return setup_key(self.robots, self.groups)

    @property
    def label(self) -> str:
        """The display name, ``"{robots}r×{groups}g"``."""
        return format_setup(self.robots, self.groups)

    @classmethod
    def parse(cls, text: str) -> Setup:
        """Parse a stored key ``"5x2"`` or a display name ``"5r×2g"`` (no warning)."""
        return cls(*parse_setup_key(text))

    @classmethod
    def from_input(cls, text: str) -> Setup:
        """Parse a typed setup, ``"5r×2g"``.

        The untagged ``"5x2"`` (robots x groups) is read with a
        :class:`~segswarm.setups.SetupNotationWarning`.
        """
        return cls(*parse_setup(text, legacy_order=ROBOTS_GROUPS))

    def is_larger_or_equal(self, other: Setup) -> bool:
        """At least as many robots per group and as many groups as ``other``."""
        return self.robots >= other.robots and self.groups >= other.groups

    def env_fields(self) -> dict[str, int]:
        """The env config fields this setup fixes."""
        return {"robots_per_group": self.robots, "n_groups": self.groups}


# -- env factories --------------------------------------------------------------


def make_gym_env(setup: Setup, **fields: Any) -> gymnasium.Env:
    """The Gymnasium single-learner view of ``setup`` (``fields`` override more)."""
    kwargs: dict[str, Any] = {**setup.env_fields(), **fields}
    with warnings.catch_warnings():
        # -v1 on purpose (the default config, the fields on top): not the
        # "out of date" notice Gymnasium gives since -v2 exists
        warnings.filterwarnings(
            "ignore", message=".*is out of date", category=DeprecationWarning
        )
        return gymnasium.make(ENV_ID, **kwargs)


# -- training configs -----------------------------------------------------------

# Config fields that change where a run writes and what it shows, not what it
# learns: left out of the training config a saved learner must match.
COSMETIC_FIELDS = ("out", "progress", "tensorboard")


def training_config(cfg: Any) -> dict[str, Any]:
    """Everything that shapes a learner: its algorithm config and the env's defaults.

    A saved learner is reused only when this matches
    (:mod:`baselines.engine.checkpoints`): a changed hyper-parameter, or a changed env
    default, retrains it.
    """
    fields = {
        k: v for k, v in dataclasses.asdict(cfg).items() if k not in COSMETIC_FIELDS
    }
    return {"algorithm": type(cfg).__name__, "fields": fields, "env": env_defaults()}


def env_defaults() -> dict[str, Any]:
    """The env config's defaults as JSON values (a training config covers them)."""
    cfg = dataclasses.asdict(segswarm.SegregationConfig())
    loaded: dict[str, Any] = json.loads(json.dumps(cfg, sort_keys=True, default=repr))
    return loaded


# -- seeding --------------------------------------------------------------------


def seed_everything(seed: int) -> None:
    """Seed Python's, numpy's and (when installed) torch's global generators once."""
    random.seed(seed)
    np.random.seed(seed)
    try:
        import torch
    except ImportError:
        return
    torch.manual_seed(seed)


def derive_seed(*parts: int | str) -> int:
    """A stable 31-bit seed from ``parts`` (Python's ``hash`` is salted per run)."""
    import zlib

    return zlib.crc32(repr(parts).encode()) & 0x7FFFFFFF


# -- typed config <-> command line ------------------------------------------------


def field_(default: Any, help: str) -> Any:
    """A dataclass field with a default and the ``--help`` text of its option."""
    return dataclasses.field(default=default, metadata={"help": help})


def check_choices(cfg: Any, choices: Mapping[str, tuple[str, ...]]) -> None:
    """Raise, naming the field, unless each field in ``choices`` holds one of them."""
    for name, allowed in choices.items():
        if getattr(cfg, name) not in allowed:
            raise ValueError(f"{name} must be one of {allowed}: {getattr(cfg, name)!r}")


def check_at_least_one(cfg: Any, names: Iterable[str]) -> None:
    """Raise, naming the field, unless each of ``names`` is >= 1."""
    for name in names:
        if getattr(cfg, name) < 1:
            raise ValueError(f"{name} must be >= 1: got {getattr(cfg, name)}")


def check_interval(
    cfg: Any, name: str, low: float, high: float, bounds: str = "[]"
) -> None:
    """Raise, naming the field, unless field ``name`` lies from ``low`` to ``high``.

    ``bounds`` says which ends are in: ``"[]"``, ``"(]"``, ``"[)"`` or ``"()"``
    (``"(]"``: from just above ``low`` up to ``high`` included).
    """
    value = getattr(cfg, name)
    above = low <= value if bounds[0] == "[" else low < value
    below = value <= high if bounds[1] == "]" else value < high
    if not (above and below):
        raise ValueError(
            f"{name} must be in {bounds[0]}{low:g}, {high:g}{bounds[1]}: got {value}"
        )


def parse_json_object(text: str) -> dict[str, Any]:
    """A JSON object from the command line (``'{"learner_avoidance": "none"}'``)."""
    try:
        value = json.loads(text)
    except json.JSONDecodeError as err:
        raise argparse.ArgumentTypeError(f"expected a JSON object: {err}") from None
    if not isinstance(value, dict):
        raise argparse.ArgumentTypeError(f"expected a JSON object: got {text!r}")
    return value


def world_fields(task: str, env: Mapping[str, Any], **fields: Any) -> dict[str, Any]:
    """The env fields of a training world: ``task`` (if any), ``fields``, ``env``.

    Later entries win: the task's config, then ``fields`` (the algorithm's own
    options such as ``sensing``), then the ``env`` overrides. The result
    validates (a bad task name or field raises here, before any training).
    """
    out: dict[str, Any] = {"task": task} if task else {}
    out.update(fields)
    out.update(env)
    world_config(out)
    return out


#: A training config's ``observation``: '' (the task's, ``"paper"`` without a
#: task) or one of the env's observations.
OBSERVATION_CHOICES = ("", *OBSERVATIONS)


def resolve_observation(task: str, env: Mapping[str, Any], observation: str) -> str:
    """A training config's observation: ``observation``, or its world's if ''.

    ``''`` takes the observation the task (and the ``env`` overrides) define,
    so that a task on a map trains on its ``"+obstacles"`` observation.
    """
    if observation not in OBSERVATION_CHOICES:
        raise ValueError(
            f"observation must be one of {OBSERVATION_CHOICES}: {observation!r}"
        )
    if observation:
        return observation
    return world_config(world_fields(task, env)).observation


def world_config(fields: Mapping[str, Any]) -> SegregationConfig:
    """The config env ``fields`` describe (``task`` and ``split`` included)."""
    rest = {k: v for k, v in fields.items() if k not in ("task", "split")}
    if fields.get("task"):
        return task_config(str(fields["task"]), fields.get("split", "train"), **rest)
    return SegregationConfig.from_kwargs(**rest)


def parse_bool(text: str) -> bool:
    """``true/false``, ``1/0``, ``yes/no``, ``on/off`` (argparse's ``bool`` is not)."""
    low = text.lower()
    if low in ("1", "true", "yes", "on"):
        return True
    if low in ("0", "false", "no", "off"):
        return False
    raise argparse.ArgumentTypeError(f"expected a boolean: got {text!r}")


def add_dataclass_args(parser: argparse.ArgumentParser, cls: type) -> None:
    """One ``--field-name`` option per field of dataclass ``cls``, help included."""
    hints = get_type_hints(cls)
    for f in dataclasses.fields(cls):
        kind = hints[f.name]
        default = f.default
        if (
            default is dataclasses.MISSING
            and f.default_factory is not dataclasses.MISSING
        ):
            default = f.default_factory()
        conv: Callable[[str], Any]
        if kind is bool:
            conv = parse_bool
        elif kind is dict or get_origin(kind) is dict:
            conv = parse_json_object
        elif kind in (int, float, str):
            conv = kind
        elif _optional(kind) in (int, float):
            conv = functools.partial(_none_or, _optional(kind))
        else:
            conv = str
        parser.add_argument(
            "--" + f.name.replace("_", "-"),
            dest=f.name,
            type=conv,
            default=default,
            help=f"{f.metadata.get('help', '')} (default: {default!r})",
        )


def _optional(kind: Any) -> Any:
    """``X`` of an ``X | None`` type hint, else None."""
    args = get_args(kind)
    if len(args) == 2 and type(None) in args:
        return next(a for a in args if a is not type(None))
    return None


def _none_or(kind: Callable[[str], Any], text: str) -> Any:
    """``None`` for ``none`` (any case), else ``kind(text)``."""
    return None if text.strip().lower() == "none" else kind(text)


def dataclass_from_args(cls: type[T], ns: argparse.Namespace) -> T:
    """Build ``cls`` from the options :func:`add_dataclass_args` added."""
    names = {f.name for f in dataclasses.fields(cls)}  # type: ignore[arg-type]
    return cls(**{k: v for k, v in vars(ns).items() if k in names})


# -- logging --------------------------------------------------------------------


#: The training curves a learner's checkpoint keeps (:attr:`MetricLogger.curves`).
CURVE_METRICS = (
    "train/success_rate",
    "train/episode_reward",
    "train/entropy",
    "train/loss",
    "train/value_loss",
    "eval/success_rate",
)


class MetricLogger:
    """``train/``, ``eval/``, ``time/`` scalars to CSV and, if installed, TensorBoard.

    The CSV is long-form (``step,name,value``) so new metric names never change
    its header. With or without a folder, the logger keeps every
    :data:`CURVE_METRICS` value it logs in :attr:`curves`, ``name -> [steps,
    values]`` (one value per step: the last logged there); the trainers store
    that in the learner's checkpoint (``ckpt["curves"]``), so a kept learner
    carries its own training curve.
    """

    def __init__(self, log_dir: str | Path | None, tensorboard: bool = True) -> None:
        self.log_dir = Path(log_dir) if log_dir is not None else None
        self.curves: dict[str, list[list[float]]] = {}
        self._file: Any = None
        self._writer: Any = None
        self._tb: Any = None
        if self.log_dir is None:
            return
        self.log_dir.mkdir(parents=True, exist_ok=True)
        self._file = (self.log_dir / "metrics.csv").open("w", newline="")
        self._writer = csv.writer(self._file)
        self._writer.writerow(["step", "name", "value", "wall_time"])
        if tensorboard:
            try:
                from torch.utils.tensorboard import SummaryWriter
            except ImportError:  # tensorboard is optional
                return
            self._tb = SummaryWriter(str(self.log_dir))

    def log(self, metrics: Mapping[str, float], step: int) -> None:
        """Write scalar ``metrics`` at ``step``."""
        for name in CURVE_METRICS:
            if name in metrics:
                steps, values = self.curves.setdefault(name, [[], []])
                if steps and steps[-1] == step:  # logged again at a step: the last
                    values[-1] = float(metrics[name])
                else:
                    steps.append(int(step))
                    values.append(float(metrics[name]))
        if self._writer is None:
            return
        now = time.time()
        for name, value in metrics.items():
            self._writer.writerow([step, name, f"{float(value):.6g}", f"{now:.3f}"])
            if self._tb is not None:
                self._tb.add_scalar(name, float(value), step)
        self._file.flush()

    def close(self) -> None:
        """Flush and close."""
        if self._file is not None:
            self._file.close()
            self._file = None
        if self._tb is not None:
            self._tb.close()
            self._tb = None


# -- timing -------------------------------------------------------------------


class ForwardClock:
    """Adds up the wall time of a torch module's forward calls (forward hooks).

    The training scripts time their policy inside torchrl's collector with it:
    two hooks, ~1 µs a call.
    """

    def __init__(self, module: Any) -> None:
        self.seconds = 0.0
        self._t0 = 0.0
        module.register_forward_pre_hook(self._start)
        module.register_forward_hook(self._stop)

    def _start(self, *_: Any) -> None:
        self._t0 = time.perf_counter()

    def _stop(self, *_: Any) -> None:
        self.seconds += time.perf_counter() - self._t0


def stage_seconds(
    total: float,
    setup: float,
    env: float,
    policy: float,
    collect: float,
    **own: float,
) -> dict[str, float]:
    """Where a training run's wall time went, for its checkpoint's ``stage_seconds``.

    ``collect`` is the collector's whole time; its env and policy shares are
    split off, the rest is torchrl's plumbing (``collector``). ``own`` are the
    algorithm's own stages (replay, update...), in order; ``other`` is what no
    stage covers.
    """
    stages = {
        "setup": setup,
        "env": env,
        "policy": policy,
        "collector": collect - env - policy,
        **own,
    }
    stages["other"] = total - sum(stages.values())
    return stages


# -- explored states -------------------------------------------------------------


class DistinctCounter:
    """Count distinct observation vectors, with a memory cap.

    Each row, rounded to 1e-3 (sector counts are integers; ``paper+goal``'s goal
    features are floats), is stored as int64 bytes in a set. Past ``cap``
    distinct rows the set stops growing and :attr:`capped` is set: the count is
    then a lower bound.
    """

    def __init__(self, cap: int = 2_000_000) -> None:
        self.cap = cap
        self._seen: set[bytes] = set()
        self.capped = False

    def update(self, obs: np.ndarray) -> None:
        """Add a batch of observations, shape (..., d)."""
        arr = np.ascontiguousarray(
            np.rint(np.asarray(obs, dtype=np.float64) * 1000).astype(np.int64)
        )
        rows = np.unique(arr.reshape(-1, arr.shape[-1]), axis=0)
        for row in rows:
            if len(self._seen) >= self.cap:
                self.capped = True
                return
            self._seen.add(row.tobytes())

    def __len__(self) -> int:
        return len(self._seen)
