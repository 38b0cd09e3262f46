"""`lerobot-dinov3 report`: a grid's results read from its run directory (results.py), made into tables
(tables.py) and laid out as Markdown / CSV (render.py) and plots (plots.py)."""
