"""PickPlaceCan: grasp the can from above, carry it over its bin-2 quadrant, lower, release, rise.

The can's quadrant (x in [bin_x, bin_x + size_x/2], y in [bin_y, bin_y + size_y/2]) has its centre at the
edge of the Panda's reach; the drop point is therefore taken a few cm inside the quadrant's corner nearest
the robot, where the arm gets quickly and the can still lands well inside. The success check also wants
the gripper clear of the can, hence the final rise.
"""

from __future__ import annotations

import numpy as np

from lerobot_dinov3.experts.base import RobosuiteExpert
from lerobot_dinov3.experts.osc import GRIPPER_CLOSE, GRIPPER_OPEN, top_down

CARRY_Z = 1.02
RELEASE_Z = 0.95
RISE_Z = 1.10


class CanExpert(RobosuiteExpert):
    phases = ("hover", "descend", "close", "lift", "carry", "lower", "open", "rise")
    timeouts = {"hover": 80, "descend": 60, "close": 10, "lift": 40, "carry": 120, "lower": 40, "open": 6}

    def __init__(self, env, rng, noise=0.05):
        super().__init__(env, rng, noise)
        self.rot = top_down(0.0)
        self.hover_height = float(rng.uniform(0.10, 0.14))
        bin_x, bin_y = float(env.bin2_pos[0]), float(env.bin2_pos[1])
        # 5-8 cm inside the quadrant corner nearest the robot (quadrant is 19.5 x 24.5 cm).
        self.drop = np.array([bin_x + rng.uniform(0.05, 0.08), bin_y + rng.uniform(0.05, 0.08)])

    def plan(self, obs):
        can = np.asarray(obs["Can_pos"])
        pos, _ = self.eef()
        grip = can + [0.0, 0.0, 0.005]
        if self.phase == "hover":
            target = can + [0.0, 0.0, self.hover_height]
            return target, self.rot, GRIPPER_OPEN, self.reached(target, self.rot, 0.01)
        if self.phase == "descend":
            return grip, self.rot, GRIPPER_OPEN, self.reached(grip, self.rot, 0.006)
        if self.phase == "close":
            return grip, self.rot, GRIPPER_CLOSE, False
        if self.phase == "lift":
            target = np.array([pos[0], pos[1], CARRY_Z])
            return target, self.rot, GRIPPER_CLOSE, self.reached(target, self.rot, 0.03)
        if self.phase == "carry":
            target = np.array([*self.drop, CARRY_Z])
            return target, self.rot, GRIPPER_CLOSE, self.reached(target, self.rot, 0.02)
        if self.phase == "lower":
            target = np.array([*self.drop, RELEASE_Z])
            return target, self.rot, GRIPPER_CLOSE, self.reached(target, self.rot, 0.015)
        if self.phase == "open":
            return np.array([*self.drop, RELEASE_Z]), self.rot, GRIPPER_OPEN, False
        return np.array([*self.drop, RISE_Z]), self.rot, GRIPPER_OPEN, False
