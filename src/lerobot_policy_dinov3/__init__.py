"""The LeRobot plugin: LeRobot imports this module (found by its `lerobot_policy_` distribution name) at the
start of every script. Importing it registers our config classes with LeRobot's registries, and only
those: `--policy.type=diffusion_dinov3` and `--env.type=robomimic|pusht_dp`. Models, simulators and
converters are imported when used."""

from lerobot_dinov3.envs import configs as _env_configs  # noqa: F401  (registers the env types)
from lerobot_dinov3.policy.configuration_diffusion_dinov3 import DiffusionDinov3Config

__all__ = ["DiffusionDinov3Config"]
