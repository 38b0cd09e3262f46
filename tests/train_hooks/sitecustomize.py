"""Test hooks inside `lerobot-train` processes, for the tests that interrupt training or that need it to hang.

Python imports this module at start-up when its directory is on PYTHONPATH (`conftest.train_hooks_env`); it
does nothing unless one of these is set:

- LEROBOT_DINOV3_TEST_HOLD: hold the run right after its first checkpoint. Those tests kill or preempt a grid
  as soon as its first checkpoint is complete and then check that it resumes from exactly that checkpoint. A
  tiny run writes its next checkpoint a few seconds later, so a test process that is descheduled for those
  seconds (2 cores, other tests beside it) would otherwise find training already past it. With the variable
  naming a file that does not exist yet, the first `update_last_checkpoint` of any process (of a checkpoint
  under LEROBOT_DINOV3_TEST_HOLD_UNDER, where that is set: one cell of a grid) writes that file (the
  checkpoint's path) and then sleeps until the test kills or preempts the run; every later one, including the
  resumed run's, passes. Tests act when the file appears, not when the checkpoint directory does: the
  checkpoint is then complete and the run held.
- LEROBOT_DINOV3_TEST_HANG_AT_EXIT_UNDER: a run whose `--output_dir` is under that directory never returns from
  `Accelerator.end_training` (every rank), as a DDP run whose process-group teardown hangs: all its work is
  done and logged, and it does not exit.
"""

from __future__ import annotations

import importlib.abc
import os
import sys
import time
from pathlib import Path


def _sleep_forever():
    while True:
        time.sleep(1)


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
        _sleep_forever()

    return update_and_hold


def _output_dir_is_under(under: str) -> bool:
    dirs = [arg.split("=", 1)[1] for arg in sys.argv if arg.startswith("--output_dir=")]
    return any(Path(d).resolve().is_relative_to(Path(under).resolve()) for d in dirs)


def _patch_train_utils(module):
    module.update_last_checkpoint = _holding(module.update_last_checkpoint)


def _patch_accelerator(module):
    if _output_dir_is_under(os.environ["LEROBOT_DINOV3_TEST_HANG_AT_EXIT_UNDER"]):
        module.Accelerator.end_training = lambda self: _sleep_forever()


class _PatchOnImport(importlib.abc.MetaPathFinder):
    """Patches a module when it is first imported, before `lerobot_train` imports names from it."""

    def __init__(self, patches):
        self.patches = patches

    def find_spec(self, name, path=None, target=None):
        if name not in self.patches:
            return None
        for finder in sys.meta_path:
            spec = None if finder is self else finder.find_spec(name, path, target)
            if spec is not None:
                break
        else:
            return None
        exec_module, patch = spec.loader.exec_module, self.patches[name]

        def exec_and_patch(module):
            exec_module(module)
            patch(module)

        spec.loader.exec_module = exec_and_patch
        return spec


_patches = {}
if os.environ.get("LEROBOT_DINOV3_TEST_HOLD"):
    _patches["lerobot.common.train_utils"] = _patch_train_utils
if os.environ.get("LEROBOT_DINOV3_TEST_HANG_AT_EXIT_UNDER"):
    _patches["accelerate.accelerator"] = _patch_accelerator
if _patches:
    sys.meta_path.insert(0, _PatchOnImport(_patches))
