"""robosuite controller state that a flattened MuJoCo state does not carry, and controller configs from files.

Restoring `states[0]` of a recorded episode into a freshly reset env leaves the OSC controller with the
*reset* episode's nullspace target and the gripper's command ramp mid-way; both change the torques, so a
restored episode drifts millimetres away from the recording. Call `align_controllers` after every
reset-to-state (evaluation from dataset initial states, the abs-action converter, demo re-rendering).
"""

from __future__ import annotations

import numpy as np


def align_controllers(env) -> None:
    """Make the controller's hidden per-episode state match an episode that *starts* in the current sim state.

    Two pieces of controller state are not part of the flattened MuJoCo state, and both change the torques:
    the OSC nullspace target `initial_joint` (set by reset() to that episode's noisy initial joints) and the
    Panda gripper's command ramp `current_action` (zero after reset, +-0.2 per step). Without this, replaying
    states[0] in a freshly reset env starts from another episode's nullspace target (the eef drifts by
    millimetres within 30 steps, which is why Diffusion Policy skips the first replay step).
    """
    robot = env.robots[0]
    for arm in robot.arms:
        controller = robot.part_controllers[arm]
        controller.update(force=True)
        controller.initial_joint = np.array(controller.joint_pos)
        gripper = robot.gripper.get(arm) if isinstance(robot.gripper, dict) else None
        if gripper is not None:
            gripper.current_action = np.zeros(gripper.dof)


def _arm_configs(composite: dict):
    for name, part in composite.get("body_parts", {}).items():
        if name in ("right", "left") and isinstance(part, dict):
            yield part


def controller_is_absolute(env_kwargs: dict) -> bool:
    """Whether a file's controller config says its actions are already absolute (e.g. DP's image_abs.hdf5)."""
    cfg = env_kwargs.get("controller_configs") or {}
    arm_cfgs = [cfg] if "type" in cfg and "body_parts" not in cfg else list(_arm_configs(cfg))
    return any(arm.get("control_delta") is False or arm.get("input_type") == "absolute" for arm in arm_cfgs)


def composite_controller_config(env_kwargs: dict, absolute: bool) -> dict:
    """A file's controller config as a robosuite 1.5 composite config, forced to delta or absolute input
    (robomimic ph files carry robosuite 1.2's single-arm config, whose `control_delta` 1.5 ignores)."""
    import copy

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
        set_arm_input(arm, absolute)
    return cfg


def set_arm_input(arm: dict, absolute: bool) -> None:
    """An arm controller config takes absolute world-frame goal poses, or deltas. Absolute goals need the
    world input frame: with robosuite's default "base" frame a world-frame target lands ~1 m off."""
    if absolute:
        arm["input_type"] = "absolute"
        arm["input_ref_frame"] = "world"
    else:
        arm["input_type"] = "delta"


def arm_controller(env):
    """The Panda's robot and its right-arm (OSC_POSE) part controller."""
    robot = env.robots[0]
    return robot, robot.part_controllers["right"]


def world_goal(arm) -> tuple[np.ndarray, np.ndarray]:
    """An arm controller's goal pose mapped from its input_ref_frame to the world frame."""
    if arm.input_ref_frame == "world":
        return np.array(arm.goal_pos), np.array(arm.goal_ori)
    return arm.origin_pos + arm.origin_ori @ arm.goal_pos, arm.origin_ori @ arm.goal_ori


def delta_action_goal(env, state, delta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The world-frame goal pose (position, rotation matrix) the arm's delta controller derives from the
    6-d arm part of a delta action when the sim is in `state`: what that action was aiming at."""
    from lerobot_dinov3.sim.state import set_flat_state

    robot, arm = arm_controller(env)
    set_flat_state(env, state)
    # Origin (base pose) and eef reference must be read from *this* state, not the previous one.
    robot.composite_controller.update_state()
    arm.update(force=True)
    arm.set_goal(np.asarray(delta[:6], dtype=np.float64))
    return world_goal(arm)
