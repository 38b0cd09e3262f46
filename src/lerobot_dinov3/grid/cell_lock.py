"""One runner per cell: an exclusive lock on `CELL/lock.json`, released by the kernel when its holder dies.

Two grid calls on the same RUNS_DIR (a user re-running a command, a requeued SLURM job starting while the
old one is still being torn down, a local run beside a cluster run) must never train the same cell at once:
both would write the same checkpoints. The lock is `flock` on a file in the cell directory, not the file's
existence, so a job that crashes, is OOM-killed or loses its node leaves nothing to clean up: the lock goes
with the process. The file's content says who holds it (host, pid, launcher, job id, since when), for
`grid --status`; it is only meaningful while the lock is held.

`flock` works across machines on NFSv4 and on Lustre/GPFS mounted with flock support (the usual setting
for cluster home and scratch filesystems).
"""

from __future__ import annotations

import fcntl
import json
import os
import socket
import time
from pathlib import Path

LOCK_FILE = "lock.json"


class CellBusy(RuntimeError):
    """The cell is being run by someone else; `holder` says who (may be {} if it has not written it yet)."""

    def __init__(self, cell_dir: Path, holder: dict):
        self.cell_dir, self.holder = cell_dir, holder
        who = describe_holder(holder) if holder else "another process"
        super().__init__(f"{cell_dir} is being run by {who}")


def describe_holder(holder: dict) -> str:
    job = f" job {holder['job_id']}" if holder.get("job_id") else ""
    since = time.strftime("%Y-%m-%d %H:%M", time.localtime(holder["since"])) if "since" in holder else "?"
    return (
        f"{holder.get('launcher', '?')}{job} (pid {holder.get('pid', '?')} on {holder.get('host', '?')}, since {since})"
    )


class CellLock:
    """`with CellLock(cell_dir, launcher="slurm", job_id="123"):` runs the body as the cell's only runner,
    or raises `CellBusy` at once (never waits: the other runner may take days)."""

    def __init__(self, cell_dir: Path, **owner):
        self.path = Path(cell_dir) / LOCK_FILE
        self.owner = owner
        self._fd: int | None = None

    def __enter__(self) -> CellLock:
        self.path.parent.mkdir(parents=True, exist_ok=True)
        fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(fd)
            raise CellBusy(self.path.parent, holder(self.path.parent) or {}) from None
        info = {"host": socket.gethostname(), "pid": os.getpid(), "since": time.time(), **self.owner}
        os.ftruncate(fd, 0)
        os.pwrite(fd, (json.dumps(info, sort_keys=True) + "\n").encode(), 0)
        self._fd = fd
        return self

    def __exit__(self, *exc) -> None:
        if self._fd is not None:
            os.ftruncate(self._fd, 0)  # an unlocked file says nothing about a runner
            fcntl.flock(self._fd, fcntl.LOCK_UN)
            os.close(self._fd)
            self._fd = None


def holder(cell_dir: Path) -> dict | None:
    """Who runs the cell now: the lock file's content if its lock is held, else None. Never blocks."""
    path = Path(cell_dir) / LOCK_FILE
    try:
        fd = os.open(path, os.O_RDONLY)
    except FileNotFoundError:
        return None
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_SH | fcntl.LOCK_NB)
        except BlockingIOError:
            text = os.pread(fd, 4096, 0).decode(errors="replace").strip()
            try:
                return json.loads(text) if text else {}
            except json.JSONDecodeError:
                return {}  # being written by its new holder
        fcntl.flock(fd, fcntl.LOCK_UN)
        return None
    finally:
        os.close(fd)
