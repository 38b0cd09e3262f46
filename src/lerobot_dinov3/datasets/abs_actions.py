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

from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from lerobot_dinov3.sim.actions import abs10_to_robosuite
from lerobot_dinov3.sim.controllers import align_controllers, delta_action_goal
from lerobot_dinov3.sim.robosuite_env import make_replay_env
from lerobot_dinov3.sim.rotations import axis_angle_to_rotation_6d
from lerobot_dinov3.sim.state import eef_pose, flat_state, set_flat_state


class AbsoluteActionConverter:
    """Holds one delta-controller replay env and turns a demo's (states, delta actions) into 10-d actions."""

    def __init__(self, env_args: dict):
        self.env = make_replay_env(env_args, absolute=False)
        self.state_dim = flat_state(self.env).shape[0]

    def convert(self, states: np.ndarray, actions: np.ndarray) -> np.ndarray:
        out = np.empty((len(actions), 10), dtype=np.float64)
        for t, (state, action) in enumerate(zip(states, actions, strict=True)):
            pos, ori = delta_action_goal(self.env, state, action)
            out[t, :3] = pos
            out[t, 3:9] = axis_angle_to_rotation_6d(Rotation.from_matrix(ori).as_rotvec())
            out[t, 9] = action[6]
        return out

    def close(self) -> None:
        self.env.close()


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
        set_flat_state(abs_env, state)
        targets.append(eef_pose(abs_env, recompute=True))
    set_flat_state(abs_env, states[0])
    align_controllers(abs_env)
    for t in range(len(states) - 1):
        set_flat_state(abs_env, states[t])
        abs_env.step(abs10_to_robosuite(abs_actions[t]))
        pos, ori = eef_pose(abs_env, recompute=True)
        target_pos, target_ori = targets[t]
        pos_err.append(np.linalg.norm(pos - target_pos))
        rot_err.append(np.linalg.norm(Rotation.from_matrix(ori @ target_ori.T).as_rotvec()))
    if not pos_err:
        return ReplayError(0.0, 0.0, 0.0, 0.0, 0)
    return ReplayError(
        float(np.mean(pos_err)), float(np.max(pos_err)), float(np.mean(rot_err)), float(np.max(rot_err)), len(pos_err)
    )
