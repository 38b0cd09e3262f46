"""The phase machine every robosuite expert is built from.

An expert is a short list of phases (hover, descend, close, lift, ...). Each phase names a target pose
and gripper command, a tolerance that ends it and a timeout that ends it anyway: a scripted expert that
waits forever for a tolerance it cannot reach only wastes simulation time, whereas moving on lets the
episode either succeed late or fail and be discarded.

Privileged state: the experts read object poses straight from robosuite's observation dict and the
simulator (peg/bin positions). They only use it to *act*; the stored demos carry only robomimic's keys.
"""

from __future__ import annotations

import numpy as np

from lerobot_dinov3.experts.osc import Noise, delta_action, rotation_error
from lerobot_dinov3.sim.state import eef_pose


class RobosuiteExpert:
    """Subclasses implement `plan(obs) -> (target_pos, target_rot, gripper, done)` for `self.phase`."""

    phases: tuple[str, ...] = ()
    timeouts: dict[str, int] = {}

    def __init__(self, env, rng: np.random.Generator, noise: float = 0.05):
        self.env = env
        self.rng = rng
        self.noise = Noise(rng, noise)
        # Speed variation: the P-gain sets how fast the arm closes in on each target.
        self.gain = float(rng.uniform(8.0, 12.0))
        self.phase = self.phases[0]
        self.phase_steps = 0

    # -- helpers for subclasses --------------------------------------------------------------------

    def eef(self) -> tuple[np.ndarray, np.ndarray]:
        return eef_pose(self.env)

    def reached(self, target_pos, target_rot, pos_tol: float, rot_tol: float = 0.1, axes=slice(0, 3)) -> bool:
        pos, rot = self.eef()
        return bool(
            np.linalg.norm((np.asarray(target_pos) - pos)[axes]) < pos_tol and rotation_error(target_rot, rot) < rot_tol
        )

    # -- the loop ------------------------------------------------------------------------------------

    def plan(self, obs: dict) -> tuple[np.ndarray, np.ndarray, float, bool]:
        raise NotImplementedError

    def act(self, obs: dict) -> np.ndarray:
        target_pos, target_rot, gripper, done = self.plan(obs)
        self.phase_steps += 1
        timeout = self.timeouts.get(self.phase)
        if done or (timeout is not None and self.phase_steps >= timeout):
            self.advance()
        pos, rot = self.eef()
        return self.noise(delta_action(pos, rot, target_pos, target_rot, gripper, self.gain))

    def advance(self) -> None:
        index = self.phases.index(self.phase)
        if index + 1 < len(self.phases):
            self.phase = self.phases[index + 1]
            self.phase_steps = 0
            self.on_enter(self.phase)

    def on_enter(self, phase: str) -> None:
        """Hook: latch quantities (e.g. the grasp orientation) when a phase starts."""
