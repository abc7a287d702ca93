"""The learners: one module per algorithm, found by name through one registry.

Every study, report and tool finds an algorithm here (:func:`get_learner`), never
by its name in an ``if``. A :class:`Learner` entry names the module that holds
the algorithm; that module exports, besides its config class and ``main``
(its own command line, ``python -m baselines train NAME``):

* ``make_config(learner, seed, where, overrides)``: the training config of one
  run - ``where`` is the setup (``"5x2"``) of a learner that takes one seat
  among the scripted robots (``seats="one"``), or the team (``"5x2/k2/random"``)
  of a team algorithm (``seats="team"``);
* ``train(cfg)``: train, return the checkpoint dict;
* ``trained_policy(learner, ckpt, seed)``: the tested policy of a checkpoint -
  ``obs -> action`` for one seat, a team policy for a team;
* ``CONFIG``: its config class (a checkpoint's recorded ``config`` rebuilds it);
* optionally ``ACTING`` and ``acting_policy(learner, ckpt, mode, seed)``: other
  ways its checkpoints can act (re-tests: ``epsilon``, ``greedy``, ``sample``).

Modules are imported only when an entry is used, so presets and reports load
without torch. :func:`register` adds an entry (the tests register a toy
learner this way); :data:`LEARNERS` holds the built-in ones:

========  =====  ===========================================================
name      seats  algorithm
========  =====  ===========================================================
ddqn      one    Double DQN (:mod:`baselines.learners.ddqn`), the paper's
ppo       one    PPO, as IPPO with one learner (:mod:`baselines.learners.ppo`)
iql       team   independent Q-learning (:mod:`baselines.learners.value`)
vdn       team   value decomposition (:mod:`baselines.learners.value`)
qmix      team   QMIX (:mod:`baselines.learners.value`)
mappo     team   PPO with a centralised critic (:mod:`baselines.learners.ppo`)
ippo      team   independent PPO (:mod:`baselines.learners.ppo`)
rule-     one    the searched floor: CMA-ES over a memoryless rule family
search           (:mod:`baselines.learners.rule_search`)
imitation one    the scripted policy imitated from the learner's observation
                 (DAgger; :mod:`baselines.learners.imitation`), a reference
========  =====  ===========================================================

A preset holds each learner's config overrides under the learner's
``settings`` key; learners of one family share it (``value``: IQL, VDN, QMIX).
"""

from __future__ import annotations

import importlib
from collections.abc import Mapping
from dataclasses import dataclass
from types import ModuleType
from typing import Any, Literal

SEATS = ("one", "team")


@dataclass(frozen=True)
class Learner:
    """One registered algorithm, as the studies see it.

    Attributes:
        name: The name presets and result rows use (``policy`` column).
        module: The module holding the algorithm (imported when used).
        seats: ``"one"``: one learner among scripted robots, trained on a
            setup; ``"team"``: k learners, trained on a team.
        settings: The preset key holding its config overrides.
        algo: The module's ``algo`` field where one module holds several
            algorithms (``""``: none).
        format: The checkpoint format its ``train`` writes (``"format"`` key).
        title: Its name in prose (reports).
    """

    name: str
    module: str
    seats: Literal["one", "team"]
    settings: str
    algo: str = ""
    format: str = ""
    title: str = ""

    def __post_init__(self) -> None:
        """Validate the entry, naming the field."""
        if self.seats not in SEATS:
            raise ValueError(f"seats must be one of {SEATS}: {self.seats!r}")
        if not self.name or not self.module or not self.settings:
            raise ValueError(f"name, module and settings are required: {self}")

    def api(self) -> ModuleType:
        """The algorithm's module."""
        return importlib.import_module(self.module)

    def config(self, seed: int, where: str, overrides: Mapping[str, Any]) -> Any:
        """The training config of one run on ``where`` (a setup or a team)."""
        return self.api().make_config(self, seed, where, dict(overrides))

    def train(self, cfg: Any) -> dict[str, Any]:
        """Train; the checkpoint dict."""
        ckpt: dict[str, Any] = self.api().train(cfg)
        return ckpt

    def policy(self, ckpt: dict[str, Any], seed: int) -> Any:
        """The tested policy of a checkpoint (its sampling seeded by ``seed``)."""
        return self.api().trained_policy(self, ckpt, seed)

    def restore_config(self, fields: Mapping[str, Any]) -> Any:
        """The config a checkpoint recorded (its ``config`` dict), rebuilt."""
        return self.api().CONFIG(**fields)

    def acting_modes(self) -> tuple[str, ...]:
        """The other ways its checkpoints can act (``acting``)."""
        return tuple(getattr(self.api(), "ACTING", ()))

    def acting(self, ckpt: dict[str, Any], mode: str, seed: int) -> Any:
        """A checkpoint's policy acting by ``mode`` (one of :meth:`acting_modes`)."""
        if mode not in self.acting_modes():
            raise ValueError(
                f"learner {self.name!r} cannot act by {mode!r}: "
                f"its modes are {self.acting_modes()}"
            )
        return self.api().acting_policy(self, ckpt, mode, seed)

    def main(self, argv: list[str]) -> int:
        """The algorithm's own command line (``--algo`` set where it has one)."""
        algo = ["--algo", self.algo] if self.algo else []
        return int(self.api().main([*algo, *argv]))


