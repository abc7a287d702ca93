r"""Tables and figures of the multi-agent study, from its ``marl_runs`` rows.

Learner-episodes are pooled over repetitions and trainings of one (policy, test
team, teammates); rates carry 99% Wilson intervals and Fisher's exact test
against the random policy (:mod:`baselines.scoring.stats`). Trained teams appear on
their own training team in the main tables; the ad-hoc and composition tables
show them among other teammates and on other teams. Example::

    python -m baselines marl-report --db results/marl/segswarm.sqlite \\
        --out results/marl
"""

from __future__ import annotations

import functools
from collections import defaultdict
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from baselines.common import atomic_write
from baselines.engine.results import (
    no_rows_text,
    report_main,
    report_rows,
)
from baselines.figures import pyplot, save_figure
from baselines.learners import learner_names
from baselines.scoring.outcomes import OUTCOME_COLUMNS, OUTCOME_DEFAULTS
from baselines.scoring.stats import fisher_p, wilson_interval
from baselines.studies.marl.presets import (
    SCRIPTED_COMPARISONS,
    TEAMMATES,
    TRAIN_TEAMMATES,
)
from baselines.studies.marl.study import MARL_RUNS
from baselines.teams import Team


@dataclass
class Pooled:
    """Learner-episodes pooled over repetitions of one (policy, test, teammates)."""

    n: int = 0
    success: int = 0
    collision: int = 0
    lost: int = 0
    captured: int = 0
    timeout: int = 0
    obstacle: int = 0
    team_success: list[float] = field(default_factory=list)
    segregated: list[float] = field(default_factory=list)
    contacts: list[float] = field(default_factory=list)
    train_seconds: list[float] = field(default_factory=list)
    rep_rates: list[float] = field(default_factory=list)

    @property
    def rate(self) -> float:
        """Pooled success rate."""
        return self.success / self.n if self.n else float("nan")


def pool(rows: Iterable[dict[str, Any]]) -> dict[tuple[str, str, str], Pooled]:
    """(policy, test team, teammates) -> counts pooled over trainings and reps."""
    out: dict[tuple[str, str, str], Pooled] = defaultdict(Pooled)
    for r in sorted(rows, key=lambda r: (r["repetition"], r["train_team"])):
        c = out[(r["policy"], r["test_team"], r["teammates"])]
        n = int(r["learner_episodes"])
        c.n += n
        for k in OUTCOME_COLUMNS:
            # A later column an older row lacks counts its default (0).
            v = r[k] if k not in OUTCOME_DEFAULTS else r.get(k) or 0
            setattr(c, k, getattr(c, k) + int(v))
        c.team_success.append(float(r["team_success"]))
        c.segregated.append(float(r["mean_segregated"]))
        c.contacts.append(float(r["mean_contacts"]))
        if r.get("train_seconds") is not None:
            c.train_seconds.append(float(r["train_seconds"]))
        c.rep_rates.append(int(r["success"]) / max(n, 1))
    return dict(out)


def _is_team(policy: str) -> bool:
    """Whether ``policy`` is a team learner (trained on its team)."""
    return policy in learner_names("team")


def _policy_order(present: Iterable[str]) -> list[str]:
    """The policies present: team learners, one-seat learners, scripted, others."""
    present = set(present)
    known = (*learner_names("team"), *learner_names("one"), *SCRIPTED_COMPARISONS)
    return [p for p in known if p in present] + sorted(present - set(known))


