"""Converter throughput (frames/s, videos vs embedded images), peak memory vs dataset length, abs replay error.

Each conversion runs in its own process so its peak RSS (ru_maxrss) is its own: if the converter streams,
peak memory must not grow with the number of demos. Run: .venv/bin/python benchmarks/convert_throughput.py
(about 1.5 min on 2 cores); output is meant for benchmarks/results/convert_throughput.txt.
"""

from __future__ import annotations

import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "tests"))

FRAMES_PER_DEMO = 100  # robomimic ph demos average ~150 (Square); shorter keeps the run under 2 minutes

_CHILD = """
import resource, sys, time
from lerobot_dinov3.cli import main
t = time.perf_counter()
rc = main(["convert", "robomimic", sys.argv[1], "--root", sys.argv[2], "--repo-id", "bench/x", "--no-progress",
           *sys.argv[3:]])
print("RESULT", rc, time.perf_counter() - t, resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024)
"""


def convert_in_child(src: Path, root: Path, *flags: str) -> tuple[float, float]:
    out = subprocess.run([sys.executable, "-c", _CHILD, str(src), str(root), *flags], capture_output=True, text=True,
                         check=True)  # fmt: skip
    line = next(x for x in out.stdout.splitlines() if x.startswith("RESULT"))
    _, rc, seconds, peak_mb = line.split()
    assert rc == "0", out.stderr[-2000:]
    return float(seconds), float(peak_mb)


def replay_errors(env_name: str, steps: int = 40) -> dict:
    from lerobot_dinov3.datasets import abs_actions as A
    from lerobot_dinov3.sim.actions import abs10_to_robosuite
    from lerobot_dinov3.sim.robosuite_env import make_replay_env
    from lerobot_dinov3.sim.state import eef_pose, set_flat_state

    env_args = {"env_name": env_name, "env_kwargs": {"robots": ["Panda"], "control_freq": 20}}
    denv = make_replay_env(env_args, absolute=False)
    aenv = make_replay_env(env_args, absolute=True)
    conv = A.AbsoluteActionConverter(env_args)
    np.random.seed(0)
    denv.reset()
    rng = np.random.default_rng(0)
    states, acts, path = [], [], []
    for t in range(steps):
        states.append(denv.sim.get_state().flatten())
        a = np.concatenate([rng.uniform(-0.6, 0.6, 3), rng.uniform(-0.3, 0.3, 3), [-1.0 if t < steps // 2 else 1.0]])
        denv.step(a)
        acts.append(a)
        path.append(eef_pose(denv, recompute=True)[0])
    states, acts, path = np.array(states), np.array(acts), np.array(path)
    t0 = time.perf_counter()
    abs10 = conv.convert(states, acts).astype(np.float32)
    convert_fps = steps / (time.perf_counter() - t0)
    result = {"convert_frames_per_s": round(convert_fps)}
    for aligned in (False, True):
        aenv.reset()
        set_flat_state(aenv, states[0])
        if aligned:
            A.align_controllers(aenv)
        got = []
        for a in abs10:
            aenv.step(abs10_to_robosuite(a))
            got.append(eef_pose(aenv, recompute=True)[0])
        result[f"open_loop_max_m_{'aligned' if aligned else 'unaligned'}"] = float(
            np.linalg.norm(np.array(got) - path, axis=1).max()
        )
    err = A.one_step_replay_error(aenv, states, abs10)
    result["one_step_pos_max_m"] = err.pos_max_m
    result["one_step_rot_max_rad"] = err.rot_max_rad
    for e in (denv, aenv):
        e.close()
    conv.close()
    return result


def main() -> None:
    from dataset_sources import robomimic_demo, write_robomimic
    from lerobot_dinov3.grid.provenance import describe_machine

    print(f"# convert_throughput: robomimic-shaped demos of {FRAMES_PER_DEMO} frames, 2 x 84x84 cameras")
    print(f"# machine: {describe_machine()}")
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        files = {}
        for n in (4, 16):
            files[n] = write_robomimic(tmp / f"n{n}.hdf5",
                                       {f"demo_{i}": robomimic_demo(FRAMES_PER_DEMO, i) for i in range(n)})  # fmt: skip
        rows = []
        for n, src in files.items():
            for flag in ("--video", "--images"):
                seconds, peak = convert_in_child(src, tmp / f"out{n}{flag}", flag)
                frames = n * FRAMES_PER_DEMO
                rows.append((flag[2:], n, frames, seconds, frames / seconds, peak))
        print(f"{'storage':8} {'demos':>5} {'frames':>6} {'seconds':>8} {'frames/s':>9} {'peak RSS MB':>12}")
        for storage, n, frames, seconds, fps, peak in rows:
            print(f"{storage:8} {n:5d} {frames:6d} {seconds:8.1f} {fps:9.0f} {peak:12.0f}")
        print("(seconds time main() in a fresh child, so they include importing LeRobot; peak RSS includes torch)")
    print("\n# abs conversion: delta rollout (40 steps, random deltas) -> abs, replayed in an absolute-OSC env")
    for env_name in ("Lift", "PickPlaceCan", "NutAssemblySquare"):
        print(env_name, json.dumps(replay_errors(env_name)))


if __name__ == "__main__":
    main()
