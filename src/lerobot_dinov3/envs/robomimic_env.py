"""Gymnasium env over robosuite 1.5.1 for the robomimic tasks (Lift, PickPlaceCan, NutAssemblySquare).

Observations follow the robomimic ph image datasets and the shared layout in `features.py`:
`{"pixels": {"agentview": HxWx3 uint8, "robot0_eye_in_hand": HxWx3 uint8}, "agent_pos": float32[9]}`,
which LeRobot's `preprocess_observation` turns into `observation.images.<camera>` / `observation.state`.

Actions:
- "delta": robomimic's 7-d OSC_POSE delta in [-1, 1] (scaled by robosuite to 5 cm / 0.5 rad per step).
- "abs": Diffusion Policy's 10-d `[pos(3), rotation_6d(6), gripper(1)]` goal pose of the eef site in the
  world frame, handed to robosuite's OSC_POSE with `input_type="absolute"`, `input_ref_frame="world"`
  (with the default "base" frame a world-frame target lands ~1 m off).

robosuite is imported lazily (inside the worker that owns the sim): LeRobot builds vector envs with
forkserver workers, and an EGL context must never be created in the parent and inherited.
"""

from __future__ import annotations

import logging
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from lerobot_dinov3.envs.init_states import load_init_states, requested_init_state
from lerobot_dinov3.features import (
    ROBOMIMIC_ACTION_DIMS,
    ROBOMIMIC_CAMERAS,
    ROBOMIMIC_FPS,
    ROBOMIMIC_IMAGE_SIZE,
    ROBOMIMIC_MAX_STEPS,
    ROBOMIMIC_STATE_DIM,
    ROBOMIMIC_STATE_KEYS,
    ROBOMIMIC_TASK_DESCRIPTIONS,
)
from lerobot_dinov3.sim.actions import abs10_to_robosuite, hold_pose_abs10
from lerobot_dinov3.sim.health import SimHealth
from lerobot_dinov3.sim.robosuite_env import check_task, make_robosuite_env
from lerobot_dinov3.sim.state import flat_state, observe

logger = logging.getLogger(__name__)

# World-frame box for absolute eef positions (the Panda base sits at (-0.56, 0, 0.912), reach < 1 m).
# Only used to declare the gym space; robosuite itself does not clip absolute goals.
ABS_POSITION_BOUND = 2.0


