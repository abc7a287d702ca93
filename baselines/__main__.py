"""``python -m baselines COMMAND``: the one command line (:mod:`baselines.cli`)."""

from baselines.cli import main

if __name__ == "__main__":
    raise SystemExit(main())
