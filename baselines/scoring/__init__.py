"""What turns a policy into numbers: evaluation, floors' heuristics, references, stats.

Policies come in as objects (``obs -> action``, or a team's ``obs (k, d) ->
actions (k,)``); nothing here knows how they were trained.
"""