_DDQN_FORMAT = "segswarm-ddqn-v1"
_MARL_FORMAT = "segswarm-marl-v1"
_DDQN = "baselines.learners.ddqn"
_VALUE = "baselines.learners.value"
_PPO = "baselines.learners.ppo"

#: The registry: name -> entry. Add to it with :func:`register`.
LEARNERS: dict[str, Learner] = {
    entry.name: entry
    for entry in (
        Learner("ddqn", _DDQN, "one", "ddqn", format=_DDQN_FORMAT, title="Double DQN"),
        Learner("ppo", _PPO, "one", "ppo", "ippo", _MARL_FORMAT, "PPO"),
        Learner("iql", _VALUE, "team", "value", "iql", _MARL_FORMAT, "IQL"),
        Learner("vdn", _VALUE, "team", "value", "vdn", _MARL_FORMAT, "VDN"),
        Learner("qmix", _VALUE, "team", "value", "qmix", _MARL_FORMAT, "QMIX"),
        Learner("mappo", _PPO, "team", "ppo", "mappo", _MARL_FORMAT, "MAPPO"),
        Learner("ippo", _PPO, "team", "ppo", "ippo", _MARL_FORMAT, "IPPO"),
        Learner(
            "rule-search",
            "baselines.learners.rule_search",
            "one",
            "rule-search",
            format="segswarm-rules-v1",
            title="searched rule (CMA-ES)",
        ),
        Learner(
            "imitation",
            "baselines.learners.imitation",
            "one",
            "imitation",
            format="segswarm-imitation-v1",
            title="imitation of the scripted policy (DAgger)",
        ),
    )
}


def register(entry: Learner, *, replace: bool = False) -> Learner:
    """Add ``entry`` to the registry (``replace``: over one of the same name)."""
    if entry.name in LEARNERS and not replace:
        raise ValueError(f"a learner named {entry.name!r} is already registered")
    LEARNERS[entry.name] = entry
    return entry


def unregister(name: str) -> None:
    """Remove a learner from the registry (a test's toy learner, say)."""
    LEARNERS.pop(name, None)


def learner_names(seats: str | None = None) -> tuple[str, ...]:
    """The registered names (only those of ``seats`` when given)."""
    return tuple(n for n, e in LEARNERS.items() if seats in (None, e.seats))


def get_learner(name: str, seats: str | None = None) -> Learner:
    """The entry of ``name``; a ``ValueError`` naming the registered ones."""
    entry = LEARNERS.get(name)
    if entry is None or seats not in (None, entry.seats):
        raise ValueError(
            f"unknown learner {name!r}"
            + (f" for seats={seats!r}" if seats else "")
            + f": registered are {learner_names(seats)}"
        )
    return entry


def learner_title(name: str) -> str:
    """A learner's name in prose (its ``title``; the name itself if unknown)."""
    entry = LEARNERS.get(name)
    return entry.title if entry and entry.title else name


def is_learner(name: str) -> bool:
    """Whether ``name`` is a registered learner (not a heuristic or a reference)."""
    return name in LEARNERS


def for_checkpoint(ckpt: Mapping[str, Any]) -> Learner:
    """The entry that trains checkpoints like ``ckpt`` (its format and algo)."""
    fmt, algo = ckpt.get("format"), ckpt.get("algo", "")
    for entry in LEARNERS.values():
        if entry.format == fmt and entry.algo == (algo or ""):
            return entry
    raise ValueError(
        f"no registered learner writes {fmt!r} checkpoints of algo {algo!r}"
    )
