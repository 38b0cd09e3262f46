"""Push-T under Diffusion Policy's evaluation protocol, over gym-pusht (pymunk).

Differences from LeRobot's built-in `pusht` env, and why:
- 96x96 `pixels` really are 96x96 (the built-in config declares 384 but the env renders 96).
- Seeds follow DP's Push-T env: the initial state is drawn from `np.random.RandomState(seed)` in DP's order
  and ranges (agent x/y in [50, 450), block x/y in [100, 400), angle `randn*2pi - pi`), then set with the
  legacy block-position-before-angle order that gym-pusht keeps. So seed 100000+k is DP's k-th test
  episode; gym-pusht's own `reset(seed)` draws from a PCG64 generator instead and would give other states.
- `info["score"]`: DP's score, the running max over the episode of clip(coverage / 0.95, 0, 1). The
  per-step reward is clip(coverage / 0.95), so LeRobot's `avg_max_reward` equals DP's mean score.
- Diffusion Policy's Push-T "train" rows are seeded too: its `PushTImageRunner` calls `env.seed(seed)` for
  seeds `train_start_seed + i` (0..5, n_train 6), as for the test rows from `test_start_seed` 100000; it
  never replays dataset states on Push-T (its robomimic runner does). So `lerobot-eval --seed=0
  --eval.n_episodes=6` is DP's train rows here.
- Stored states (`reset(options={"state": s})`, init_states.npz, `init_states_path`) start episodes from
  the demos' own first states instead, with the same legacy order. Because the angle is applied after the
  position (rotating about the centre of gravity), the block's resulting body position is not `s[2:4]`:
  store the state an episode was *reset with* (`initial_state`), never `get_state()`.
- `import gym_pusht` at module top: async eval workers unpickle the factory below, which imports this
  module, which registers gym-pusht in that worker (LeRobot's built-in factory never does, hence its
  `NamespaceNotFound` in async mode).
"""

from __future__ import annotations

import logging
from typing import Any

import gym_pusht  # noqa: F401  (registers gym_pusht/* in whichever process imports this module)
import gymnasium as gym
import numpy as np
from gym_pusht.envs.pusht import PushTEnv
from gymnasium import spaces

from lerobot_dinov3.envs.init_states import load_init_states, requested_init_state
from lerobot_dinov3.features import (
    PUSHT_ACTION_DIM,
    PUSHT_FPS,
    PUSHT_IMAGE_SIZE,
    PUSHT_INIT_STATE_SIZE,
    PUSHT_MAX_STEPS,
    PUSHT_STATE_DIM,
    PUSHT_SUCCESS_COVERAGE,
    PUSHT_TASK_DESCRIPTION,
)

logger = logging.getLogger(__name__)

PUSHT_TASK = "PushT-v0"
PUSHT_WINDOW = 512.0  # pymunk world size in pixels; actions and agent_pos are in these units


def dp_initial_state(seed: int) -> np.ndarray:
    """Diffusion Policy's Push-T initial state for `seed`: [agent_x, agent_y, block_x, block_y, block_angle]."""
    rs = np.random.RandomState(seed=seed)
    return np.array(
        [
            rs.randint(50, 450),
            rs.randint(50, 450),
            rs.randint(100, 400),
            rs.randint(100, 400),
            rs.randn() * 2 * np.pi - np.pi,
        ],
        dtype=np.float64,
    )