class RobomimicEnv(gym.Env):
    """One robomimic task; the robosuite sim is built on the first reset (inside the worker process)."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": ROBOMIMIC_FPS}

    def __init__(
        self,
        task: str = "lift",
        action_mode: str = "delta",
        episode_length: int = ROBOMIMIC_MAX_STEPS,
        render_setting: str = "fast",
        init_states_path: str | None = None,
        camera_size: int = ROBOMIMIC_IMAGE_SIZE,
    ):
        super().__init__()
        check_task(task, action_mode)
        self.task = task
        self.task_description = ROBOMIMIC_TASK_DESCRIPTIONS[task]
        self.action_mode = action_mode
        self._max_episode_steps = int(episode_length)
        self.render_setting = render_setting
        self.render_mode = "rgb_array"
        self.camera_size = camera_size
        self.init_states_path = init_states_path
        self._init_states: list[np.ndarray] | None = None
        if init_states_path is not None:
            _, self._init_states = load_init_states(init_states_path)

        self.observation_space = robomimic_observation_space(camera_size)
        self.action_space = robomimic_action_space(action_mode)

        self._env = None  # robosuite env, created lazily
        self._t = 0
        self._obs: dict | None = None
        self._health = SimHealth()

    # -- sim access ------------------------------------------------------------------------------------

    @property
    def sim_env(self):
        """The raw robosuite env (built on first access)."""
        if self._env is None:
            self._env = make_robosuite_env(self.task, self.action_mode, self.render_setting, self.camera_size)
        return self._env

    def get_state(self) -> np.ndarray:
        """Flattened MuJoCo state (time, qpos, qvel), the format stored in init_states.npz."""
        return flat_state(self.sim_env)

    def current_abs_action(self, gripper: float = -1.0) -> np.ndarray:
        """The 10-d absolute action that asks OSC to hold the current eef site pose."""
        return hold_pose_abs10(self.sim_env, gripper).astype(np.float32)

    def is_success(self) -> bool:
        return bool(self.sim_env._check_success())

    # -- gym API ---------------------------------------------------------------------------------------

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        options = options or {}
        env = self.sim_env
        state = options.get("state")
        info: dict[str, Any] = {}
        if state is None:
            position, state = requested_init_state(options, self._init_states, seed)
            if position is not None:
                info["init_state_position"] = position
        if seed is not None:
            # robosuite 1.5 task classes have no seed argument: placement samplers and joint-init noise draw
            # from the global numpy RNG.
            np.random.seed(seed)
        env.reset()
        try:
            raw = observe(env, self.render_setting, state)
        except ValueError as err:
            raise ValueError(f"{self.task}: {err}") from None
        self._t = 0
        self._health.reset(env.sim)
        self._obs = self._format_obs(raw)
        info["is_success"] = False
        return self._obs, info

    def step(self, action):
        action = np.asarray(action, dtype=np.float64).reshape(-1)
        if action.shape[0] != self.action_space.shape[0]:
            raise ValueError(f"expected a {self.action_space.shape[0]}-d action, got shape {action.shape}")
        self._t += 1
        failure = None
        raw = None
        if not np.all(np.isfinite(action)):
            failure = "non-finite action"
        else:
            command = abs10_to_robosuite(action) if self.action_mode == "abs" else action
            try:
                raw, _, _, _ = self.sim_env.step(command)
                failure = self._health.check(self.sim_env.sim)
            except Exception as exc:  # noqa: BLE001 - any sim/controller error ends this episode only
                failure = f"{type(exc).__name__}: {exc}"
        if failure is not None:
            logger.warning(
                "%s: simulator failure at step %d, episode counted as failed: %s", self.task, self._t, failure
            )
            info = {"is_success": False, "sim_failure": failure}
            return self._obs, 0.0, True, False, info

        self._obs = self._format_obs(raw)
        success = self.is_success()
        terminated = success
        truncated = (not terminated) and self._t >= self._max_episode_steps
        info = {"is_success": success}
        reward = float(success)
        return self._obs, reward, terminated, truncated, info

    def render(self):
        """Both cameras side by side (what the policy sees), uint8; free since they were rendered already."""
        if self._obs is None:
            size = self.camera_size
            return np.zeros((size, size * len(ROBOMIMIC_CAMERAS), 3), dtype=np.uint8)
        return np.concatenate([self._obs["pixels"][cam] for cam in ROBOMIMIC_CAMERAS], axis=1)

    def close(self):
        if self._env is not None:
            self._env.close()
            self._env = None

    # -- helpers ---------------------------------------------------------------------------------------

    def _format_obs(self, raw: dict) -> dict:
        pixels = {cam: np.ascontiguousarray(raw[f"{cam}_image"], dtype=np.uint8) for cam in ROBOMIMIC_CAMERAS}
        state = np.concatenate([np.asarray(raw[k]).reshape(-1) for k in ROBOMIMIC_STATE_KEYS]).astype(np.float32)
        return {"pixels": pixels, "agent_pos": state}


def robomimic_observation_space(camera_size: int = ROBOMIMIC_IMAGE_SIZE) -> spaces.Dict:
    image = spaces.Box(0, 255, (camera_size, camera_size, 3), dtype=np.uint8)
    return spaces.Dict(
        {
            "pixels": spaces.Dict({cam: image for cam in ROBOMIMIC_CAMERAS}),
            "agent_pos": spaces.Box(-np.inf, np.inf, (ROBOMIMIC_STATE_DIM,), dtype=np.float32),
        }
    )


def robomimic_action_space(action_mode: str) -> spaces.Box:
    if action_mode == "delta":
        return spaces.Box(-1.0, 1.0, (ROBOMIMIC_ACTION_DIMS["delta"],), dtype=np.float32)
    low = np.array([-ABS_POSITION_BOUND] * 3 + [-1.0] * 6 + [-1.0], dtype=np.float32)
    return spaces.Box(low, -low, dtype=np.float32)


def make_robomimic_env(**kwargs) -> RobomimicEnv:
    """Module-level factory, so `functools.partial(make_robomimic_env, ...)` pickles for forkserver workers."""
    return RobomimicEnv(**kwargs)
