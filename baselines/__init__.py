"""Reinforcement-learning baselines for segswarm (needs the ``[train]`` extra).

- :mod:`baselines.ddqn`: Double DQN on one learner (torchrl), with its config.
- :mod:`baselines.heuristics`: scripted comparison policies (random, goal, follow).
- :mod:`baselines.evaluate`: run any policy for K episodes on any setup.
- :mod:`baselines.runner`: the paper's Fixed / Extrapolation grid, resumable.
- :mod:`baselines.analysis`: Wilson intervals, significance tests, figures.
"""
