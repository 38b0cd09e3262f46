"""Delta OSC_POSE actions -> Diffusion Policy's absolute [pos, rotation_6d, gripper] actions.

An absolute action is the pose the OSC controller was *aiming at* when it received the delta action, so
it is computed the way Diffusion Policy does it: put the simulator into each recorded state, hand the
delta action to a real robosuite OSC controller and read back the goal it derives. Re-implementing the
controller's scaling/clipping/frame arithmetic by hand would silently drift from robosuite.

robosuite 1.5.1 differences from the robosuite 1.2 that recorded robomimic ph (both checked in its source):
- the arm controller's goal is expressed in its `input_ref_frame`; the default is "base" (the Panda base
  sits at world (-0.56, 0, 0.912)), so goal_pos/goal_ori are mapped to world with the controller origin.
  Deltas are applied in the base frame; the Panda base is unrotated in Lift/Can/Square, so this equals
  robosuite 1.2's world-frame deltas.
- goal_update_mode "achieved" (the default) recomputes the goal from the current eef pose at every policy
  step, so the result depends only on the state and the delta, never on the previous goal.
- `control_delta` is ignored; absolute replay needs input_type="absolute" with input_ref_frame="world".
"""

from __future__ import annotations

import copy
import inspect
from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from lerobot_dinov3.envs.controller_state import align_controllers
from lerobot_dinov3.envs.rotations import axis_angle_to_rotation_6d, rotation_6d_to_axis_angle

# env kwargs that only concern rendering or observations: a replay env needs neither.
_RENDER_OVERRIDES = {
    "has_renderer": False,
    "has_offscreen_renderer": False,
    "use_camera_obs": False,
    "ignore_done": True,
    "hard_reset": False,
}


def controller_is_absolute(env_kwargs: dict) -> bool:
    """Whether the file's controller config says its actions are already absolute (e.g. DP's image_abs.hdf5)."""
    cfg = env_kwargs.get("controller_configs") or {}
    arm_cfgs = [cfg] if "type" in cfg and "body_parts" not in cfg else list(_arm_configs(cfg))
    for arm in arm_cfgs:
        if arm.get("control_delta") is False or arm.get("input_type") == "absolute":
            return True
    return False


def _arm_configs(composite: dict):
    for name, part in composite.get("body_parts", {}).items():
        if name in ("right", "left") and isinstance(part, dict):
            yield part


def composite_controller_config(env_kwargs: dict, absolute: bool) -> dict:
    """The file's controller config as a robosuite 1.5 composite config, forced to delta or absolute input."""
    from robosuite import load_composite_controller_config
    from robosuite.controllers.composite.composite_controller_factory import (
        refactor_composite_controller_config,
    )

    robots = env_kwargs.get("robots", "Panda")
    robot = robots[0] if isinstance(robots, (list, tuple)) else robots
    old = env_kwargs.get("controller_configs")
    if old is None:
        cfg = load_composite_controller_config(robot=robot)
    else:
        cfg = refactor_composite_controller_config(copy.deepcopy(old), robot_type=robot, arms=["right"])
    cfg = copy.deepcopy(cfg)
    for arm in _arm_configs(cfg):
        arm.pop("control_delta", None)
        if absolute:
            arm["input_type"] = "absolute"
            arm["input_ref_frame"] = "world"
        else:
            arm["input_type"] = "delta"
    return cfg


def make_replay_env(env_args: dict, absolute: bool):
    """A camera-less robosuite env built from a robomimic file's env_args."""
    import robosuite
    from robosuite.environments.base import REGISTERED_ENVS

    env_name = env_args["env_name"]
    kwargs = dict(env_args.get("env_kwargs", {}))
    accepted = set(inspect.signature(REGISTERED_ENVS[env_name].__init__).parameters)
    # Files from older robosuite carry kwargs 1.5.1 no longer knows (and camera settings we do not need).
    kwargs = {k: v for k, v in kwargs.items() if k in accepted}
    kwargs.update(_RENDER_OVERRIDES)
    kwargs.pop("camera_names", None)
    kwargs["controller_configs"] = composite_controller_config(env_args.get("env_kwargs", {}), absolute)
    kwargs.setdefault("robots", "Panda")
    env = robosuite.make(env_name, **kwargs)
    env.reset()
    return env


