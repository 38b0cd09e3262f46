"""DINOv3 vision encoders for LeRobot diffusion policies.

Importing this package does nothing else: it is imported by every worker, server and command of ours,
most of which need neither torch nor LeRobot. Registering `--policy.type=diffusion_dinov3` and
`--env.type=robomimic|pusht_dp` with LeRobot is the job of the `lerobot_policy_dinov3` plugin module, which
LeRobot imports at the start of every script (and our own code imports where it needs the registration).
"""

__version__ = "0.1.0"
