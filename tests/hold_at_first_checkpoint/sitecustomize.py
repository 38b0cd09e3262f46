"""Holds a `lerobot-train` run right after its first checkpoint, for the tests that interrupt training there.

Those tests kill or preempt a grid as soon as its first checkpoint is complete and then check that it resumes
from exactly that checkpoint. A tiny run writes its next checkpoint a few seconds later, so a test process
that is descheduled for those seconds (2 cores, other tests beside it) would otherwise find training already
past it. Python imports this module at start-up when its directory is on PYTHONPATH
(`conftest.hold_at_first_checkpoint_env`). With LEROBOT_DINOV3_TEST_HOLD naming a file that does not exist
yet, the first `update_last_checkpoint` of any process (of a checkpoint under LEROBOT_DINOV3_TEST_HOLD_UNDER,
where that is set: one cell of a grid) writes that file (the checkpoint's path) and then sleeps until the
test kills or preempts the run; every later one, including the resumed run's, passes. Tests act when the
file appears, not when the checkpoint directory does: the checkpoint is then complete and the run held.
"""

from __future__ import annotations

import importlib.abc
import os
import sys
import time
from pathlib import Path

_TARGET = "lerobot.common.train_utils"


def _holding(update_last_checkpoint):
    def update_and_hold(checkpoint_dir, *args, **kwargs):
        result = update_last_checkpoint(checkpoint_dir, *args, **kwargs)
        under = os.environ.get("LEROBOT_DINOV3_TEST_HOLD_UNDER")
        if under and not Path(checkpoint_dir).resolve().is_relative_to(Path(under).resolve()):
            return result
        # The marker appears whole or not at all (written aside, then linked: linking fails if it exists), so
        # a test that acts the moment it appears never reads it half-written, and the run is held by then.
        marker = Path(os.environ["LEROBOT_DINOV3_TEST_HOLD"])
        aside = marker.with_name(f"{marker.name}.{os.getpid()}")
        aside.write_text(str(checkpoint_dir))
        try:
            os.link(aside, marker)
        except FileExistsError:
            return result
        finally:
            aside.unlink()
        while True:
            time.sleep(1)

    return update_and_hold


class _PatchOnImport(importlib.abc.MetaPathFinder):
    """Wraps the function when LeRobot's module is first imported, before `lerobot_train` imports it by name."""

    def find_spec(self, name, path=None, target=None):
        if name != _TARGET:
            return None
        for finder in sys.meta_path:
            spec = None if finder is self else finder.find_spec(name, path, target)
            if spec is not None:
                break
        else:
            return None
        exec_module = spec.loader.exec_module

        def exec_and_patch(module):
            exec_module(module)
            module.update_last_checkpoint = _holding(module.update_last_checkpoint)

        spec.loader.exec_module = exec_and_patch
        return spec


if os.environ.get("LEROBOT_DINOV3_TEST_HOLD"):
    sys.meta_path.insert(0, _PatchOnImport())
