"""Reinforcement-learning baselines for segswarm (needs the ``[train]`` extra).

Algorithms, one file each (Double DQN's loss apart), importing only shared modules:

- :mod:`baselines.ddqn`: Double DQN on one learner (torchrl), with its config;
  its loss in :mod:`baselines.ddqn_loss`.
- :mod:`baselines.marl_value`: IQL, VDN, QMIX; :mod:`baselines.marl_ppo`: MAPPO,
  IPPO (k learners).

Shared: :mod:`baselines.nets` (networks, checkpoints, trained policies),
:mod:`baselines.common`, :mod:`baselines.outcomes`, :mod:`baselines.heuristics`,
:mod:`baselines.evaluate`,
:mod:`baselines.marl_common`, :mod:`baselines.marl_evaluate`,
:mod:`baselines.stats`.

Experiments: :mod:`baselines.grid` (the engine: resume, plan, seeds),
:mod:`baselines.results` (the results database, valid rows),
:mod:`baselines.checkpoints` (when a saved learner is reused),
:mod:`baselines.executors` (this process, a pool, Ray),
:mod:`baselines.leases` (runners sharing a database), :mod:`baselines.paper_study`
and :mod:`baselines.marl_study` (presets and task functions),
:mod:`baselines.analysis` and :mod:`baselines.marl_report` (tables, figures),
:mod:`baselines.experiment` (the command line).
"""
