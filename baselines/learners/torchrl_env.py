"""segswarm's batched worlds as native torchrl envs (``EnvBase``, batch_size [B]).

Both envs step the B worlds of one :class:`segswarm.vector.SegregationVectorEnv`
per call, so a torchrl ``Collector`` evaluates its policy once per step of all
worlds, and torchrl's fixed cost per env step (~600 µs of tensordict plumbing on
this project's CPUs, whatever the batch) is shared by B frames. World b is
bit for bit a lone env seeded ``seed + b`` (``tests/baselines/test_torchrl_env.py``).

* :class:`SegregationTorchEnv`: one learner per world (:mod:`baselines.learners.ddqn`).
  Keys: ``observation`` (B, d), ``action`` (B,) categorical, ``reward``,
  ``done``, ``terminated``, ``truncated`` (B, 1), and ``outcome`` (B,) and
  ``episode_reward`` (B, 1): the learner's outcome code and its return so far
  (at a ``done`` step, the episode's).
* :class:`TeamTorchEnv`: a team of k learners per world, ``finished_agents=
  "stay"`` semantics (the MARL baselines). Per learner, under ``"learner"``
  (B, k, ...): ``observation``, ``action``, ``outcome``, ``episode_reward``,
  ``active`` - the learner acts at this step - and, after a step, ``reward``,
  ``terminated`` and ``truncated`` - its episode ended at this step for good or
  at ``max_steps`` (false before and after). At the root: ``state`` (B, S), the
  flattened ``state()`` of each world (the critics' input), and the world's
  ``done`` / ``terminated`` / ``truncated`` (B, 1): the episode is over. A
  learner that finished is frozen (its last observation, reward 0, actions
  ignored) with ``active`` false, so every loss masks it out.

The vector env resets an ended world inside the same step (Gymnasium's
SAME_STEP auto-reset). A step therefore returns, for an ended world, the final
observation (and state) under ``next`` - what torchrl expects - and keeps the
fresh one; the partial reset the collector then asks for returns the kept
observations without touching any world.

Wall time spent inside the vector env accumulates in :attr:`env_seconds`, so a
training script can split its collection time into env and policy.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np
import torch
from tensordict import TensorDict, TensorDictBase
from torchrl.data import Categorical, Composite, Unbounded
from torchrl.envs import EnvBase

from segswarm.vector import SegregationVectorEnv

_BOOL = torch.bool


def _flags(shape: tuple[int, ...]) -> Categorical:
    return Categorical(2, shape, dtype=_BOOL)


class _VectorTorchEnv(EnvBase):
    """What both envs share: seeding, the vector env, SAME_STEP bookkeeping."""

    def __init__(self, num_worlds: int, **fields: Any) -> None:
        super().__init__(batch_size=torch.Size([num_worlds]), device="cpu")
        self.venv = SegregationVectorEnv(num_worlds, **fields)
        self.env_seconds = 0.0
        self._seed: int | None = None
        self._started = False
        self._options: dict[str, Any] | None = None

    def set_reset_options(self, options: dict[str, Any] | None) -> None:
        """``reset(options=...)`` of every world at the next full reset (tests)."""
        self._options = options

    def _set_seed(self, seed: int | None) -> None:
        self._seed = seed
        self._started = False  # the next reset seeds every world

    def _venv_reset(self) -> tuple[np.ndarray, dict[str, Any]]:
        t0 = time.perf_counter()
        out = self.venv.reset(seed=self._seed, options=self._options)
        self.env_seconds += time.perf_counter() - t0
        # Later full resets continue each world's own generator.
        self._seed = None
        self._started = True
        return out

    def _venv_step(
        self, actions: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        t0 = time.perf_counter()
        out = self.venv.step(actions)
        self.env_seconds += time.perf_counter() - t0
        return out

    def _wants_full_reset(self, tensordict: TensorDictBase | None) -> bool:
        partial = tensordict is not None and "_reset" in tensordict
        return not (self._started and partial)

    def close(self, *, raise_if_closed: bool = True) -> None:
        """Close the worlds."""
        self.venv.close()
        super().close(raise_if_closed=raise_if_closed)


class SegregationTorchEnv(_VectorTorchEnv):
    """B single-learner worlds as one torchrl env (see the module docstring).

    Args:
        num_worlds: B.
        **fields: :class:`segswarm.SegregationConfig` fields (one learner).
    """

    def __init__(self, num_worlds: int, **fields: Any) -> None:
        super().__init__(num_worlds, **fields)
        if self.venv.num_learners != 1:
            raise ValueError("SegregationTorchEnv has one learner: use TeamTorchEnv")
        b = num_worlds
        d = int(self.venv.config.obs_size)
        self.observation_spec = Composite(
            observation=Unbounded((b, d), dtype=torch.float32),
            outcome=Unbounded((b,), dtype=torch.int64),
            episode_reward=Unbounded((b, 1), dtype=torch.float32),
            shape=(b,),
        )
        self.action_spec = Categorical(
            self.venv.config.n_actions, shape=(b,), dtype=torch.int64
        )
        self.reward_spec = Unbounded((b, 1), dtype=torch.float32)
        self.done_spec = Composite(
            done=_flags((b, 1)),
            terminated=_flags((b, 1)),
            truncated=_flags((b, 1)),
            shape=(b,),
        )
        self._obs = np.zeros((b, d), np.float32)  # after any auto-reset
        self._ret = np.zeros(b)  # each world's return so far

    def _reset(self, tensordict: TensorDictBase | None = None, **kwargs: Any) -> Any:
        if self._wants_full_reset(tensordict):
            self._obs, _ = self._venv_reset()
            self._ret[:] = 0.0
        b = self.batch_size
        no = torch.zeros((*b, 1), dtype=_BOOL)
        return TensorDict(
            {
                "observation": torch.from_numpy(self._obs.copy()),
                "outcome": torch.zeros(b, dtype=torch.int64),
                "episode_reward": torch.from_numpy(
                    self._ret.astype(np.float32)[:, None]
                ),
                "done": no,
                "terminated": no.clone(),
                "truncated": no.clone(),
            },
            batch_size=b,
        )

    def _step(self, tensordict: TensorDictBase) -> TensorDictBase:
        action = tensordict.get("action").numpy()
        obs, rew, term, trunc, infos = self._venv_step(action)
        ended = term | trunc
        nxt = obs.copy()
        outcome = np.asarray(infos["outcome"], dtype=np.int64)
        self._ret += rew
        ret = self._ret.astype(np.float32)
        if ended.any():
            rows = np.flatnonzero(ended)
            nxt[rows] = np.stack(list(infos["final_obs"][rows]))
            outcome[rows] = infos["final_info"]["outcome"][rows]
            self._ret[rows] = 0.0
        self._obs = obs
        return TensorDict(
            {
                "observation": torch.from_numpy(nxt),
                "outcome": torch.from_numpy(outcome),
                "episode_reward": torch.from_numpy(ret[:, None]),
                "reward": torch.from_numpy(rew.astype(np.float32)[:, None]),
                "done": torch.from_numpy(ended[:, None]),
                "terminated": torch.from_numpy(term[:, None]),
                "truncated": torch.from_numpy(trunc[:, None]),
            },
            batch_size=self.batch_size,
        )


class TeamTorchEnv(_VectorTorchEnv):
    """B team worlds (k learners each, "stay" semantics) as one torchrl env.

    Args:
        num_worlds: B.
        **fields: :class:`segswarm.SegregationConfig` fields (``finished_agents``
            is set to ``"stay"``).
    """

    def __init__(self, num_worlds: int, **fields: Any) -> None:
        super().__init__(num_worlds, **{**fields, "finished_agents": "stay"})
        cfg = self.venv.config
        b, k, d = num_worlds, self.venv.num_learners, int(cfg.obs_size)
        self.k = k
        s_dim = cfg.n_robots * (4 + cfg.n_groups)
        learner = Composite(
            observation=Unbounded((b, k, d), dtype=torch.float32),
            outcome=Unbounded((b, k), dtype=torch.int64),
            episode_reward=Unbounded((b, k), dtype=torch.float32),
            active=_flags((b, k)),
            terminated=_flags((b, k)),
            truncated=_flags((b, k)),
            shape=(b, k),
        )
        self.observation_spec = Composite(
            learner=learner,
            state=Unbounded((b, s_dim), dtype=torch.float32),
            shape=(b,),
        )
        self.action_spec = Composite(
            learner=Composite(
                action=Categorical(cfg.n_actions, shape=(b, k), dtype=torch.int64),
                shape=(b, k),
            ),
            shape=(b,),
        )
        self.reward_spec = Composite(
            learner=Composite(
                reward=Unbounded((b, k), dtype=torch.float32), shape=(b, k)
            ),
            shape=(b,),
        )
        self.done_spec = Composite(
            done=_flags((b, 1)),
            terminated=_flags((b, 1)),
            truncated=_flags((b, 1)),
            shape=(b,),
        )
        self._obs = np.zeros((b, k, d), np.float32)
        self._state = np.zeros((b, s_dim), np.float32)
        self._active = np.ones((b, k), dtype=bool)
        self._ret = np.zeros((b, k))
        self._outcome = np.zeros((b, k), np.int64)

    def _rows(self, arr: Any) -> np.ndarray:
        """(B, ...) single-learner layout -> (B, k, ...) (the team layout as is)."""
        a = np.asarray(arr)
        return a[:, None] if self.k == 1 else a

    def _reset(self, tensordict: TensorDictBase | None = None, **kwargs: Any) -> Any:
        if self._wants_full_reset(tensordict):
            obs, _ = self._venv_reset()
            self._obs = self._rows(obs)
            self._state = self.venv.state().reshape(self.batch_size[0], -1)
            self._active[:] = True
            self._ret[:] = 0.0
            self._outcome[:] = 0
        return self._td(self._obs.copy(), self._state.copy(), self._active.copy())

    def _td(self, obs: np.ndarray, state: np.ndarray, active: np.ndarray) -> Any:
        b, k = self.batch_size[0], self.k
        no = torch.zeros((b, 1), dtype=_BOOL)
        return TensorDict(
            {
                "learner": TensorDict(
                    {
                        "observation": torch.from_numpy(obs),
                        "outcome": torch.from_numpy(self._outcome.copy()),
                        "episode_reward": torch.from_numpy(
                            self._ret.astype(np.float32)
                        ),
                        "active": torch.from_numpy(active),
                        "terminated": torch.zeros((b, k), dtype=_BOOL),
                        "truncated": torch.zeros((b, k), dtype=_BOOL),
                    },
                    batch_size=(b, k),
                ),
                "state": torch.from_numpy(state),
                "done": no,
                "terminated": no.clone(),
                "truncated": no.clone(),
            },
            batch_size=(b,),
        )

    def _step(self, tensordict: TensorDictBase) -> TensorDictBase:
        action = tensordict.get(("learner", "action")).numpy()
        acts = action[:, 0] if self.k == 1 else action
        obs, rew, term, trunc, infos = self._venv_step(acts)
        obs, rew = self._rows(obs), self._rows(rew)
        term, trunc = self._rows(term), self._rows(trunc)
        b = self.batch_size[0]
        state = self.venv.state().reshape(b, -1)
        over = (term | trunc).all(-1)
        acted = self._rows(infos["active"]).astype(bool)
        outcome = self._rows(infos["outcome"]).astype(np.int64)
        nxt_obs, nxt_state = obs.copy(), state.copy()
        if over.any():
            rows = np.flatnonzero(over)
            fin = infos["final_info"]
            nxt_obs[rows] = self._rows(np.stack(list(infos["final_obs"][rows])))
            nxt_state[rows] = infos["final_state"][rows].reshape(len(rows), -1)
            acted[rows] = self._rows(fin["active"])[rows].astype(bool)
            outcome[rows] = self._rows(fin["outcome"])[rows]
        self._ret += rew
        self._outcome = outcome
        out = self._td(nxt_obs, nxt_state, ~(term | trunc))
        lrn = out.get("learner")
        lrn.set("reward", torch.from_numpy(rew.astype(np.float32)))
        lrn.set("terminated", torch.from_numpy(term & acted))
        lrn.set("truncated", torch.from_numpy(trunc & acted))
        timeout = over & (trunc & acted).any(-1)
        out.set("done", torch.from_numpy(over[:, None]))
        out.set("terminated", torch.from_numpy((over & ~timeout)[:, None]))
        out.set("truncated", torch.from_numpy(timeout[:, None]))
        # What the collector's partial reset hands back: the fresh episodes.
        self._obs, self._state = obs, state
        self._active = ~(term | trunc)
        if over.any():
            self._active[over] = True
            self._ret[over] = 0.0
            self._outcome[over] = 0
        return out


__all__ = ["SegregationTorchEnv", "TeamTorchEnv"]
