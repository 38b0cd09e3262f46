import lerobot_dinov3  # noqa: F401  (LeRobot imports this module by the distribution name)
