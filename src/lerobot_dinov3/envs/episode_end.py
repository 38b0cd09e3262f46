"""What both of our gym envs do once an episode has ended."""

from __future__ import annotations

import gymnasium as gym


class LatchedEpisodeEnd(gym.Env):
    """Once an episode ends (success, time limit, or a simulator failure), every further `step` replays the
    terminal transition with zero reward until the next `reset`.

    Vector envs get the same from LeRobot's `FreezeAfterEpisodeEnd` (envs/vector.py); this keeps a caller
    that steps the bare env from driving a sim that has already failed. Subclasses implement
    `_step(action)` and call `_start_episode()` in `reset`.
    """

    _finished: tuple | None = None

    def _start_episode(self) -> None:
        self._finished = None

    def _step(self, action) -> tuple:
        raise NotImplementedError

    def step(self, action):
        if self._finished is not None:
            obs, _, terminated, truncated, info = self._finished
            return obs, 0.0, terminated, truncated, info
        obs, reward, terminated, truncated, info = self._step(action)
        if terminated or truncated:
            self._finished = (obs, 0.0, terminated, truncated, info)
        return obs, reward, terminated, truncated, info