class PushtDPEnv(gym.Env):
    metadata = {"render_modes": ["rgb_array"], "render_fps": PUSHT_FPS}

    def __init__(
        self,
        episode_length: int = PUSHT_MAX_STEPS,
        observation_size: int = PUSHT_IMAGE_SIZE,
        visualization_size: int = 384,
        init_states_path: str | None = None,
    ):
        super().__init__()
        self.task = PUSHT_TASK
        self.task_description = PUSHT_TASK_DESCRIPTION
        self._max_episode_steps = int(episode_length)
        self.render_mode = "rgb_array"
        self.observation_size = observation_size
        self._init_states = None if init_states_path is None else load_init_states(init_states_path)[1]
        # The pymunk space is only built in reset(), so constructing this in the parent process is cheap.
        self._env = PushTEnv(
            obs_type="pixels_agent_pos",
            render_mode="rgb_array",
            observation_width=observation_size,
            observation_height=observation_size,
            visualization_width=visualization_size,
            visualization_height=visualization_size,
        )
        self.observation_space = pusht_observation_space(observation_size)
        self.action_space = spaces.Box(0.0, PUSHT_WINDOW, (PUSHT_ACTION_DIM,), dtype=np.float32)
        self._t = 0
        self._score = 0.0
        self._obs: dict | None = None
        self.initial_state: np.ndarray | None = None  # the 5-d state the current episode was reset with

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        options = options or {}
        info: dict[str, Any] = {}
        state = options.get("state", options.get("reset_to_state"))
        if state is None:
            position, state = requested_init_state(options, self._init_states, seed)
            if position is not None:
                info["init_state_position"] = position
        if state is None:
            # Unseeded resets (gymnasium autoreset) continue this env's own RNG stream.
            state = dp_initial_state(int(seed) if seed is not None else int(self.np_random.integers(2**31)))
        state = np.asarray(state, dtype=np.float64).reshape(-1)
        if state.shape != (PUSHT_INIT_STATE_SIZE,):
            raise ValueError(
                f"a Push-T state has {PUSHT_INIT_STATE_SIZE} values [agent_x, agent_y, block_x, block_y, angle], got {state.shape}"
            )
        raw, _ = self._env.reset(options={"reset_to_state": state})
        self.initial_state = state
        self._t = 0
        self._score = 0.0
        self._obs = self._format_obs(raw)
        info.update(is_success=False, coverage=self._coverage(), score=0.0)
        return self._obs, info

    def step(self, action):
        action = np.asarray(action, dtype=np.float64).reshape(-1)
        if action.shape != (PUSHT_ACTION_DIM,):
            raise ValueError(f"expected a {PUSHT_ACTION_DIM}-d action, got shape {action.shape}")
        self._t += 1
        failure = None
        if not np.all(np.isfinite(action)):
            failure = "non-finite action"
        else:
            try:
                raw, _, _, _, raw_info = self._env.step(action)
                coverage = float(raw_info["coverage"])
                if not (np.all(np.isfinite(raw["agent_pos"])) and np.isfinite(coverage)):
                    failure = "NaN/inf in the pymunk state"
            except Exception as exc:  # noqa: BLE001 - a physics error ends this episode only
                failure = f"{type(exc).__name__}: {exc}"
        if failure is not None:
            logger.warning("pusht: simulator failure at step %d, episode counted as failed: %s", self._t, failure)
            info = {"is_success": False, "coverage": 0.0, "score": self._score, "sim_failure": failure}
            return self._obs, 0.0, True, False, info

        self._obs = self._format_obs(raw)
        reward = float(np.clip(coverage / PUSHT_SUCCESS_COVERAGE, 0.0, 1.0))
        self._score = max(self._score, reward)
        success = coverage > PUSHT_SUCCESS_COVERAGE
        terminated = success
        truncated = (not terminated) and self._t >= self._max_episode_steps
        info = {"is_success": success, "coverage": coverage, "score": self._score}
        return self._obs, reward, terminated, truncated, info

    def get_state(self) -> np.ndarray:
        """Current [agent_x, agent_y, block_x, block_y, block_angle] body poses (see the module docstring:
        not a reset input; store `initial_state` in init_states.npz)."""
        agent, block = self._env.agent, self._env.block
        return np.array([*agent.position, *block.position, block.angle], dtype=np.float64)

    def render(self):
        if self._obs is None:
            return np.zeros((self._env.visualization_height, self._env.visualization_width, 3), dtype=np.uint8)
        return np.ascontiguousarray(self._env.render(), dtype=np.uint8)

    def close(self):
        self._env.close()

    def _coverage(self) -> float:
        return float(self._env._get_coverage())

    def _format_obs(self, raw: dict) -> dict:
        return {
            "pixels": np.ascontiguousarray(raw["pixels"], dtype=np.uint8),
            "agent_pos": np.asarray(raw["agent_pos"], dtype=np.float32),
        }


def pusht_observation_space(observation_size: int = PUSHT_IMAGE_SIZE) -> spaces.Dict:
    return spaces.Dict(
        {
            "pixels": spaces.Box(0, 255, (observation_size, observation_size, 3), dtype=np.uint8),
            "agent_pos": spaces.Box(0.0, PUSHT_WINDOW, (PUSHT_STATE_DIM,), dtype=np.float32),
        }
    )


def make_pusht_env(**kwargs) -> PushtDPEnv:
    """Module-level factory, so `functools.partial(make_pusht_env, ...)` pickles for forkserver workers."""
    return PushtDPEnv(**kwargs)
