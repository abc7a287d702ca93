r"""The one command line of the baselines: ``python -m baselines COMMAND ...``.

Every experiment, measurement and report is a command here; each command's own
``--help`` lists its options::

    python -m baselines run --preset quick --out results/quick   # a study preset
    python -m baselines floors --task all --episodes 30 --out results/suite
    python -m baselines report --db DB --out DIR                  # suite pages
    python -m baselines train ddqn --setup 5x2                    # one learner
    python -m baselines evaluate --policy follow --setup 5x2

The table :data:`COMMANDS` says where each command lives; learners are found
through the registry (:mod:`baselines.learners`). The former entry points
``python -m baselines.experiment`` (``run``) and ``python -m baselines.suite``
(the suite's commands) still work, for one release.
"""

from __future__ import annotations

import argparse
import importlib
import json
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass
from typing import Any

from baselines.common import Setup
from baselines.learners import get_learner, learner_names
from baselines.scoring.evaluate import evaluate, summarise
from baselines.scoring.heuristics import HEURISTICS, make_heuristic


@dataclass(frozen=True)
class Command:
    """Where a command lives: ``module:function`` taking the remaining arguments.

    ``prefix`` is put before them (the suite's commands share one parser).
    """

    target: str
    help: str
    prefix: tuple[str, ...] = ()

    def function(self) -> Callable[[list[str]], int]:
        """The command's ``main`` (imported only when the command runs)."""
        module, name = self.target.split(":")
        if module == __name__:
            function: Callable[[list[str]], int] = globals()[name]
        else:
            function = getattr(importlib.import_module(module), name)
        return function


_SUITE = "baselines.studies.suite.cli:main"

COMMANDS: dict[str, Command] = {
    "run": Command("baselines.run:main", "run a study preset end to end (resumable)"),
    "floors": Command(_SUITE, "measure the suite's floors and ceilings", ("floors",)),
    "table": Command(_SUITE, "print the table of a floors.json", ("table",)),
    "store": Command(_SUITE, "store floors and ceilings in the package", ("store",)),
    "report": Command(_SUITE, "the suite study's results pages", ("report",)),
    "standard": Command(
        _SUITE, "the standard suite presets' pages and overview", ("standard",)
    ),
    "ablation": Command(_SUITE, "an ablation preset against its base", ("ablation",)),
    "retest": Command(_SUITE, "re-test a preset's kept learners", ("retest",)),
    "curves": Command(_SUITE, "a preset's kept learners' curves", ("curves",)),
    "confirm": Command(
        "baselines.studies.suite.confirm:main", "learners against the searched floor"
    ),
    "paper-report": Command(
        "baselines.studies.paper.report:main", "the paper study's tables and figures"
    ),
    "marl-report": Command(
        "baselines.studies.marl.report:main", "the multi-agent study's tables"
    ),
    "collisions": Command(
        "baselines.studies.marl.collisions:main", "contacts between a team's learners"
    ),
    "train": Command(f"{__name__}:train_main", "train one learner: train NAME ..."),
    "evaluate": Command(f"{__name__}:evaluate_main", "evaluate one policy"),
    "ceiling": Command(
        "baselines.scoring.ceiling:main", "the scripted policy in the learner's seat"
    ),
    "export": Command(
        "baselines.learners.inference:main", "export a learner for numpy inference"
    ),
    "marl-eval": Command(
        "baselines.export:main", "write a results database as marl-eval JSON"
    ),
}


def usage() -> str:
    """The list of commands."""
    width = max(map(len, COMMANDS))
    lines = [f"  {name:<{width}}  {c.help}" for name, c in COMMANDS.items()]
    return (
        "usage: python -m baselines COMMAND [ARGS ...]\n\n"
        + (__doc__ or "").split("\n", 1)[0]
        + "\n\ncommands:\n"
        + "\n".join(lines)
        + "\n\n'python -m baselines COMMAND --help' lists a command's options.\n"
    )


def main(argv: Sequence[str] | None = None) -> int:
    """Dispatch ``python -m baselines COMMAND ...`` to the command."""
    args = list(sys.argv[1:] if argv is None else argv)
    if not args or args[0] in ("-h", "--help"):
        print(usage())
        return 0 if args else 2
    name, rest = args[0], args[1:]
    if name not in COMMANDS:
        print(usage(), file=sys.stderr)
        raise SystemExit(f"error: unknown command {name!r}")
    command = COMMANDS[name]
    return int(command.function()([*command.prefix, *rest]))


def train_main(argv: Sequence[str]) -> int:
    """``python -m baselines train NAME ...``: a learner's own command line."""
    if not argv or argv[0] in ("-h", "--help"):
        print(
            "usage: python -m baselines train NAME [ARGS ...]\n\nlearners: "
            + ", ".join(learner_names())
        )
        return 0 if argv else 2
    return get_learner(argv[0]).main(list(argv[1:]))


def make_policy(
    name: str, n_sectors: int = 8, seed: int = 0, observation: str = "paper"
) -> Any:
    """A heuristic by name (reading ``observation``), or a trained learner.

    A learner comes from a ``.pt`` or ``.npz`` path and reads what it was
    trained on.
    """
    if name in HEURISTICS:
        return make_heuristic(name, n_sectors, seed, observation=observation)
    from baselines.learners.inference import load_policy

    return load_policy(name)


def evaluate_main(argv: Sequence[str] | None = None) -> int:
    """``python -m baselines evaluate``: evaluate a policy, print a JSON summary."""
    parser = argparse.ArgumentParser(
        prog="python -m baselines evaluate",
        description="Run a policy for K episodes on a setup; print a JSON summary.",
    )
    parser.add_argument(
        "--policy",
        default="follow",
        help=f"one of {HEURISTICS} or a .pt/.npz checkpoint (default: follow)",
    )
    parser.add_argument(
        "--setup", default="5r×2g", help="ROBOTSr×GROUPSg (default 5r×2g)"
    )
    parser.add_argument("--episodes", type=int, default=20, help="K (default 20)")
    parser.add_argument("--seed", type=int, default=0, help="first episode seed")
    parser.add_argument("--sensing", default="local", choices=("local", "global"))
    parser.add_argument(
        "--observation",
        default=None,
        help="an env observation, e.g. paper, paper+goal, paper+goal+obstacles "
        "(default: the checkpoint's, else paper)",
    )
    parser.add_argument("--episodes-out", help="write per-episode records (JSON)")
    args = parser.parse_args(argv)
    policy = make_policy(
        args.policy, seed=args.seed, observation=args.observation or "paper"
    )
    observation = args.observation or getattr(policy, "observation", "paper")
    t0 = time.perf_counter()
    records = evaluate(
        policy,
        Setup.from_input(args.setup),
        args.episodes,
        seed=args.seed,
        sensing=args.sensing,
        observation=observation,
    )
    summary = summarise(records)
    summary["seconds"] = round(time.perf_counter() - t0, 2)
    json.dump(summary, sys.stdout, indent=1)
    print()
    if args.episodes_out:
        with open(args.episodes_out, "w") as fh:
            json.dump([asdict(r) for r in records], fh)
    return 0
