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

ROBOMIMIC_STATE_NAMES = (
    "eef_pos_x",
    "eef_pos_y",
    "eef_pos_z",
    "eef_quat_x",
    "eef_quat_y",
    "eef_quat_z",
    "eef_quat_w",
    "gripper_qpos_left",
    "gripper_qpos_right",
)

# delta: robomimic ph's 7-d OSC_POSE delta [dpos(3), axis-angle(3), gripper]
# abs:   Diffusion Policy's 10-d absolute action [pos(3), rotation_6d(6), gripper]
ROBOMIMIC_ACTION_NAMES = {
    "delta": (
        "delta_pos_x",
        "delta_pos_y",
        "delta_pos_z",
        "delta_rot_x",
        "delta_rot_y",
        "delta_rot_z",
        "gripper_command",
    ),
    "abs": ("pos_x", "pos_y", "pos_z", *(f"rot6d_{i}" for i in range(6)), "gripper_command"),
}
ROBOMIMIC_ACTION_DIMS = {space: len(names) for space, names in ROBOMIMIC_ACTION_NAMES.items()}

# Dimensions Diffusion Policy leaves unnormalized on robomimic data (`get_normalizer` with
# `robomimic_abs_action_only_normalizer_from_stat`, identity for `*quat` obs): the eef quaternion, the
# absolute action's rotation_6d and gripper command, and every dimension of a delta action (already in
# [-1, 1]). Positions and the gripper qpos are min-max scaled.
DP_IDENTITY_NORMALIZED_NAMES = frozenset(
    {*ROBOMIMIC_STATE_NAMES[3:7], *ROBOMIMIC_ACTION_NAMES["abs"][3:], *ROBOMIMIC_ACTION_NAMES["delta"]}
)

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

# Widths of the initial states in meta/init_states.npz: robosuite's flattened MuJoCo state (time, qpos,
# qvel) per robomimic task; Push-T's [agent_x, agent_y, block_x, block_y, block_angle].
ROBOMIMIC_INIT_STATE_SIZES = {"lift": 32, "can": 71, "square": 45}
PUSHT_INIT_STATE_SIZE = 5


def robomimic_features(action_mode: str = "delta") -> dict[str, dict]:
    """LeRobotDataset feature spec (HWC images) for a robomimic task."""
    if action_mode not in ROBOMIMIC_ACTION_DIMS:
        raise ValueError(f"action_mode must be one of {sorted(ROBOMIMIC_ACTION_DIMS)}, got {action_mode!r}")
    size = ROBOMIMIC_IMAGE_SIZE
    features = {
        key: {"dtype": "video", "shape": (size, size, 3), "names": ["height", "width", "channels"]}
        for key in ROBOMIMIC_CAMERAS.values()
    }
    features[STATE_KEY] = {"dtype": "float32", "shape": (ROBOMIMIC_STATE_DIM,), "names": list(ROBOMIMIC_STATE_NAMES)}
    names = list(ROBOMIMIC_ACTION_NAMES[action_mode])
    features[ACTION_KEY] = {"dtype": "float32", "shape": (len(names),), "names": names}
    return features


def pusht_features() -> dict[str, dict]:
    """LeRobotDataset feature spec (HWC images) for Push-T."""
    size = PUSHT_IMAGE_SIZE
    return {
        PUSHT_IMAGE_KEY: {"dtype": "video", "shape": (size, size, 3), "names": ["height", "width", "channels"]},
        STATE_KEY: {"dtype": "float32", "shape": (PUSHT_STATE_DIM,), "names": None},
        ACTION_KEY: {"dtype": "float32", "shape": (PUSHT_ACTION_DIM,), "names": None},
    }
