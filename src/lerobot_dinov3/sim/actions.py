"""Diffusion Policy's 10-d absolute action `[pos(3), rotation_6d(6), gripper(1)]` and robosuite's 7-d
absolute OSC_POSE command `[pos(3), rotvec(3), gripper(1)]` (world frame, `input_type="absolute"`)."""

from __future__ import annotations

import numpy as np

from lerobot_dinov3.sim.rotations import axis_angle_to_rotation_6d, matrix_to_rotation_6d, rotation_6d_to_axis_angle
from lerobot_dinov3.sim.state import eef_pose


def abs10_to_robosuite(action: np.ndarray) -> np.ndarray:
    action = np.asarray(action, dtype=np.float64)
    rotvec = rotation_6d_to_axis_angle(action[..., 3:9])
    return np.concatenate([action[..., :3], rotvec, action[..., 9:10]], axis=-1)


def robosuite_to_abs10(action7: np.ndarray) -> np.ndarray:
    action7 = np.asarray(action7, dtype=np.float64)
    rot6d = axis_angle_to_rotation_6d(action7[..., 3:6])
    return np.concatenate([action7[..., :3], rot6d, action7[..., 6:7]], axis=-1)


def hold_pose_abs10(env, gripper: float = -1.0) -> np.ndarray:
    """The 10-d absolute action that asks OSC to hold the current eef site pose."""
    pos, mat = eef_pose(env)
    return np.concatenate([pos, matrix_to_rotation_6d(mat), [gripper]])
