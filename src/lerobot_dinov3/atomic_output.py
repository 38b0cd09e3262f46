"""Write an output (file or directory) under a temporary name beside its target; rename only on success.

Converting a 2.5 GB hdf5 or generating 200 demos takes minutes. If the run fails half-way or is
interrupted (Ctrl-C, or SIGTERM from a scheduler), a half-written dataset or demo file under the target
name would later load as if it were complete. Building beside the target (same filesystem, so the final
rename is atomic) means the target name only ever holds a finished output, and every failure path -
exceptions, KeyboardInterrupt, SIGTERM - removes the rest, including parent directories it created.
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
    # the temporary output behind; turning it into KeyboardInterrupt runs the same cleanup as Ctrl-C.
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
def atomic_output(target: str | Path, overwrite: bool = False) -> Iterator[Path]:
    """Yield a not-yet-existing path with the target's name (zarr / h5py look at the suffix) to build into;
    on success it becomes `target`. With `overwrite`, an existing target is replaced only once the new
    output is complete. Missing parent directories are created, and removed again on failure."""
    target = Path(target).absolute()
    if target.exists() and not overwrite:
        raise UserError(f"{target}: already exists (pass --overwrite to replace it)")
    created_parent = _first_missing_ancestor(target.parent)
    target.parent.mkdir(parents=True, exist_ok=True)
    work = Path(tempfile.mkdtemp(prefix=f".{target.name}.partial-", dir=target.parent))
    try:
        with _sigterm_as_interrupt():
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
