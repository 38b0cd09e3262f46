"""NutAssemblySquare: grasp the nut by its handle, turn it so the arm can reach, drop it over peg 1.

Why each step looks the way it does:
- Grasp: the fingers (site x) close across the handle, so the gripper yaw is the nut yaw wrapped into a
  half turn. The grasp point is 6.2 cm out along the nut's x-axis (the handle site is at 5.4 cm; grasping
  that close to the ring lets a finger clip it).
- Carry: the nut hangs 6.2 cm from the fingers along the handle. If the handle pointed +x the eef would
  have to reach ~0.28 m in x at carry height, where the elbow hits its joint limit and the nut stalls short
  of the peg; so the wrist turns the handle to -x or +/-y (whichever is the smaller turn).
- Place: the *nut centre* (not the eef) is servoed over the peg; the square hole leaves ~7 mm of
  clearance and forgives yaw, so xy precision is what matters. Then lower, open and rise (the success
  check wants the gripper away from the nut).
"""

from __future__ import annotations

import numpy as np

from lerobot_dinov3.experts.base import RobosuiteExpert
from lerobot_dinov3.experts.osc import (
    GRIPPER_CLOSE,
    GRIPPER_OPEN,
    top_down,
    wrap_half_turn,
    yaw_matrix,
    yaw_of_quat_xyzw,
)

GRASP_RADIUS = 0.062  # from the nut centre along its x-axis (handle direction)
CARRY_Z = 1.0
PLACE_Z = 0.868  # eef height at release: the nut is then just above the table, around the peg
RISE_Z = 1.0
MAX_WRIST_YAW = 2.6  # rad; Panda joint 7 allows about +/-2.9
# Handle headings that keep the eef within comfortable reach while the nut is over peg 1.
CARRY_HEADINGS = (np.pi, np.pi / 2, -np.pi / 2)


def _wrap(angle: float) -> float:
    return (angle + np.pi) % (2 * np.pi) - np.pi


class SquareExpert(RobosuiteExpert):
    phases = ("hover", "descend", "close", "lift", "turn", "carry", "lower", "open", "rise")
    timeouts = {"hover": 80, "descend": 60, "close": 10, "lift": 40, "turn": 60, "carry": 150, "lower": 50, "open": 6}

    def __init__(self, env, rng, noise=0.05):
        super().__init__(env, rng, noise)
        self.peg = np.array(env.sim.data.body_xpos[env.peg1_body_id], dtype=np.float64)
        self.hover_height = float(rng.uniform(0.08, 0.12))
        self.grasp_rot = None
        self.carry_rot = None

    def _nut(self, obs):
        nut = np.asarray(obs["SquareNut_pos"], dtype=np.float64)
        heading = yaw_of_quat_xyzw(obs["SquareNut_quat"])
        return nut, heading

    def on_enter(self, phase):
        if phase == "turn":
            # Rotate the wrist (and the nut with it) so the handle points to a reachable heading.
            _, rot = self.eef()
            heading = yaw_of_quat_xyzw(self._obs["SquareNut_quat"])
            wrist = float(np.arctan2(rot[1, 1], rot[0, 1]))  # gripper yaw: heading of site y (world x at yaw 0)
            best = None
            for target in CARRY_HEADINGS:
                turn = _wrap(target - heading)
                cost = abs(turn) + (10.0 if abs(_wrap(wrist + turn)) > MAX_WRIST_YAW else 0.0)
                if best is None or cost < best[0]:
                    best = (cost, turn)
            self.carry_rot = yaw_matrix(best[1]) @ rot

    def plan(self, obs):
        self._obs = obs
        nut, heading = self._nut(obs)
        pos, rot = self.eef()
        if self.grasp_rot is None:
            self.grasp_rot = top_down(wrap_half_turn(heading))
        handle = np.array([np.cos(heading), np.sin(heading), 0.0])
        grasp = nut + GRASP_RADIUS * handle
        if self.phase == "hover":
            target = grasp + [0.0, 0.0, self.hover_height]
            return target, self.grasp_rot, GRIPPER_OPEN, self.reached(target, self.grasp_rot, 0.01, 0.05)
        if self.phase == "descend":
            return grasp, self.grasp_rot, GRIPPER_OPEN, self.reached(grasp, self.grasp_rot, 0.005, 0.05)
        if self.phase == "close":
            return grasp, self.grasp_rot, GRIPPER_CLOSE, False
        if self.phase == "lift":
            target = np.array([pos[0], pos[1], CARRY_Z])
            return target, self.grasp_rot, GRIPPER_CLOSE, self.reached(target, self.grasp_rot, 0.03, 0.1)
        if self.phase == "turn":
            target = np.array([pos[0], pos[1], CARRY_Z])
            return target, self.carry_rot, GRIPPER_CLOSE, self.reached(target, self.carry_rot, 0.05, 0.05)
        # Servo the nut centre over the peg: offset the eef target by where the nut hangs from it.
        offset = pos - nut
        xy_target = self.peg[:2] + offset[:2]
        if self.phase == "carry":
            target = np.array([*xy_target, CARRY_Z])
            done = np.linalg.norm(nut[:2] - self.peg[:2]) < 0.004
            return target, self.carry_rot, GRIPPER_CLOSE, done
        if self.phase == "lower":
            target = np.array([*xy_target, PLACE_Z])
            done = abs(pos[2] - PLACE_Z) < 0.006 and np.linalg.norm(nut[:2] - self.peg[:2]) < 0.006
            return target, self.carry_rot, GRIPPER_CLOSE, done
        if self.phase == "open":
            return np.array([pos[0], pos[1], PLACE_Z]), self.carry_rot, GRIPPER_OPEN, False
        return np.array([pos[0], pos[1], RISE_Z]), self.carry_rot, GRIPPER_OPEN, False
