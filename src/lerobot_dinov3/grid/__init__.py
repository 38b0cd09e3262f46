"""`lerobot-dinov3 grid`: the study's cells planned (plan.py), run with LeRobot's console scripts (runner.py),
locally or as submitit jobs (jobs.py), each cell on disk as cells.py lays it out."""
