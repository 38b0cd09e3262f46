"""Build a directory under a temporary name beside its target and move it into place only on success.

A conversion of a 2.5 GB file takes minutes; if it fails on demo 150 or the user presses Ctrl-C, a
half-written dataset under the target name would later load as if it were complete. Building beside the
target (same filesystem, so the final rename is atomic) means the target name only ever holds a
finished dataset, and every failure path - exceptions, KeyboardInterrupt, SIGTERM - removes the rest.
"""

from __future__ import annotations

import contextlib
import shutil
import signal
import tempfile
from collections.abc import Iterator
from pathlib import Path

from lerobot_dinov3.cli import UserError


def _first_missing_ancestor(path: Path) -> Path | None:
    """The outermost directory that `mkdir(parents=True)` would create for `path`, so failure can undo it."""
    missing = None
    for parent in [path, *path.parents]:
        if parent.exists():
            break
        missing = parent
    return missing


@contextlib.contextmanager
def _sigterm_as_interrupt() -> Iterator[None]:
    # `kill` (e.g. a job scheduler timing out) would otherwise end the process without unwinding, leaving
    # the temporary directory behind; turning it into KeyboardInterrupt runs the same cleanup as Ctrl-C.
    def handler(signum, frame):
        raise KeyboardInterrupt

    try:
        previous = signal.signal(signal.SIGTERM, handler)
    except ValueError:  # not the main thread: leave signal handling alone
        yield
        return
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


@contextlib.contextmanager
def atomic_output_dir(target: Path, overwrite: bool) -> Iterator[Path]:
    """Yield a not-yet-existing path to build into; on success it becomes `target`.

    With `overwrite`, an existing target is replaced only after the new one is complete.
    """
    target = Path(target).absolute()
    if target.exists() and not overwrite:
        raise UserError(f"{target}: output directory already exists (pass --overwrite to replace it)")
    created_parent = _first_missing_ancestor(target.parent)
    target.parent.mkdir(parents=True, exist_ok=True)
    work = Path(tempfile.mkdtemp(prefix=f".{target.name}.partial-", dir=target.parent))
    try:
        with _sigterm_as_interrupt():
            yield work / "dataset"
            if target.exists():
                # Move the old one aside first so the target name is never empty for long, then drop it.
                target.rename(work / "replaced")
            (work / "dataset").rename(target)
    except BaseException:
        if created_parent is not None:
            shutil.rmtree(created_parent, ignore_errors=True)
        raise
    finally:
        shutil.rmtree(work, ignore_errors=True)
