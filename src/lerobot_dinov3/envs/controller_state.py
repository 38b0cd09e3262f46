"""robosuite controller state that a flattened MuJoCo state does not carry.

Restoring `states[0]` of a recorded episode into a freshly reset env leaves the OSC controller with the
*reset* episode's nullspace target and the gripper's command ramp mid-way; both change the torques, so a
restored episode drifts 1-14 mm from the recording. Call `align_controllers` after every
reset-to-state (evaluation from dataset initial states, the abs-action converter, demo re-rendering).
"""

from __future__ import annotations

import numpy as np


def align_controllers(env) -> None:
    """Make the controller's hidden per-episode state match an episode that *starts* in the current sim state.

    Two pieces of controller state are not part of the flattened MuJoCo state, and both change the torques:
    the OSC nullspace target `initial_joint` (set by reset() to that episode's noisy initial joints) and the
    Panda gripper's command ramp `current_action` (zero after reset, +-0.2 per step). Without this, replaying
    states[0] in a freshly reset env starts from another episode's nullspace target (measured: ~7-14 mm of
    eef drift in 30 steps, which is why Diffusion Policy skips the first replay step).
    """
    robot = env.robots[0]
    for arm in robot.arms:
        controller = robot.part_controllers[arm]
        controller.update(force=True)
        controller.initial_joint = np.array(controller.joint_pos)
        gripper = robot.gripper.get(arm) if isinstance(robot.gripper, dict) else None
        if gripper is not None:
            gripper.current_action = np.zeros(gripper.dof)
