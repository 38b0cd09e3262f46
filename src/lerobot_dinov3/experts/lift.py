"""Lift: hover over the cube, descend, close, lift.

The 4 cm cube fits the 8 cm Panda opening at any yaw, but aligning the fingers with a cube face (cube yaw
wrapped into a quarter turn) makes the grasp centred and the lift clean. Seeded variation: hover height,
grasp height and the P-gain (speed), plus mild action noise from the base class.
"""

from __future__ import annotations

import numpy as np

from lerobot_dinov3.experts.base import RobosuiteExpert
from lerobot_dinov3.experts.osc import GRIPPER_CLOSE, GRIPPER_OPEN, top_down, yaw_of_quat_xyzw

LIFT_Z = 1.0  # well above the 4 cm success threshold (table 0.8 m), below the arm's comfortable reach


class LiftExpert(RobosuiteExpert):
    phases = ("hover", "descend", "close", "lift")
    timeouts = {"hover": 80, "descend": 60, "close": 8}

    def __init__(self, env, rng, noise=0.05):
        super().__init__(env, rng, noise)
        self.hover_height = float(rng.uniform(0.06, 0.10))
        self.grasp_offset = float(rng.uniform(-0.008, 0.002))
        self.rot = None

    def plan(self, obs):
        cube = np.asarray(obs["cube_pos"])
        if self.rot is None:
            yaw = yaw_of_quat_xyzw(obs["cube_quat"])
            self.rot = top_down((yaw + np.pi / 4) % (np.pi / 2) - np.pi / 4)
        if self.phase == "hover":
            target = cube + [0.0, 0.0, self.hover_height]
            return target, self.rot, GRIPPER_OPEN, self.reached(target, self.rot, 0.01)
        if self.phase == "descend":
            target = cube + [0.0, 0.0, self.grasp_offset]
            return target, self.rot, GRIPPER_OPEN, self.reached(target, self.rot, 0.006)
        if self.phase == "close":
            return cube + [0.0, 0.0, self.grasp_offset], self.rot, GRIPPER_CLOSE, False
        pos, _ = self.eef()
        return np.array([pos[0], pos[1], LIFT_Z]), self.rot, GRIPPER_CLOSE, False
