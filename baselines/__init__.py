"""Reinforcement-learning baselines for segswarm (needs the ``[train]`` extra).

Algorithms, one file each (Double DQN's loss apart), importing only shared modules:

- :mod:`baselines.learners.ddqn`: Double DQN on one learner (torchrl), with its config;
  its loss in :mod:`baselines.learners.ddqn_loss`.
- :mod:`baselines.learners.value`: IQL, VDN, QMIX; :mod:`baselines.learners.ppo`: MAPPO,
  IPPO (k learners).

Shared: :mod:`baselines.learners.nets` (networks, checkpoints, trained policies),
:mod:`baselines.common`, :mod:`baselines.scoring.outcomes`, :mod:`baselines.scoring.heuristics`,
:mod:`baselines.scoring.evaluate`,
:mod:`baselines.teams`, :mod:`baselines.scoring.team_evaluate`,
:mod:`baselines.scoring.stats`.

Experiments: :mod:`baselines.engine.grid` (the engine: resume, plan, seeds),
:mod:`baselines.engine.results` (the results database, valid rows),
:mod:`baselines.engine.checkpoints` (when a saved learner is reused),
:mod:`baselines.engine.executors` (this process, a pool, Ray),
:mod:`baselines.engine.leases` (runners sharing a database), :mod:`baselines.studies.paper.study`
and :mod:`baselines.studies.marl.study` (presets and task functions),
:mod:`baselines.studies.paper.report` and :mod:`baselines.studies.marl.report` (tables, figures),
:mod:`baselines.run` (the command line).
"""
