"""Record an episode: ``render_mode="rgb_array"`` frames written with imageio.

    python examples/record_video.py --out crossing.gif --groups 4 --robots-per-group 10

The same frames feed any recorder: ``.mp4`` works when ``imageio-ffmpeg`` is
installed, and ``gymnasium.wrappers.RecordVideo`` on the Gymnasium view when
``moviepy`` is. Needs the ``render`` extra (pygame, imageio).
"""

from __future__ import annotations

from pathlib import Path

import imageio.v3 as iio
import numpy as np
from _common import parser  # examples/ is on sys.path when a script runs

import segswarm


def main(argv: list[str] | None = None) -> Path:
    """Write the video; return its path."""
    p = parser(__doc__.splitlines()[0])
    p.add_argument("--out", default="segswarm-episode.gif", help="output file")
    p.add_argument("--every", type=int, default=2, help="keep every k-th frame")
    p.add_argument("--fps", type=int, default=10, help="frames per second")
    args = p.parse_args(argv)
    env = segswarm.parallel_env(
        n_groups=args.groups,
        robots_per_group=args.robots_per_group,
        max_steps=args.max_steps,
        render_mode="rgb_array",
    )
    env.reset(seed=args.seed)
    frames = [env.render()]
    while env.agents:
        env.step(dict.fromkeys(env.agents, env.config.n_sectors))  # to the goal
        if env.step_count % args.every == 0:
            frames.append(env.render())
    env.close()
    out = Path(args.out)
    iio.imwrite(out, np.stack(frames), duration=1000 / args.fps, loop=0)
    print(f"wrote {out}: {len(frames)} frames of {frames[0].shape}")
    return out


if __name__ == "__main__":
    main()
