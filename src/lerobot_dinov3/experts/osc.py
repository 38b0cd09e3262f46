"""Delta OSC_POSE action helpers shared by the robosuite experts.

robosuite's OSC_POSE in delta mode scales a 7-d action in [-1, 1] to a goal offset of at most 5 cm and
0.5 rad per step (robomimic's gains, see sim/robosuite_env.py). A proportional law on the pose error is
enough for the scripted tasks: it saturates far from the target (constant 1 m/s-ish speed) and slows down
near it, which is also how human teleoperation data looks (fast transit, careful final approach).
Orientation is driven from the eef *site* frame because that is the frame the controller moves.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
from scipy.spatial.transform import Rotation

GRIPPER_OPEN = -1.0
GRIPPER_CLOSE = 1.0

# Top-down grasp frame of the Panda grip site with yaw 0 (the pose robosuite resets to, minus joint noise):
# site x (finger closing direction) along world y, site z pointing down.
TOP_DOWN = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])


@lru_cache(maxsize=1)
def rotation_per_unit_action() -> float:
    """Radians one unit of the delta action's rotation part asks for: the controller's own output_max."""
    from lerobot_dinov3.sim.robosuite_env import controller_config

    return float(controller_config("delta")["body_parts"]["right"]["output_max"][3])


def yaw_matrix(yaw: float) -> np.ndarray:
    c, s = np.cos(yaw), np.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def top_down(yaw: float = 0.0) -> np.ndarray:
    """Top-down gripper orientation rotated by `yaw` about world z."""
    return yaw_matrix(yaw) @ TOP_DOWN


def wrap_half_turn(angle: float) -> float:
    """Wrap into (-pi/2, pi/2]: a parallel gripper is symmetric under a half turn about its axis."""
    angle = (angle + np.pi / 2) % np.pi - np.pi / 2
    return np.pi / 2 if np.isclose(angle, -np.pi / 2) else angle


def yaw_of_quat_xyzw(quat: np.ndarray) -> float:
    """Heading of a body's x-axis in the world xy plane."""
    x_axis = Rotation.from_quat(quat).as_matrix()[:, 0]
    return float(np.arctan2(x_axis[1], x_axis[0]))


def delta_action(
    eef_pos: np.ndarray,
    eef_rot: np.ndarray,
    target_pos: np.ndarray,
    target_rot: np.ndarray,
    gripper: float,
    gain: float = 10.0,
) -> np.ndarray:
    """7-d delta action moving the site toward (target_pos, target_rot) with a saturating P-law."""
    action = np.zeros(7)
    action[:3] = np.clip(gain * (np.asarray(target_pos) - eef_pos), -1.0, 1.0)
    rotvec = Rotation.from_matrix(np.asarray(target_rot) @ eef_rot.T).as_rotvec()
    action[3:6] = np.clip(rotvec / rotation_per_unit_action(), -1.0, 1.0)
    action[6] = gripper
    return action


def rotation_error(rot_a: np.ndarray, rot_b: np.ndarray) -> float:
    return float(np.linalg.norm(Rotation.from_matrix(rot_a @ rot_b.T).as_rotvec()))


class Noise:
    """Seeded, mild perturbation of the arm part of an action (never of the gripper command).

    Gaussian noise of `sigma` on the 6 arm dims, clipped back into [-1, 1]: small enough that the
    experts stay reliable, large enough that two demos from nearby states differ.
    """

    def __init__(self, rng: np.random.Generator, sigma: float):
        self.rng = rng
        self.sigma = float(sigma)

    def __call__(self, action: np.ndarray) -> np.ndarray:
        if self.sigma <= 0:
            return action
        out = action.copy()
        out[:6] = np.clip(out[:6] + self.rng.normal(0.0, self.sigma, 6), -1.0, 1.0)
        return out
