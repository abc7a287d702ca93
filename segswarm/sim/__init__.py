"""The simulation core: pymunk world, spawning, neighbours, sensing, metrics.

Nothing here imports gymnasium or pettingzoo; the env is a thin layer on top.
"""
