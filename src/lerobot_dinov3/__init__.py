"""DINOv3 vision encoders for LeRobot diffusion policies.

LeRobot imports this package (through the `lerobot_policy_dinov3` shim) at the start of every script, so
it only registers config classes; models, simulators and converters are imported when used.
"""

from lerobot_dinov3.policy.configuration_diffusion_dinov3 import DiffusionDinov3Config
from lerobot_dinov3.envs import configs as _env_configs  # noqa: F401  (registers --env.type=robomimic|pusht_dp)

__all__ = ["DiffusionDinov3Config"]
__version__ = "0.1.0"