def set_sim_state(env, state: np.ndarray) -> None:
    env.sim.set_state_from_flattened(np.asarray(state, dtype=np.float64))
    env.sim.forward()


def _arm(env):
    robot = env.robots[0]
    return robot, robot.part_controllers["right"]


def eef_pose(env) -> tuple[np.ndarray, np.ndarray]:
    """World-frame grip-site position and rotation matrix, as the OSC controller sees them."""
    _, arm = _arm(env)
    arm.update(force=True)
    return np.array(arm.ref_pos), np.array(arm.ref_ori_mat)


def world_goal(arm) -> tuple[np.ndarray, np.ndarray]:
    """The controller's goal pose mapped from its input_ref_frame to the world frame."""
    if arm.input_ref_frame == "world":
        return np.array(arm.goal_pos), np.array(arm.goal_ori)
    return arm.origin_pos + arm.origin_ori @ arm.goal_pos, arm.origin_ori @ arm.goal_ori


class AbsoluteActionConverter:
    """Holds one delta-controller replay env and turns a demo's (states, delta actions) into 10-d actions."""

    def __init__(self, env_args: dict):
        self.env = make_replay_env(env_args, absolute=False)
        self.state_dim = self.env.sim.get_state().flatten().shape[0]

    def convert(self, states: np.ndarray, actions: np.ndarray) -> np.ndarray:
        robot, arm = _arm(self.env)
        out = np.empty((len(actions), 10), dtype=np.float64)
        for t, (state, action) in enumerate(zip(states, actions, strict=True)):
            set_sim_state(self.env, state)
            # Origin (base pose) and eef reference must be read from *this* state, not the previous one.
            robot.composite_controller.update_state()
            arm.update(force=True)
            arm.set_goal(np.asarray(action[:6], dtype=np.float64))
            pos, ori = world_goal(arm)
            out[t, :3] = pos
            out[t, 3:9] = axis_angle_to_rotation_6d(Rotation.from_matrix(ori).as_rotvec())
            out[t, 9] = action[6]
        return out

    def close(self) -> None:
        self.env.close()


def absolute_from_rotvec(actions: np.ndarray) -> np.ndarray:
    """[pos, rotvec, gripper] (already-absolute files) -> [pos, rotation_6d, gripper]."""
    actions = np.asarray(actions, dtype=np.float64)
    return np.concatenate([actions[:, :3], axis_angle_to_rotation_6d(actions[:, 3:6]), actions[:, 6:7]], axis=1)


def to_env_action(abs10: np.ndarray) -> np.ndarray:
    """10-d dataset action -> the 7-d [pos, rotvec, gripper] an absolute-OSC env steps with."""
    abs10 = np.asarray(abs10, dtype=np.float64)
    return np.concatenate([abs10[..., :3], rotation_6d_to_axis_angle(abs10[..., 3:9]), abs10[..., 9:]], axis=-1)


@dataclass
class ReplayError:
    """One-step replay error: from states[t], step the absolute env with action t, compare to states[t+1]."""

    pos_mean_m: float
    pos_max_m: float
    rot_mean_rad: float
    rot_max_rad: float
    steps: int


def one_step_replay_error(abs_env, states: np.ndarray, abs_actions: np.ndarray) -> ReplayError:
    """Diffusion Policy's check of converted actions: every step restarts from the recorded state.

    The env is aligned to states[0] once (see align_controllers); stepping in order then carries the gripper
    ramp exactly as the recording did, so every step, the first included, is counted.
    """
    pos_err, rot_err = [], []
    targets = []
    for state in states[1:]:
        set_sim_state(abs_env, state)
        targets.append(eef_pose(abs_env))
    set_sim_state(abs_env, states[0])
    align_controllers(abs_env)
    for t in range(len(states) - 1):
        set_sim_state(abs_env, states[t])
        abs_env.step(to_env_action(abs_actions[t]))
        pos, ori = eef_pose(abs_env)
        target_pos, target_ori = targets[t]
        pos_err.append(np.linalg.norm(pos - target_pos))
        rot_err.append(np.linalg.norm(Rotation.from_matrix(ori @ target_ori.T).as_rotvec()))
    if not pos_err:
        return ReplayError(0.0, 0.0, 0.0, 0.0, 0)
    return ReplayError(
        float(np.mean(pos_err)), float(np.max(pos_err)), float(np.mean(rot_err)), float(np.max(rot_err)), len(pos_err)
    )
