"""SIGKILL at random moments, repeatedly, then the same command again: the converter and the demo generator
never leave anything that a later run or `lerobot-train` would take for a finished output, clear what the
killed runs left, and the run that is let finish produces the whole output. The killed runs are processes;
the one let finish runs the same `main` in this process (an interpreter start-up is most of its time).
(The grid under repeated kills is in test_experiments_grid.py.)

A SIGKILL runs no cleanup: what stays behind is the hidden `.NAME.partial-*` build directory, whose
builder's lock the kernel released (atomic_output.py).
"""

from __future__ import annotations

import os
import random
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from conftest import subprocess_env
from dataset_sources import robomimic_demo, write_robomimic
from lerobot_dinov3.cli import main

KILLS = 3


def _builds(target: Path) -> list[Path]:
    return sorted(target.parent.glob(f".{target.name}.partial-*"))


def kill_repeatedly(argv: list[str], target: Path, rng: random.Random, max_delay_s: float) -> int:
    """Run `lerobot-dinov3 argv` until KILLS runs have been SIGKILLed (their whole process group, workers
    included) at a random moment after their build directory appeared. Returns how many were killed mid-build.
    A run that had moved its build into place before its kill tested nothing: its output is removed and the
    next run's kill comes within half the time, so a fast machine gets its kills in too."""
    killed, delay_s = 0, max_delay_s
    for _ in range(4 * KILLS):
        if killed == KILLS:
            break
        proc = subprocess.Popen([sys.executable, "-m", "lerobot_dinov3.cli", *argv], env=subprocess_env(),
                                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)  # fmt: skip
        try:
            before = set(_builds(target))
            deadline = time.monotonic() + 120
            while proc.poll() is None and not set(_builds(target)) - before and time.monotonic() < deadline:
                time.sleep(0.02)
            build = set(_builds(target)) - before
            time.sleep(rng.uniform(0.0, delay_s))
            if proc.poll() is None:
                os.killpg(proc.pid, signal.SIGKILL)
                proc.wait()
            if build & set(_builds(target)):  # killed while its build directory still stood
                killed += 1
                assert not target.exists(), "a killed run left its output under the final name"
            else:  # it had renamed its build into place (and was exiting, or had exited) before the kill
                assert proc.returncode in (0, -signal.SIGKILL) and target.exists(), f"exit {proc.returncode}"
                shutil.rmtree(target)
                delay_s /= 2
        finally:
            if proc.poll() is None:
                os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    return killed


@pytest.mark.slow
def test_the_converter_survives_repeated_kills(tmp_path):
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    lengths = [40, 37, 45, 41, 39, 44]
    source = write_robomimic(tmp_path / "demos.hdf5",
                             {f"demo_{i}": robomimic_demo(n, seed=i) for i, n in enumerate(lengths)})  # fmt: skip
    root = tmp_path / "datasets" / "lift"
    argv = ["convert", "robomimic", str(source), "--root", str(root), "--repo-id", "local/lift", "--no-progress"]
    killed = kill_repeatedly(argv, root, random.Random(0), max_delay_s=1.5)
    print(f"converter: {killed} of {KILLS} runs killed mid-build")
    assert killed == KILLS
    assert _builds(root), "expected the killed runs' build directories"  # what SIGKILL leaves, under hidden names

    assert main(argv) == 0
    assert not _builds(root), "the finished run must clear the killed runs' leftovers"
    dataset = LeRobotDataset("local/lift", root=root)
    assert dataset.meta.total_episodes == len(lengths) and dataset.meta.total_frames == sum(lengths)
    np.testing.assert_allclose(dataset[len(dataset) - 1]["action"].numpy(),
                               robomimic_demo(lengths[-1], seed=len(lengths) - 1)["actions"][-1], rtol=1e-6)  # fmt: skip


@pytest.mark.slow
def test_the_generator_survives_repeated_kills(tmp_path):
    import zarr

    out = tmp_path / "pusht.zarr"
    # Enough demos that the build outlasts the latest kill (max_delay_s) even on an idle machine.
    argv = ["generate", "pusht", "--num-demos", "10", "--seed", "5", "--out", str(out), "--no-progress"]
    killed = kill_repeatedly(argv, out, random.Random(1), max_delay_s=2.0)
    print(f"generator: {killed} of {KILLS} runs killed mid-build")
    assert killed == KILLS

    assert main(argv) == 0
    assert not _builds(out)
    group = zarr.open_group(str(out), mode="r")
    ends = group["meta/episode_ends"][()]
    assert len(ends) == 10 and len(group["data/img"]) == ends[-1] == len(group["data/action"])
