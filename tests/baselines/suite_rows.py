"""Hand-made ``suite_runs`` rows for the suite's report and ablation tests.

A row holds ``k`` successes out of ``n`` episodes (the others collisions), so
every statistic the pages print can be worked out by hand from ``k`` and ``n``.
"""

from __future__ import annotations

import json

from baselines.studies.suite.presets import LEARNERS


def suite_row(policy, rep, k, n, preset="hand", task="paper", setup="10x3"):
    """One valid suite row of ``policy``'s repetition ``rep``: ``k`` of ``n`` won."""
    return {
        "preset": preset,
        "task": task,
        "setup": setup,
        "split": "test",
        "repetition": rep,
        "policy": policy,
        "episodes": n,
        "success": k,
        "collision": n - k,
        "lost": 0,
        "captured": 0,
        "timeout": 0,
        "mean_steps": 80.0,
        "mean_return": 1.0,
        "mean_segregated": 0.5,
        "train_frames": 1000 if policy in LEARNERS else None,
        "eval_seed": 1000 + rep,
        "outcomes": json.dumps([1] * k + [2] * (n - k)),
    }


def insert(con, row):
    """Insert ``row`` into ``con``'s ``suite_runs`` table (not committed)."""
    con.execute(
        f"INSERT INTO suite_runs ({', '.join(row)}) VALUES "
        f"({', '.join('?' * len(row))})",
        tuple(row.values()),
    )


def markdown_table(text, header_start):
    """The rows (lists of cells) of the first Markdown table whose header starts so."""
    lines = text.splitlines()
    i = next(j for j, ln in enumerate(lines) if ln.startswith(header_start))
    out = []
    for ln in lines[i + 2 :]:
        if not ln.startswith("|"):
            break
        out.append([c.strip() for c in ln.strip("|").split("|")])
    return out
