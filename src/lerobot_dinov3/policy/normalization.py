"""Diffusion Policy's per-dimension normalization, expressed through LeRobot's MIN_MAX normalizer.

LeRobot picks one normalization mode per feature, so on `observation.state` and `action` it min-max scales
every dimension. Diffusion Policy does that only for positions and the gripper qpos and leaves rotations
(the eef quaternion, the action's rotation_6d) and the gripper command as they are. Min-max on such a
near-constant dimension stretches it: a test-time pose slightly outside the demos' narrow range lands far
outside [-1, 1]. MIN_MAX with min = -1 and max = 1 is the identity, so those dimensions get exactly that in
the stats the normalizer is built from; the stats are saved with the policy's processors, so lerobot-eval
and `from_pretrained` apply the same normalization without knowing about it.

Which dimensions: the dataset's feature names (written by our converters, see features.py), read when
LeRobot's `make_policy` hands the dataset's features to the config.
"""

from __future__ import annotations

import copy
import logging

import numpy as np

from lerobot_dinov3.features import ACTION_KEY, DP_IDENTITY_NORMALIZED_NAMES, STATE_KEY

logger = logging.getLogger("lerobot_dinov3")


def identity_dims_from_names(features: dict[str, dict]) -> dict[str, list[int]]:
    """Per feature (`observation.state`, `action`), the indices whose names Diffusion Policy leaves unscaled."""
    dims = {}
    for key in (STATE_KEY, ACTION_KEY):
        names = (features.get(key) or {}).get("names")
        if isinstance(names, dict):  # LeRobot also allows {"axes": [...]}
            names = next(iter(names.values()), None)
        if not names:
            logger.warning(
                "The dataset's %r has no per-dimension names, so Diffusion Policy's normalization cannot tell "
                "rotations from positions there and min-max scales all of it. Re-convert the dataset with "
                "`lerobot-dinov3 convert` to record the names.",
                key,
            )
            continue
        found = [i for i, name in enumerate(names) if name in DP_IDENTITY_NORMALIZED_NAMES]
        if found:
            dims[key] = found
    return dims


def diffusion_policy_stats(stats: dict[str, dict], identity_dims: dict[str, list[int]]) -> dict[str, dict]:
    """A copy of `stats` whose min/max are -1/1 on `identity_dims`, so MIN_MAX leaves those dims unchanged."""
    stats = copy.deepcopy(stats)
    for key, dims in identity_dims.items():
        if key not in stats:
            continue
        for stat, value in (("min", -1.0), ("max", 1.0)):
            array = stats[key][stat]
            array = array.clone() if hasattr(array, "clone") else np.array(array)  # torch tensor or array-like
            array[dims] = value
            stats[key][stat] = array
    return stats
