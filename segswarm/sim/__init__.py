"""The simulation core: pymunk world, maps, routes, spawning, sensing, metrics.

Nothing here imports gymnasium or pettingzoo; the env is a thin layer on top.
"""
