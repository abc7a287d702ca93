"""Reinforcement-learning baselines for segswarm (needs the ``[train]`` extra).

One package per layer, each importing only from the layers below it (the
import-linter contracts of ``pyproject.toml`` check it):

- :mod:`baselines.cli`: the one command line, ``python -m baselines COMMAND``
  (``run`` a study preset: :mod:`baselines.run`).
- :mod:`baselines.studies`: one folder per study, each with its presets, its
  study (results table, plan, task function) and its report -
  :mod:`baselines.studies.paper` (the paper's single-learner grid),
  :mod:`baselines.studies.marl` (multi-agent), :mod:`baselines.studies.suite`
  (the task suite: floors, ceilings, learners per task).
- :mod:`baselines.engine`: the experiment engine (results database, resume,
  plan, seeds, checkpoints, leases, executors), which knows no study.
- :mod:`baselines.learners`: the learner registry and one module per algorithm
  (Double DQN; IQL, VDN, QMIX; MAPPO, IPPO), none importing another.
- :mod:`baselines.scoring`: evaluation of one learner or a team, the floor
  heuristics, the scripted reference in the learner's seat, outcomes, statistics.
- Shared: :mod:`baselines.common`, :mod:`baselines.teams`,
  :mod:`baselines.figures`, :mod:`baselines.progress`.
"""