def _own_rows(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Trained teams on their own training team only; comparison policies everywhere."""
    return [
        r
        for r in rows
        if not _is_team(r["policy"]) or r["test_team"] == r["train_team"]
    ]


def _teams(names: Iterable[str]) -> list[str]:
    """Distinct team names, by groups, robots per group, learners, placement."""

    def key(name: str) -> tuple[int, int, int, str]:
        try:
            t = Team.parse(name)
        except ValueError:  # "-": no training team
            return (0, 0, 0, name)
        return (t.setup.groups, t.setup.robots, t.learners, t.placement)

    return sorted(set(names), key=key)


def _tl(name: str) -> str:
    """The display name (``5r×2g/k2/one-per-group``) of a stored team key."""
    try:
        return Team.parse(name).label
    except ValueError:  # "-": no training team
        return name


def markdown(rows: list[dict[str, Any]]) -> str:
    """The study's tables: main (per team), ad hoc (teammates), compositions."""
    cells = pool(_own_rows(rows))
    policies = _policy_order(k[0] for k in cells)
    trained_teams = _teams(r["train_team"] for r in rows if _is_team(r["policy"]))
    lines: list[str] = []

    def pct(x: float) -> str:
        return "-" if x != x else f"{100 * x:.0f}"

    def p_str(p: float) -> str:
        if p != p:
            return "-"
        return "<1e-300" if p == 0 else (f"{p:.1e}" if p < 1e-3 else f"{p:.3f}")

    # The obstacle column (an outcome newer than some databases: 0 in their
    # rows) only where some learner-episode ended so.
    obstacles = any(c.obstacle for c in cells.values())
    for team in trained_teams:
        lines += [
            f"### {_tl(team)} (teammates: {TRAIN_TEAMMATES})",
            "",
            "| policy | success % [99% CI] | vs random p | team success % "
            "| collision % | lost % | captured % | timeout % | "
            + ("obstacle % | " if obstacles else "")
            + "segregated % | contacts/ep | train s | per rep % |",
            "|" + " --- |" * (12 + obstacles),
        ]
        rnd = cells.get(("random", team, TRAIN_TEAMMATES))
        for pol in policies:
            c = cells.get((pol, team, TRAIN_TEAMMATES))
            if c is None or not c.n:
                continue
            lo, hi = wilson_interval(c.success, c.n)
            p = float("nan")
            if rnd is not None and pol != "random":
                p = fisher_p(c.success, c.n, rnd.success, rnd.n)
            train_s = f"{np.mean(c.train_seconds):.0f}" if c.train_seconds else "-"
            lines.append(
                f"| {pol} | {pct(c.rate)} [{pct(lo)}, {pct(hi)}] | {p_str(p)} | "
                f"{pct(float(np.mean(c.team_success)))} | {pct(c.collision / c.n)} | "
                f"{pct(c.lost / c.n)} | {pct(c.captured / c.n)} | "
                f"{pct(c.timeout / c.n)} | "
                + (f"{pct(c.obstacle / c.n)} | " if obstacles else "")
                + f"{pct(float(np.mean(c.segregated)))} | {np.mean(c.contacts):.2f} | "
                f"{train_s} | {'/'.join(pct(x) for x in c.rep_rates)} |"
            )
        lines.append("")
    mates = list(dict.fromkeys(r["teammates"] for r in rows))
    if len(mates) > 1:
        lines += [
            "### Ad hoc: the same teams among other teammates (success %)",
            "",
            "| policy | team | " + " | ".join(mates) + " |",
            "| --- | --- | " + " | ".join("---" for _ in mates) + " |",
        ]
        for team in trained_teams:
            for pol in policies:
                vals = [cells.get((pol, team, m)) for m in mates]
                if all(v is None for v in vals):
                    continue
                lines.append(
                    f"| {pol} | {_tl(team)} | "
                    + " | ".join(pct(v.rate) if v else "-" for v in vals)
                    + " |"
                )
        lines.append("")
    extras = [t for t in _teams(r["test_team"] for r in rows) if t not in trained_teams]
    if extras:
        lines += [
            "### Compositions: trained teams tested on other teams (success %)",
            "",
            "Rows: the policy and the team it trained on; columns: the test team.",
            "",
            "| policy | trained on | " + " | ".join(map(_tl, extras)) + " |",
            "| --- | --- | " + " | ".join("---" for _ in extras) + " |",
        ]
        for pol in policies:
            trains = _teams(
                {
                    r["train_team"]
                    for r in rows
                    if r["policy"] == pol and r["test_team"] in extras
                }
            )
            for tr in trains:
                sub = pool(
                    r
                    for r in rows
                    if r["policy"] == pol
                    and r["train_team"] == tr
                    and r["test_team"] in extras
                )
                lines.append(
                    f"| {pol} | {_tl(tr)} | "
                    + " | ".join(
                        pct(sub[(pol, t, TRAIN_TEAMMATES)].rate)
                        if (pol, t, TRAIN_TEAMMATES) in sub
                        else "-"
                        for t in extras
                    )
                    + " |"
                )
        lines.append("")
    versions = sorted({str(r.get("env_version")) for r in rows})
    lines.append(f"Rows: {len(rows)}; env version(s): {', '.join(versions)}.")
    return "\n".join(lines) + "\n"


def plot(rows: list[dict[str, Any]], out: str | Path) -> list[Path]:
    """Success per policy on every training team (99% CI), and the ad-hoc bars."""
    plt = pyplot()

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    cells = pool(_own_rows(rows))
    teams = _teams(r["train_team"] for r in rows if _is_team(r["policy"]))
    policies = _policy_order(k[0] for k in cells)
    paths = []
    for mates, fname in (
        (TRAIN_TEAMMATES, "marl-success.png"),
        (None, "marl-adhoc.png"),
    ):
        groups = (
            [(t, TRAIN_TEAMMATES) for t in teams]
            if mates
            else [(t, m) for t in teams for m in TEAMMATES if m != TRAIN_TEAMMATES]
        )
        groups = [g for g in groups if any((p, *g) in cells for p in policies)]
        if not groups:
            continue
        fig, ax = plt.subplots(figsize=(3 + (1.6 if mates else 1.1) * len(groups), 3.4))
        width = 0.8 / len(policies)
        xs = np.arange(len(groups))
        for j, pol in enumerate(policies):
            cs = [cells.get((pol, *g)) for g in groups]
            rate = np.array([c.rate if c else np.nan for c in cs])
            ci = [
                wilson_interval(c.success, c.n) if c else (np.nan, np.nan) for c in cs
            ]
            lo = np.array([x[0] for x in ci])
            hi = np.array([x[1] for x in ci])
            ax.bar(xs + j * width, 100 * rate, width, label=pol)
            ax.errorbar(
                xs + j * width,
                100 * rate,
                yerr=100 * np.clip([rate - lo, hi - rate], 0, None),
                fmt="none",
                ecolor="black",
                capsize=1.5,
                lw=0.7,
            )
        ax.set_xticks(xs + 0.4 - width / 2)
        ax.set_xticklabels(
            [_tl(t) if mates else f"{_tl(t)}\n{m}" for t, m in groups], fontsize=7
        )
        ax.set_ylabel("learner success %")
        ax.set_ylim(0, 105)
        ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.0, 1.0))
        ax.set_title(
            "k learners per team" if mates else "ad hoc: other teammates", fontsize=9
        )
        fig.tight_layout()
        path = out / fname
        paths.append(save_figure(fig, path))
    return paths


def _write_text(text: str, tmp: str) -> None:
    Path(tmp).write_text(text)


def report(db: str | Path, out: str | Path, preset: str | None = None) -> str:
    """Tables (``out/marl-results.md``, returned) and figures of a MARL study.

    Invalid rows (:meth:`baselines.engine.results.Table.problems`) are left out of the
    tables, and listed below them.
    """
    rows, note = report_rows(db, MARL_RUNS, preset)
    if not rows:
        return no_rows_text("MARL results", note)
    text = markdown(rows) + (f"\n{note}" if note else "")
    out = Path(out)
    atomic_write(out / "marl-results.md", functools.partial(_write_text, text))
    plot(rows, out)
    return text


def main(argv: Sequence[str] | None = None) -> int:
    """Command line: tables and figures from a results database."""
    description = "Tables and figures of a MARL study."
    return report_main(report, description, "folder for the tables and PNGs", argv)


if __name__ == "__main__":
    raise SystemExit(main())
