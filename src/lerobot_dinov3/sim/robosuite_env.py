"""The one robosuite env definition: the kwargs, the factory, and the env_args demo files carry.

Evaluation, demo generation and the benchmarks build their sims with `make_robosuite_env`; the demo
writer records `robomimic_env_args` (built from the same kwargs) so a reader rebuilds the same sim; the
abs-action converter rebuilds whatever sim a robomimic file describes with `make_replay_env`.
"""

from __future__ import annotations

import copy
import inspect
import logging

from lerobot_dinov3.features import (
    ROBOMIMIC_ACTION_DIMS,
    ROBOMIMIC_CAMERAS,
    ROBOMIMIC_FPS,
    ROBOMIMIC_IMAGE_SIZE,
    ROBOMIMIC_TASKS,
)
from lerobot_dinov3.sim.controllers import composite_controller_config, set_arm_input
from lerobot_dinov3.sim.render import apply_render_setting, choose_egl_device

ROBOT = "Panda"

# env kwargs that only concern rendering or observations: a replay env needs neither.
_REPLAY_OVERRIDES = {
    "has_renderer": False,
    "has_offscreen_renderer": False,
    "use_camera_obs": False,
    "ignore_done": True,
    "hard_reset": False,
}


def check_task(task: str, action_mode: str = "delta") -> None:
    if task not in ROBOMIMIC_TASKS:
        raise ValueError(f"unknown robomimic task {task!r}; valid tasks: {', '.join(ROBOMIMIC_TASKS)}")
    if action_mode not in ROBOMIMIC_ACTION_DIMS:
        raise ValueError(f"unknown action_mode {action_mode!r}; valid: {', '.join(ROBOMIMIC_ACTION_DIMS)}")


def controller_config(action_mode: str = "delta") -> dict:
    """Panda OSC_POSE with robomimic's gains (robosuite's default_panda.json); "abs" takes world-frame goal
    poses (controllers.set_arm_input)."""
    from robosuite import load_composite_controller_config

    config = load_composite_controller_config(controller="BASIC", robot=ROBOT)
    if action_mode == "abs":
        set_arm_input(config["body_parts"]["right"], absolute=True)
    return config


def env_kwargs(
    task: str, action_mode: str = "delta", camera_size: int = ROBOMIMIC_IMAGE_SIZE, use_cameras: bool = True
) -> dict:
    """`robosuite.make` kwargs for a robomimic task as evaluation and demo generation need it.

    20 Hz, sparse reward, episode ends left to the caller (success / episode length), `hard_reset=False`
    (a hard reset recompiles the XML and rebuilds the GL context on every reset, which is slow, and would
    drop the render setting).
    """
    check_task(task, action_mode)
    return {
        "env_name": ROBOMIMIC_TASKS[task],
        "robots": [ROBOT],
        "controller_configs": controller_config(action_mode),
        "has_renderer": False,
        "has_offscreen_renderer": use_cameras,
        "use_camera_obs": use_cameras,
        "use_object_obs": True,
        "camera_names": list(ROBOMIMIC_CAMERAS),
        "camera_heights": camera_size,
        "camera_widths": camera_size,
        "camera_depths": False,
        "reward_shaping": False,
        "control_freq": ROBOMIMIC_FPS,
        "horizon": 10**9,
        "ignore_done": True,
        "hard_reset": False,
    }


def make_robosuite_env(
    task: str,
    action_mode: str = "delta",
    render: str = "fast",
    camera_size: int = ROBOMIMIC_IMAGE_SIZE,
    use_cameras: bool = True,
):
    """The raw robosuite env, images in the "opencv" convention (= robomimic's vertical flip)."""
    kwargs = env_kwargs(task, action_mode, camera_size, use_cameras)
    import robosuite
    import robosuite.macros as macros

    # robosuite logs a warning per missing body part (left arm, torso, ...) at every make and reset.
    logging.getLogger("robosuite_logs").setLevel(logging.ERROR)
    # Read when the camera observables are built, so it must be set before make.
    macros.IMAGE_CONVENTION = "opencv"
    if use_cameras:
        choose_egl_device()
    env = robosuite.make(**kwargs)
    if use_cameras:
        apply_render_setting(env.sim, render)
    return env


def robomimic_env_args(task: str, camera_size: int, render_setting: str, seed: int) -> dict:
    """robomimic's `env_args` for the env `make_robosuite_env(task)` builds (delta actions, cameras on)."""
    kwargs = env_kwargs(task, "delta", camera_size, use_cameras=True)
    return {
        "env_name": kwargs.pop("env_name"),
        "env_type": 1,  # robomimic EnvType.ROBOSUITE_TYPE
        "type": 1,
        "env_kwargs": kwargs,
        # Not env kwargs (robosuite would reject them): how the images were made and by what.
        "lerobot_dinov3": {
            "generator": "lerobot-dinov3 generate robomimic (scripted expert)",
            "render_setting": render_setting,
            "image_convention": "opencv",
            "seed": int(seed),
        },
    }


def make_replay_env(env_args: dict, absolute: bool):
    """A camera-less robosuite env built from a robomimic file's env_args, with delta or absolute input."""
    import robosuite
    from robosuite.environments.base import REGISTERED_ENVS

    env_name = env_args["env_name"]
    file_kwargs = dict(env_args.get("env_kwargs", {}))
    accepted = set(inspect.signature(REGISTERED_ENVS[env_name].__init__).parameters)
    # Files from older robosuite carry kwargs 1.5.1 no longer knows (and camera settings we do not need).
    kwargs = {k: v for k, v in file_kwargs.items() if k in accepted}
    kwargs.update(_REPLAY_OVERRIDES)
    kwargs.pop("camera_names", None)
    kwargs["controller_configs"] = composite_controller_config(copy.deepcopy(file_kwargs), absolute)
    kwargs.setdefault("robots", ROBOT)
    env = robosuite.make(env_name, **kwargs)
    env.reset()
    return env
