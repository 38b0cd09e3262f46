"""DINOv3 diffusion policy plugin for LeRobot."""
