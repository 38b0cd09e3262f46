"""Publishing policies: `lerobot-dinov3 push` (push_cli.py) to the Hub or to a Hub-compatible registry, and
that registry for labs without the Hub (server.py, `python -m lerobot_dinov3.hub.server`)."""
