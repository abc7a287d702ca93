"""segswarm: segregated navigation of heterogeneous robot swarms, as a benchmark.

>>> import segswarm
>>> env = segswarm.parallel_env(n_groups=2, robots_per_group=5)
>>> obs, infos = env.reset(seed=0)
>>> env.agents
['learner_0']
>>> obs["learner_0"].shape
(16,)
"""

from segswarm.aec import env
from segswarm.config import SegregationConfig
from segswarm.env import OUTCOMES, SegregationEnv, make_task, parallel_env
from segswarm.gym_env import SegregationGymEnv
from segswarm.registration import ENV_ID, ENV_ID_V2, register_envs
from segswarm.sim.outcomes import Outcome
from segswarm.tasks import TASKS, Task, get_task

__version__ = "0.2.0"

register_envs()

__all__ = [
    "ENV_ID",
    "ENV_ID_V2",
    "OUTCOMES",
    "TASKS",
    "Outcome",
    "SegregationConfig",
    "SegregationEnv",
    "SegregationGymEnv",
    "Task",
    "__version__",
    "env",
    "get_task",
    "make_task",
    "parallel_env",
]
