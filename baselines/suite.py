"""Former entry point of the suite's commands, now ``python -m baselines COMMAND``.

``python -m baselines.suite floors ...`` is ``python -m baselines floors ...``
(:mod:`baselines.studies.suite.cli`); kept for one release, so that older
commands and stored pages still run.
"""

from baselines.studies.suite.cli import main

if __name__ == "__main__":
    raise SystemExit(main())
