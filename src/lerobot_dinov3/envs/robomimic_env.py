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

from lerobot_dinov3.envs.controller_state import align_controllers
from lerobot_dinov3.envs.features import (
    ROBOMIMIC_ACTION_DIMS,
    ROBOMIMIC_CAMERAS,
    ROBOMIMIC_FPS,
    ROBOMIMIC_IMAGE_SIZE,
    ROBOMIMIC_MAX_STEPS,
    ROBOMIMIC_STATE_DIM,
    ROBOMIMIC_STATE_KEYS,
    ROBOMIMIC_TASK_DESCRIPTIONS,
    ROBOMIMIC_TASKS,
)
from lerobot_dinov3.envs.init_states import load_init_states, requested_init_state
from lerobot_dinov3.envs.robosuite_render import apply_render_setting, choose_egl_device, ensure_render_setting
from lerobot_dinov3.envs.rotations import (
    axis_angle_to_rotation_6d,
    matrix_to_rotation_6d,
    rotation_6d_to_axis_angle,
)

logger = logging.getLogger(__name__)

# World-frame box for absolute eef positions (the Panda base sits at (-0.56, 0, 0.912), reach < 1 m).
# Only used to declare the gym space; robosuite itself does not clip absolute goals.
ABS_POSITION_BOUND = 2.0


def make_robosuite_env(
    task: str,
    action_space: str = "delta",
    render: str = "fast",
    camera_size: int = ROBOMIMIC_IMAGE_SIZE,
    use_cameras: bool = True,
):
    """Create the raw robosuite env exactly as evaluation and demo generation need it.

    Panda + OSC_POSE (robosuite's default_panda.json has robomimic's gains), 20 Hz, sparse reward,
    `hard_reset=False` (a hard reset recompiles the XML and rebuilds the GL context on every reset, 1-2.5 s,
    and would drop the render setting), images in the "opencv" convention (= robomimic's vertical flip).
    """
    if task not in ROBOMIMIC_TASKS:
        raise ValueError(f"unknown robomimic task {task!r}; valid tasks: {', '.join(ROBOMIMIC_TASKS)}")
    if action_space not in ROBOMIMIC_ACTION_DIMS:
        raise ValueError(f"unknown action_space {action_space!r}; valid: {', '.join(ROBOMIMIC_ACTION_DIMS)}")
    import robosuite
    import robosuite.macros as macros
    from robosuite import load_composite_controller_config

    # robosuite logs a warning per missing body part (left arm, torso, ...) at every make and reset.
    logging.getLogger("robosuite_logs").setLevel(logging.ERROR)
    # Read when the camera observables are built, so it must be set before make.
    macros.IMAGE_CONVENTION = "opencv"
    if use_cameras:
        choose_egl_device()
    controller = load_composite_controller_config(controller="BASIC", robot="Panda")
    if action_space == "abs":
        arm = controller["body_parts"]["right"]
        arm["input_type"] = "absolute"
        arm["input_ref_frame"] = "world"
    env = robosuite.make(
        ROBOMIMIC_TASKS[task],
        robots="Panda",
        controller_configs=controller,
        has_renderer=False,
        has_offscreen_renderer=use_cameras,
        use_camera_obs=use_cameras,
        use_object_obs=True,
        camera_names=list(ROBOMIMIC_CAMERAS),
        camera_heights=camera_size,
        camera_widths=camera_size,
        camera_depths=False,
        reward_shaping=False,
        control_freq=ROBOMIMIC_FPS,
        horizon=10**9,
        ignore_done=True,  # episode ends are this wrapper's business (success / episode_length)
        hard_reset=False,
    )
    if use_cameras:
        apply_render_setting(env.sim, render)
    return env


def abs_action_to_robosuite(action: np.ndarray) -> np.ndarray:
    """10-d [pos, rotation_6d, gripper] -> robosuite's absolute 7-d [pos, rotvec, gripper]."""
    action = np.asarray(action, dtype=np.float64)
    rotvec = rotation_6d_to_axis_angle(action[..., 3:9])
    return np.concatenate([action[..., :3], rotvec, action[..., 9:10]], axis=-1)


