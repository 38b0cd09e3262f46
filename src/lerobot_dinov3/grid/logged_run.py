"""Run one console script (lerobot-train / lerobot-eval) with its whole output saved to a log file.

The output goes through this process line by line rather than straight to the file, for two reasons:
- any Hugging Face token found in the environment is replaced by `***` before a line is written, so a
  library that echoes its token (or a URL with one) cannot leak it into a cell's logs;
- the caller sees each line (the grid shows lerobot-train's step in its progress bar).

The child stays in our process group, so Ctrl-C or a signal to the group reaches it too; if only this
process is interrupted, the child and every process it started are terminated before the exception
propagates.

A command can also be ended once it has done its work (`finished`): a DDP run can write its last
checkpoint and then never return from its process-group teardown (`destroy_process_group` hangs are
reported in pytorch/pytorch#75097), and a cluster job would then hold its nodes until its time limit.
The lines are read on a thread, so a process that keeps the output pipe open after the command has
exited (a leftover grandchild) cannot block the caller either.
"""

from __future__ import annotations

import contextlib
import os
import shlex
import subprocess
import threading
import time
from collections.abc import Callable
from pathlib import Path

TOKEN_VARIABLES = ("HF_TOKEN", "HUGGING_FACE_HUB_TOKEN", "HUGGINGFACE_HUB_TOKEN", "HF_API_TOKEN")
REDACTED = "***"
POLL_S = 1.0
# How long the output is still read after the command exits: ample for the last buffered lines.
DRAIN_S = 10.0


def secrets_in_env(env: dict[str, str]) -> list[str]:
    # Short values are not secrets worth redacting and would mangle ordinary text.
    return sorted({env[k] for k in TOKEN_VARIABLES if len(env.get(k) or "") >= 8}, key=len, reverse=True)


def redact(text: str, secrets: list[str]) -> str:
    for secret in secrets:
        text = text.replace(secret, REDACTED)
    return text


def run_logged(
    cmd: list[str],
    log_path: Path,
    env: dict[str, str] | None = None,
    on_line: Callable[[str], None] | None = None,
    cwd: Path | None = None,
    finished: Callable[[], bool] | None = None,
    exit_grace_s: float = 120.0,
) -> int:
    """Run `cmd`, appending a header and its stdout+stderr to `log_path`; return its exit code.

    `finished`, polled while the command runs, says whether it has done all its work; a command still
    running `exit_grace_s` seconds after it first says so is ended (with every process it started), the
    log says so, and the exit code is 0: the work is there."""
    env = dict(os.environ if env is None else env)
    secrets = secrets_in_env(env)
    log_path.parent.mkdir(parents=True, exist_ok=True)
    with log_path.open("a", encoding="utf-8") as log:
        write_lock = threading.Lock()
        callback_errors: list[Exception] = []

        def write(text: str) -> None:
            with write_lock:
                if not log.closed:  # a reader left behind (below) may still get a line after we are done
                    log.write(text)
                    log.flush()

        write(f"\n===== {time.strftime('%Y-%m-%d %H:%M:%S')} $ {redact(shlex.join(cmd), secrets)}\n")
        proc = subprocess.Popen(
            cmd,
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            env=env,
            cwd=cwd,
            text=True,
            errors="replace",
            bufsize=1,
        )

        def copy_lines() -> None:
            # Never stops reading before the output ends: a child blocked on a full pipe would never exit.
            assert proc.stdout is not None
            for line in proc.stdout:
                line = redact(line, secrets)
                write(line)
                if on_line is not None and not callback_errors:
                    try:
                        on_line(line)
                    except Exception as err:
                        callback_errors.append(err)

        reader = threading.Thread(target=copy_lines, name="run_logged output", daemon=True)
        reader.start()
        try:
            code = _wait(proc, finished, exit_grace_s, write)
        except BaseException:
            end_process_tree(proc, timeout_s=30.0)
            write("===== interrupted; the command was terminated\n")
            raise
        reader.join(timeout=DRAIN_S)
        if reader.is_alive():
            write("===== the command exited but a process it started still holds its output open; not read further\n")
        write(f"===== exit code {code}\n")
    if callback_errors:
        raise callback_errors[0]
    return code


def _wait(proc: subprocess.Popen, finished, exit_grace_s: float, write) -> int:
    if finished is None:
        return proc.wait()
    finished_at = None
    while True:
        try:
            return proc.wait(timeout=POLL_S)
        except subprocess.TimeoutExpired:
            pass
        if finished_at is None:
            if finished():
                finished_at = time.monotonic()
        elif time.monotonic() - finished_at >= exit_grace_s:
            write(
                f"===== the command had done its work but was still running {exit_grace_s:g} s later: "
                "ended it and every process it started\n"
            )
            end_process_tree(proc, timeout_s=10.0)
            return 0


def end_process_tree(proc: subprocess.Popen, timeout_s: float) -> None:
    """SIGTERM to `proc` and all its descendants, SIGKILL to whatever is left after `timeout_s`. One by one:
    they share our process group (see above), and a launcher killed outright leaves its workers running."""
    import psutil

    try:
        tree = [psutil.Process(proc.pid), *psutil.Process(proc.pid).children(recursive=True)]
    except psutil.NoSuchProcess:
        tree = []
    for member in tree:
        with contextlib.suppress(psutil.NoSuchProcess):
            member.terminate()
    _, alive = psutil.wait_procs(tree, timeout=timeout_s)
    for member in alive:
        with contextlib.suppress(psutil.NoSuchProcess):
            member.kill()
    proc.wait()


def log_tail(log_path: Path, lines: int = 40) -> str:
    if not log_path.is_file():
        return ""
    return "\n".join(log_path.read_text(encoding="utf-8", errors="replace").splitlines()[-lines:])
