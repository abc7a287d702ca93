"""The simulation core: pymunk world, maps and routes, spawning, neighbours, sensing, metrics.

Nothing here imports gymnasium or pettingzoo; the env is a thin layer on top.
"""
