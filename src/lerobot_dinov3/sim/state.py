"""A robosuite sim's flattened MuJoCo state (time, qpos, qvel: robomimic's `states`) and its eef pose."""

from __future__ import annotations

import numpy as np

from lerobot_dinov3.sim.controllers import align_controllers
from lerobot_dinov3.sim.render import ensure_render_setting


def flat_state(env) -> np.ndarray:
    return np.array(env.sim.get_state().flatten(), dtype=np.float64)


def _checked(env, state) -> np.ndarray:
    state = np.asarray(state, dtype=np.float64).reshape(-1)
    expected = env.sim.get_state().flatten().shape[0]
    if state.shape[0] != expected:
        raise ValueError(f"stored state has {state.shape[0]} values, the sim expects {expected}")
    return state


def set_flat_state(env, state) -> None:
    """Put the sim into a stored state (the model is unchanged) and recompute its kinematics."""
    env.sim.set_state_from_flattened(_checked(env, state))
    env.sim.forward()


def restore_state(env, state) -> None:
    """Start an episode from a stored state: robomimic's `reset_to` without a model XML (the XML never
    changes with `hard_reset=False`, so only mjData is replaced), with the controllers aligned to it."""
    state = _checked(env, state)
    env.sim.reset()
    set_flat_state(env, state)
    align_controllers(env)


def observe(env, render_setting: str, state=None) -> dict:
    """robosuite's observations (cameras rendered with `render_setting`) of the current sim state, or of
    `state` restored as an episode start: what the evaluation env returns on reset, and what the demo
    generator stores for each recorded state, so the two are the same images by construction."""
    if state is not None:
        restore_state(env, state)
    ensure_render_setting(env.sim, render_setting)
    return env._get_observations(force_update=True)


def eef_pose(env, recompute: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """World position and rotation matrix of the eef (grip) site: the frame OSC_POSE controls.

    As the sim last computed it (what the controller acted on) by default; `recompute` first runs the
    kinematics for the current qpos, which a step leaves one substep behind and a state set by hand may
    not have run at all.
    """
    if recompute:
        env.sim.forward()
    site = env.robots[0].eef_site_id["right"]
    pos = np.array(env.sim.data.site_xpos[site], dtype=np.float64)
    mat = np.array(env.sim.data.site_xmat[site], dtype=np.float64).reshape(3, 3)
    return pos, mat
