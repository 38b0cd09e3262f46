"""The study: its grid and settings (settings.py) and the `lerobot-train --config_path` files generated from them
(write_configs.py -> configs/)."""