def robosuite_action_to_abs(action7: np.ndarray) -> np.ndarray:
    """robosuite's absolute 7-d [pos, rotvec, gripper] -> 10-d [pos, rotation_6d, gripper]."""
    action7 = np.asarray(action7, dtype=np.float64)
    rot6d = axis_angle_to_rotation_6d(action7[..., 3:6])
    return np.concatenate([action7[..., :3], rot6d, action7[..., 6:7]], axis=-1)


def eef_site_pose(env) -> tuple[np.ndarray, np.ndarray]:
    """World position and rotation matrix of the eef (grip) site: the frame OSC_POSE controls."""
    robot = env.robots[0]
    site = robot.eef_site_id["right"]
    pos = np.array(env.sim.data.site_xpos[site], dtype=np.float64)
    mat = np.array(env.sim.data.site_xmat[site], dtype=np.float64).reshape(3, 3)
    return pos, mat


# MuJoCo warnings that mean the integration blew up. With auto-reset enabled (the default) MuJoCo then
# silently resets mjData to the model defaults, so these counters (and a jump back in sim time) are the
# only trace of it.
_INSTABILITY_WARNINGS = ("mjWARN_BADQPOS", "mjWARN_BADQVEL", "mjWARN_BADQACC")


class RobomimicEnv(gym.Env):
    """One robomimic task; the robosuite sim is built on the first reset (inside the worker process)."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": ROBOMIMIC_FPS}

    def __init__(
        self,
        task: str = "lift",
        action_space: str = "delta",
        episode_length: int = ROBOMIMIC_MAX_STEPS,
        render_setting: str = "fast",
        init_states_path: str | None = None,
        camera_size: int = ROBOMIMIC_IMAGE_SIZE,
    ):
        super().__init__()
        if task not in ROBOMIMIC_TASKS:
            raise ValueError(f"unknown robomimic task {task!r}; valid tasks: {', '.join(ROBOMIMIC_TASKS)}")
        if action_space not in ROBOMIMIC_ACTION_DIMS:
            raise ValueError(f"unknown action_space {action_space!r}; valid: {', '.join(ROBOMIMIC_ACTION_DIMS)}")
        self.task = task
        self.task_description = ROBOMIMIC_TASK_DESCRIPTIONS[task]
        self.action_mode = action_space
        self._max_episode_steps = int(episode_length)
        self.render_setting = render_setting
        self.render_mode = "rgb_array"
        self.camera_size = camera_size
        self.init_states_path = init_states_path
        self._init_states: list[np.ndarray] | None = None
        if init_states_path is not None:
            _, self._init_states = load_init_states(init_states_path)

        self.observation_space = robomimic_observation_space(camera_size)
        self.action_space = robomimic_action_space(action_space)

        self._env = None  # robosuite env, created lazily
        self._t = 0
        self._obs: dict | None = None
        self._finished: tuple | None = None
        self._last_time = 0.0
        self._warning_counts: dict[str, int] = {}

    # -- sim access ------------------------------------------------------------------------------------

    @property
    def sim_env(self):
        """The raw robosuite env (built on first access)."""
        if self._env is None:
            self._env = make_robosuite_env(self.task, self.action_mode, self.render_setting, self.camera_size)
        return self._env

    def get_state(self) -> np.ndarray:
        """Flattened MuJoCo state (time, qpos, qvel), the format stored in init_states.npz."""
        return np.array(self.sim_env.sim.get_state().flatten(), dtype=np.float64)

    def current_abs_action(self, gripper: float = -1.0) -> np.ndarray:
        """The 10-d absolute action that asks OSC to hold the current eef site pose."""
        pos, mat = eef_site_pose(self.sim_env)
        return np.concatenate([pos, matrix_to_rotation_6d(mat), [gripper]]).astype(np.float32)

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
        if state is not None:
            self._set_flat_state(state)
        ensure_render_setting(env.sim, self.render_setting)
        raw = env._get_observations(force_update=True)
        self._t = 0
        self._finished = None
        self._snapshot_health()
        self._obs = self._format_obs(raw)
        info["is_success"] = False
        return self._obs, info

    def _set_flat_state(self, state) -> None:
        # robomimic's reset_to without a model XML: the XML never changes here (hard_reset=False), so only
        # mjData is replaced.
        env = self.sim_env
        state = np.asarray(state, dtype=np.float64).reshape(-1)
        expected = env.sim.get_state().flatten().shape[0]
        if state.shape[0] != expected:
            raise ValueError(f"{self.task}: stored state has {state.shape[0]} values, the sim expects {expected}")
        env.sim.reset()
        env.sim.set_state_from_flattened(state)
        env.sim.forward()
        align_controllers(env)

    def step(self, action):
        if self._finished is not None:
            # Stepping past the end (a vector env that does not autoreset): repeat the terminal transition.
            obs, _, terminated, truncated, info = self._finished
            return obs, 0.0, terminated, truncated, info
        action = np.asarray(action, dtype=np.float64).reshape(-1)
        if action.shape[0] != self.action_space.shape[0]:
            raise ValueError(f"expected a {self.action_space.shape[0]}-d action, got shape {action.shape}")
        self._t += 1
        failure = None
        raw = None
        if not np.all(np.isfinite(action)):
            failure = "non-finite action"
        else:
            command = abs_action_to_robosuite(action) if self.action_mode == "abs" else action
            try:
                raw, _, _, _ = self.sim_env.step(command)
                failure = self._check_health()
            except Exception as exc:  # noqa: BLE001 - any sim/controller error ends this episode only
                failure = f"{type(exc).__name__}: {exc}"
        if failure is not None:
            logger.warning(
                "%s: simulator failure at step %d, episode counted as failed: %s", self.task, self._t, failure
            )
            info = {"is_success": False, "sim_failure": failure}
            self._finished = (self._obs, 0.0, True, False, info)
            return self._obs, 0.0, True, False, info

        self._obs = self._format_obs(raw)
        success = self.is_success()
        terminated = success
        truncated = (not terminated) and self._t >= self._max_episode_steps
        info = {"is_success": success}
        reward = float(success)
        if terminated or truncated:
            self._finished = (self._obs, 0.0, terminated, truncated, info)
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

    def _snapshot_health(self) -> None:
        import mujoco

        data = self.sim_env.sim.data._data
        self._warning_counts = {
            name: int(data.warning[int(getattr(mujoco.mjtWarning, name))].number) for name in _INSTABILITY_WARNINGS
        }
        self._last_time = float(data.time)

    def _check_health(self) -> str | None:
        """Why the last step is not trustworthy, or None."""
        import mujoco

        data = self.sim_env.sim.data._data
        for name in _INSTABILITY_WARNINGS:
            count = int(data.warning[int(getattr(mujoco.mjtWarning, name))].number)
            if count > self._warning_counts.get(name, 0):
                return f"MuJoCo {name} (simulation unstable; MuJoCo auto-reset the state)"
        if not (np.all(np.isfinite(data.qpos)) and np.all(np.isfinite(data.qvel))):
            return "NaN/inf in qpos/qvel"
        if float(data.time) < self._last_time:
            return "sim time went backwards (MuJoCo auto-reset after an instability)"
        self._last_time = float(data.time)
        return None


def robomimic_observation_space(camera_size: int = ROBOMIMIC_IMAGE_SIZE) -> spaces.Dict:
    image = spaces.Box(0, 255, (camera_size, camera_size, 3), dtype=np.uint8)
    return spaces.Dict(
        {
            "pixels": spaces.Dict({cam: image for cam in ROBOMIMIC_CAMERAS}),
            "agent_pos": spaces.Box(-np.inf, np.inf, (ROBOMIMIC_STATE_DIM,), dtype=np.float32),
        }
    )


def robomimic_action_space(action_space: str) -> spaces.Box:
    if action_space == "delta":
        return spaces.Box(-1.0, 1.0, (ROBOMIMIC_ACTION_DIMS["delta"],), dtype=np.float32)
    low = np.array([-ABS_POSITION_BOUND] * 3 + [-1.0] * 6 + [-1.0], dtype=np.float32)
    return spaces.Box(low, -low, dtype=np.float32)


def make_robomimic_env(**kwargs) -> RobomimicEnv:
    """Module-level factory, so `functools.partial(make_robomimic_env, ...)` pickles for forkserver workers."""
    return RobomimicEnv(**kwargs)
