"""Regenerate the pictures under ``docs/_static/`` (run by hand, not at build time).

``python docs/_ext/make_assets.py`` writes:

* ``crossing.gif``: ``segswarm demo`` of 8 groups x 10 robots crossing (scripted).
* ``crossing.png``: a strip in the style of the paper's Figure 2: one world at
  t = 0, halfway and at the learner's end (``render_mode="rgb_array"``).
* ``sensor.png``: the learner's sensor, the σ1 disc and σ2 ring cut into q = 8
  global-frame sectors with their indices (matplotlib).
"""

from __future__ import annotations

import argparse
import math
import subprocess
import sys
from pathlib import Path

import numpy as np

STATIC = Path(__file__).resolve().parent.parent / "_static"


def make_gif(out: Path) -> None:
    """The crossing animation, through the package's own CLI."""
    subprocess.run(
        [
            *(sys.executable, "-m", "segswarm.cli", "demo", "--groups", "8"),
            *("--robots-per-group", "10", "--learners", "0", "--steps", "300"),
            *("--every", "3", "--out", str(out)),
        ],
        check=True,
    )


def make_strip(out: Path, steps: int = 300) -> None:
    """Three frames of one episode side by side, as in the paper's Figure 2."""
    import imageio.v3 as iio

    import segswarm

    env = segswarm.parallel_env(
        n_groups=8, robots_per_group=10, n_learners=1, render_mode="rgb_array"
    )
    env.reset(seed=3)
    frames = [env.render()]
    q = env.config.n_sectors
    alpha = np.pi / q + np.arange(q) * 2 * np.pi / q - np.pi
    for _ in range(steps):
        env.step({a: _follow_group(env, i, alpha) for i, a in enumerate(env.agents)})
        frames.append(env.render())
        if env.episode_over:
            break
    env.close()
    frames = [frames[0], frames[len(frames) // 2], frames[-1]]
    gap = np.full((frames[0].shape[0], 8, 3), 255, dtype=np.uint8)
    strip = np.concatenate([x for f in frames for x in (f, gap)][:-1], axis=1)
    iio.imwrite(out, strip)


def _follow_group(env: object, i: int, alpha: np.ndarray) -> int:
    """A hand-made learner for the picture: towards its group's centroid and goal."""
    pos, grp = env.positions, env.groups  # type: ignore[attr-defined]
    robot = env.learner_robots[i]  # type: ignore[attr-defined]
    g = grp[robot]
    to_goal = env.goals[g] - pos[robot]  # type: ignore[attr-defined]
    d = 2 * (pos[grp == g].mean(axis=0) - pos[robot])
    d = d + to_goal / max(float(np.linalg.norm(to_goal)), 1e-9)
    return int(np.argmax(np.cos(alpha) * d[0] + np.sin(alpha) * d[1]))


def make_sensor(out: Path, q: int = 8, r1: float = 0.5, r2: float = 1.5) -> None:
    """σ1 (disc, radius r1) and σ2 (ring r1..r2), q sectors, numbered as on the card."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Wedge

    fig, ax = plt.subplots(figsize=(5.2, 5.2), dpi=120)
    width = 2 * math.pi / q
    for j in range(q):
        lo = math.degrees(-math.pi + j * width)
        hi = math.degrees(-math.pi + (j + 1) * width)
        shade = ("#dbe9f6", "#c6dbef")[j % 2]
        ax.add_patch(Wedge((0, 0), r2, lo, hi, width=r2 - r1, fc=shade, ec="#4a6fa5"))
        ax.add_patch(Wedge((0, 0), r1, lo, hi, fc="#fdd9b5", ec="#c26b2d"))
        alpha = math.pi / q + j * width - math.pi  # sector centre (paper eq. 3)
        c, s = math.cos(alpha), math.sin(alpha)
        ax.text(0.3 * c, 0.3 * s, str(j), ha="center", va="center", fontsize=10)
        ax.text(1.0 * c, 1.0 * s, str(j), ha="center", va="center", fontsize=11)
        ax.annotate(
            "",
            xy=(1.75 * c, 1.75 * s),
            xytext=(1.55 * c, 1.55 * s),
            arrowprops={"arrowstyle": "->", "color": "#555555"},
        )
        ax.text(1.92 * c, 1.92 * s, f"a={j}", ha="center", va="center", fontsize=8)
    ax.add_patch(plt.Circle((0, 0), 0.1, color="black"))
    ax.annotate("", xy=(2.2, 0), xytext=(-2.2, 0), arrowprops={"arrowstyle": "->"})
    ax.annotate("", xy=(0, 2.2), xytext=(0, -2.2), arrowprops={"arrowstyle": "->"})
    ax.text(2.2, -0.12, "x", ha="right")
    ax.text(0.06, 2.15, "y")
    for name, r, colour in (("σ1", r1, "#c26b2d"), ("σ2", r2, "#4a6fa5")):
        ax.annotate(
            name,
            xy=(r * 0.8 * 0.7071, r * 0.8 * -0.7071),
            xytext=(1.9, -2.05 + (r == r2) * 0.25),
            color=colour,
            fontsize=11,
            arrowprops={"arrowstyle": "-", "color": colour},
        )
    ax.set_title(
        f"sensor: σ1 = disc r < {r1} m, σ2 = ring {r1} ≤ r < {r2} m,\n"
        f"q = {q} global-frame sectors; sector j starts at -π + j·2π/q",
        fontsize=9,
    )
    ax.set_xlim(-2.3, 2.3)
    ax.set_ylim(-2.3, 2.3)
    ax.set_aspect("equal")
    ax.axis("off")
    fig.tight_layout()
    fig.savefig(out)
    plt.close(fig)


def main(argv: list[str] | None = None) -> None:
    """Write the requested pictures (all by default)."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("which", nargs="*", default=["gif", "strip", "sensor"])
    args = p.parse_args(argv)
    STATIC.mkdir(exist_ok=True)
    if "gif" in args.which:
        make_gif(STATIC / "crossing.gif")
    if "strip" in args.which:
        make_strip(STATIC / "crossing.png")
    if "sensor" in args.which:
        make_sensor(STATIC / "sensor.png")


if __name__ == "__main__":
    main()
