"""The experiment engine: results database, resume, plan, seeds, leases, executors.

It runs any study (:class:`baselines.engine.grid.Study`) and knows none.
"""
