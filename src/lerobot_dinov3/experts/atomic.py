"""Write an output file or directory under a temporary name beside its target; rename only on success.

Generating 200 demos takes minutes. If the run fails on demo 150 or is interrupted (Ctrl-C, or SIGTERM
from a scheduler), a half-written hdf5 / zarr under the target name would later convert as if it were
complete. Building beside the target (same filesystem, so the rename is atomic) means the target name
only ever holds a finished file; every failure path removes the temporary one.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import signal
import tempfile
from collections.abc import Iterator
from pathlib import Path

from lerobot_dinov3.cli import UserError


@contextlib.contextmanager
def _sigterm_as_interrupt() -> Iterator[None]:
    def handler(signum, frame):
        raise KeyboardInterrupt

    try:
        previous = signal.signal(signal.SIGTERM, handler)
    except ValueError:  # not the main thread
        yield
        return
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def _remove(path: Path) -> None:
    if path.is_dir() and not path.is_symlink():
        shutil.rmtree(path, ignore_errors=True)
    else:
        with contextlib.suppress(FileNotFoundError):
            path.unlink()


@contextlib.contextmanager
def atomic_output(target: str | Path, overwrite: bool = False) -> Iterator[Path]:
    """Yield a fresh temporary path beside `target` (nothing exists there yet); it becomes `target`."""
    target = Path(target).absolute()
    if target.exists() and not overwrite:
        raise UserError(f"{target}: already exists (pass --overwrite to replace it)")
    if not target.parent.is_dir():
        raise UserError(f"{target.parent}: output directory does not exist")
    work = Path(tempfile.mkdtemp(prefix=f".{target.name}.partial-", dir=target.parent))
    temp = work / target.name  # keep the suffix: zarr / h5py look at it
    try:
        with _sigterm_as_interrupt():
            yield temp
            if target.exists():
                _remove(target)
            os.replace(temp, target)
    finally:
        shutil.rmtree(work, ignore_errors=True)
