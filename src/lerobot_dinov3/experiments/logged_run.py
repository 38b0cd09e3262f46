"""Run one console script (lerobot-train / lerobot-eval) with its whole output saved to a log file.

The output goes through this process line by line rather than straight to the file, for two reasons:
- any Hugging Face token found in the environment is replaced by `***` before a line is written, so a
  library that echoes its token (or a URL with one) cannot leak it into a cell's logs;
- the caller sees each line (the grid shows lerobot-train's step in its progress bar).

The child stays in our process group, so Ctrl-C or a signal to the group reaches it too; if only this
process is interrupted, the child is terminated before the exception propagates.
"""

from __future__ import annotations

import os
import shlex
import subprocess
import time
from collections.abc import Callable
from pathlib import Path

TOKEN_VARIABLES = ("HF_TOKEN", "HUGGING_FACE_HUB_TOKEN", "HUGGINGFACE_HUB_TOKEN", "HF_API_TOKEN")
REDACTED = "***"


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
) -> int:
    """Run `cmd`, appending a header and its stdout+stderr to `log_path`; return its exit code."""
    env = dict(os.environ if env is None else env)
    secrets = secrets_in_env(env)
    log_path.parent.mkdir(parents=True, exist_ok=True)
    with log_path.open("a", encoding="utf-8") as log:
        log.write(f"\n===== {time.strftime('%Y-%m-%d %H:%M:%S')} $ {redact(shlex.join(cmd), secrets)}\n")
        log.flush()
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
        try:
            assert proc.stdout is not None
            for line in proc.stdout:
                line = redact(line, secrets)
                log.write(line)
                log.flush()
                if on_line is not None:
                    on_line(line)
            code = proc.wait()
        except BaseException:
            proc.terminate()
            try:
                proc.wait(timeout=30)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
            log.write("===== interrupted; the command was terminated\n")
            raise
        log.write(f"===== exit code {code}\n")
    return code


def log_tail(log_path: Path, lines: int = 40) -> str:
    if not log_path.is_file():
        return ""
    return "\n".join(log_path.read_text(encoding="utf-8", errors="replace").splitlines()[-lines:])
