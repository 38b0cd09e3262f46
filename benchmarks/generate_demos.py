"""Scripted-expert success rates and demo-generation throughput (demos/min with 1 and 2 workers).

Two measurements, per task:
- success rate: expert rollouts over `--seeds` attempt seeds of run seed 0; camera-less for the robosuite
  tasks (the images play no part in acting, so leaving the cameras out measures the same thing ~5x
  faster), with images for Push-T (rendering is cheap there);
- throughput: the real `lerobot-dinov3 generate` command (cameras, re-rendering, hdf5 / zarr writing,
  worker start-up) for `--demos` demos with 1 and with 2 workers. Its summary line gives the time to the
  first demo and the steady rate after it; the 200-demo time is extrapolated as
  (wall time of this run - time its last demos-1 took at the steady rate) + 199 demos at the steady rate,
  i.e. start-up (CLI import, building the sims) once plus the steady rate.

Run (one task at a time keeps each run under ~5 min on 2 shared cores):
  MUJOCO_GL=egl .venv/bin/python benchmarks/generate_demos.py --task lift [--seeds 50] [--demos 10]
Output lines are appended to benchmarks/results/generate_demos.txt by hand.
"""

from __future__ import annotations

import argparse
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
TARGET_MIN = {"lift": 5.0, "can": 15.0, "square": 15.0, "pusht": None}


def success_rate(task: str, seeds: int) -> tuple[int, float, float]:
    from lerobot_dinov3.experts.seeds import attempt_rng, attempt_seed

    if task == "pusht":
        from lerobot_dinov3.experts.pusht_rollout import PushtWorker

        worker = PushtWorker()
    else:
        from lerobot_dinov3.experts.robosuite_rollout import RobosuiteWorker

        worker = RobosuiteWorker(task, render=False)
    ok, lengths, start = 0, [], time.perf_counter()
    for k in range(seeds):
        rollout = worker.attempt(attempt_seed(0, k), attempt_rng(0, k))
        ok += bool(rollout.success)
        lengths.append(len(rollout.actions))
    worker.close()
    return ok, float(np.mean(lengths)), (time.perf_counter() - start) / seeds


def throughput(task: str, demos: int, workers: int) -> tuple[float, float]:
    with tempfile.TemporaryDirectory() as tmp:
        if task == "pusht":
            cmd = ["generate", "pusht", "--out", f"{tmp}/d.zarr"]
        else:
            cmd = ["generate", "robomimic", "--task", task, "--out", f"{tmp}/d.hdf5"]
        cmd += ["--num-demos", str(demos), "--workers", str(workers), "--no-progress"]
        start = time.perf_counter()
        done = subprocess.run([str(REPO / ".venv/bin/lerobot-dinov3"), *cmd], check=True, capture_output=True,
                              text=True)  # fmt: skip
        wall = time.perf_counter() - start
        steady = float(re.search(r"then ([0-9.]+) demos/min", done.stdout).group(1))
        return wall, steady


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--task", required=True, choices=["lift", "can", "square", "pusht"])
    parser.add_argument("--seeds", type=int, default=50)
    parser.add_argument("--demos", type=int, default=10)
    parser.add_argument("--skip-rate", action="store_true")
    parser.add_argument("--skip-throughput", action="store_true")
    args = parser.parse_args()
    task = args.task
    from lerobot_dinov3.grid.provenance import describe_machine

    print(f"# machine: {describe_machine()}", flush=True)
    if not args.skip_rate:
        ok, mean_len, per = success_rate(task, args.seeds)
        how = "rollouts with the 96x96 images" if task == "pusht" else "camera-less rollouts"
        print(f"{task}: success {ok}/{args.seeds} = {100 * ok / args.seeds:.0f}% ({how}, seeds = "
              f"attempts 0..{args.seeds - 1} of run seed 0), mean length {mean_len:.1f} steps, {per:.2f} s/episode",
              flush=True)  # fmt: skip
    if not args.skip_throughput:
        for workers in (1, 2):
            wall, steady = throughput(task, args.demos, workers)
            startup = wall - 60 * (args.demos - 1) / steady
            est = (startup + 60 * 199 / steady) / 60
            target = TARGET_MIN[task]
            verdict = "" if target is None else f" (target < {target:.0f} min: {'met' if est < target else 'MISSED'})"
            print(
                f"{task}: {args.demos} demos, {workers} worker(s): {wall:.1f} s wall, {steady:.1f} demos/min "
                f"steady, start-up {startup:.0f} s; 200 demos ~ {est:.1f} min extrapolated{verdict}",
                flush=True,
            )
    sys.stdout.flush()


if __name__ == "__main__":
    main()
