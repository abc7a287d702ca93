"""Former name of :mod:`baselines.experiment`, kept so older commands still run."""

from baselines.experiment import main

if __name__ == "__main__":
    raise SystemExit(main())
