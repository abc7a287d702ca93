"""Former entry point of ``python -m baselines run`` (:mod:`baselines.run`).

Kept for one release, so that older commands and stored pages still run.
"""

from baselines.run import main

if __name__ == "__main__":
    raise SystemExit(main(prog="python -m baselines.experiment"))
