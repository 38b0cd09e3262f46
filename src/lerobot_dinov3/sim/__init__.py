"""The robosuite simulation layer: everything that touches a robosuite/MuJoCo sim, in one place.

The evaluation env (`envs/robomimic_env.py`), the abs-action converter (`datasets/abs_actions.py`), the
scripted experts and the benchmarks all build and drive their sims through these modules:
- `robosuite_env`: the one source of the env kwargs, the env factory, the env_args written into demo files
  and the replay env rebuilt from a file's env_args;
- `state`: flattened MuJoCo state get/set and the eef pose OSC_POSE controls;
- `controllers`: controller state a flattened state does not carry, and controller configs from files;
- `actions`: Diffusion Policy's 10-d absolute actions <-> robosuite's 7-d absolute commands;
- `health`: whether a step's physics can be trusted;
- `render`: the one render setting for demos and evaluation; `rotations`: rotation_6d.

It imports neither gymnasium nor LeRobot, and robosuite/mujoco only inside functions, so the light
modules that read its constants (LeRobot imports our env configs in every script) stay light.
"""
