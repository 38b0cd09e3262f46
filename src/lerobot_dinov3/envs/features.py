"""The observation and action layout shared by the envs, the dataset converters and the experts.

Defined once here so a dataset written by the converters and the observations produced by the envs can
never drift apart: same keys, same order, same shapes, same image orientation. Kept free of heavy imports
because LeRobot imports the plugin (and so this module) at the start of every script.
"""

from __future__ import annotations

# ---- robomimic (robosuite Lift / Can / Square) -------------------------------------------------------

ROBOMIMIC_FPS = 20
ROBOMIMIC_IMAGE_SIZE = 84
ROBOMIMIC_MAX_STEPS = 400

# robosuite camera name -> LeRobot feature key. Images are HWC uint8 in robomimic's orientation
# (robosuite's "opencv" image convention, i.e. the vertical flip robomimic applies to robosuite renders).
ROBOMIMIC_CAMERAS = {
    "agentview": "observation.images.agentview",
    "robot0_eye_in_hand": "observation.images.robot0_eye_in_hand",
}

# observation.state is the concatenation of these robomimic low-dim keys, in this order (3 + 4 + 2 = 9).
ROBOMIMIC_STATE_KEYS = ("robot0_eef_pos", "robot0_eef_quat", "robot0_gripper_qpos")
ROBOMIMIC_STATE_DIM = 9

# delta: robomimic ph's 7-d OSC_POSE delta [dpos(3), axis-angle(3), gripper]
# abs:   Diffusion Policy's 10-d absolute action [pos(3), rotation_6d(6), gripper]
ROBOMIMIC_ACTION_DIMS = {"delta": 7, "abs": 10}

# --env.task -> robosuite environment name
ROBOMIMIC_TASKS = {"lift": "Lift", "can": "PickPlaceCan", "square": "NutAssemblySquare"}

ROBOMIMIC_TASK_DESCRIPTIONS = {
    "lift": "lift the cube",
    "can": "pick up the can and place it in its bin",
    "square": "pick up the square nut and place it on the square peg",
}

# ---- Push-T (gym-pusht, Diffusion Policy protocol) --------------------------------------------------

PUSHT_FPS = 10
PUSHT_IMAGE_SIZE = 96
PUSHT_MAX_STEPS = 300
PUSHT_SUCCESS_COVERAGE = 0.95
PUSHT_IMAGE_KEY = "observation.image"
PUSHT_STATE_DIM = 2  # agent (x, y) in pixels
PUSHT_ACTION_DIM = 2  # absolute pusher target (x, y) in pixels, 0..512
PUSHT_TASK_DESCRIPTION = "push the T-shaped block onto the T-shaped target"

STATE_KEY = "observation.state"
ACTION_KEY = "action"


def robomimic_features(action_space: str = "delta") -> dict[str, dict]:
    """LeRobotDataset feature spec (HWC images) for a robomimic task."""
    if action_space not in ROBOMIMIC_ACTION_DIMS:
        raise ValueError(f"action_space must be one of {sorted(ROBOMIMIC_ACTION_DIMS)}, got {action_space!r}")
    size = ROBOMIMIC_IMAGE_SIZE
    features = {
        key: {"dtype": "video", "shape": (size, size, 3), "names": ["height", "width", "channels"]}
        for key in ROBOMIMIC_CAMERAS.values()
    }
    features[STATE_KEY] = {"dtype": "float32", "shape": (ROBOMIMIC_STATE_DIM,), "names": None}
    features[ACTION_KEY] = {"dtype": "float32", "shape": (ROBOMIMIC_ACTION_DIMS[action_space],), "names": None}
    return features


def pusht_features() -> dict[str, dict]:
    """LeRobotDataset feature spec (HWC images) for Push-T."""
    size = PUSHT_IMAGE_SIZE
    return {
        PUSHT_IMAGE_KEY: {"dtype": "video", "shape": (size, size, 3), "names": ["height", "width", "channels"]},
        STATE_KEY: {"dtype": "float32", "shape": (PUSHT_STATE_DIM,), "names": None},
        ACTION_KEY: {"dtype": "float32", "shape": (PUSHT_ACTION_DIM,), "names": None},
    }
