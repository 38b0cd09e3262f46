"""Write an output (file or directory) under a temporary name beside its target; rename only on success.

Converting a robomimic image file (gigabytes) or generating hundreds of demos takes minutes. If the run fails half-way or is
interrupted (Ctrl-C, or SIGTERM from a scheduler), a half-written dataset or demo file under the target
name would later load as if it were complete. Building beside the target (same filesystem, so the final
rename is atomic) means the target name only ever holds a finished output, and every failure path -
exceptions, KeyboardInterrupt, SIGTERM - removes the rest, including parent directories it created.

A SIGKILL (or a lost machine) runs no cleanup, so the hidden `.NAME.partial-*` build directory stays
behind; it never carries the target's name, so nothing takes it for a finished output. The builder holds
an flock on a file in it, which the kernel drops when the builder dies, so the next build of the same
target tells such leftovers from a build still running elsewhere, and removes them.
"""

from __future__ import annotations

import contextlib
import fcntl
import os
import shutil
import signal
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path

from lerobot_dinov3.errors import UserError


def atomic_write_text(path: str | Path, text: str) -> None:
    """A small file (a status, a record, a page) written via a temp file beside it and a rename, so a reader or a
    killed run never sees it half-written."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".partial")
    tmp.write_text(text)
    os.replace(tmp, path)


def _first_missing_ancestor(path: Path) -> Path | None:
    """The outermost directory that `mkdir(parents=True)` would create for `path`, so failure can undo it."""
    missing = None
    for parent in [path, *path.parents]:
        if parent.exists():
            break
        missing = parent
    return missing


@contextlib.contextmanager
def sigterm_as_interrupt() -> Iterator[None]:
    """Inside, SIGTERM raises KeyboardInterrupt. `kill` (e.g. a job scheduler timing out) would otherwise end
    the process without unwinding, leaving temporary output or a running child behind; as an interrupt it
    runs the same cleanup as Ctrl-C."""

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


BUILD_LOCK = ".building"
# A build directory without its lock file is one whose builder died between creating it and locking it,
# or one being created this instant; only the first can be this old.
_UNLOCKED_STALE_AFTER_S = 3600


def clear_stale_builds(target: Path) -> list[Path]:
    """Remove the build directories of `target` whose builder is gone. Returns what was removed."""
    removed = []
    for work in target.parent.glob(f".{target.name}.partial-*"):
        try:
            fd = os.open(work / BUILD_LOCK, os.O_RDONLY)
        except FileNotFoundError:
            if work.is_dir() and time.time() - work.stat().st_mtime > _UNLOCKED_STALE_AFTER_S:
                shutil.rmtree(work, ignore_errors=True)
                removed.append(work)
            continue
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            continue  # being built right now
        else:
            shutil.rmtree(work, ignore_errors=True)
            removed.append(work)
        finally:
            os.close(fd)
    return removed


@contextlib.contextmanager
def atomic_output(target: str | Path, overwrite: bool = False) -> Iterator[Path]:
    """Yield a not-yet-existing path with the target's name (zarr / h5py look at the suffix) to build into;
    on success it becomes `target`. With `overwrite`, an existing target is replaced only once the new
    output is complete. Missing parent directories are created, and removed again on failure."""
    target = Path(target).absolute()
    if target.exists() and not overwrite:
        raise UserError(f"{target}: already exists (pass --overwrite to replace it)")
    created_parent = _first_missing_ancestor(target.parent)
    target.parent.mkdir(parents=True, exist_ok=True)
    clear_stale_builds(target)
    work = Path(tempfile.mkdtemp(prefix=f".{target.name}.partial-", dir=target.parent))
    lock = os.open(work / BUILD_LOCK, os.O_RDWR | os.O_CREAT, 0o644)
    fcntl.flock(lock, fcntl.LOCK_EX)
    try:
        with sigterm_as_interrupt():
            yield work / target.name
            if target.exists():
                # Move the old one aside first so the target name is never empty for long, then drop it.
                target.rename(work / ".replaced")
            (work / target.name).rename(target)
    except BaseException:
        if created_parent is not None:
            shutil.rmtree(created_parent, ignore_errors=True)
        raise
    finally:
        shutil.rmtree(work, ignore_errors=True)
        os.close(lock)
