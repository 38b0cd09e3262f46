"""The one exception type for bad input from the user.

Library code raises it with a message that names the file, the key and what was expected; the
`lerobot-dinov3` entry point prints that message as one line (exit code 2), never as a traceback.
"""

from __future__ import annotations


class UserError(Exception):
    """Bad input from the user: printed as one line, never as a traceback."""
