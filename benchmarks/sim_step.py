"""Simulation cost per task: step time with both 84x84 cameras (fast vs robosuite's default render, same
run), reset time, and env-only evaluation throughput (episodes/min) at batch_size 1 and 2.

Run: MUJOCO_GL=egl PYOPENGL_PLATFORM=egl .venv/bin/python benchmarks/sim_step.py  (~3 min on 2 cores)

Episodes/min are computed for worst-case full-length episodes (400 robomimic / 300 Push-T steps, i.e.
failures) from the measured step and reset times, with no policy inference: batch 1 = one sync env,
batch 2 = an AsyncVectorEnv with 2 forkserver workers (the `--eval.batch_size=2 --eval.use_async_envs=true`
path), stepped together.
"""

from __future__ import annotations

import os
import platform
import statistics
import time

os.environ.setdefault("MUJOCO_GL", "egl")
os.environ.setdefault("PYOPENGL_PLATFORM", "egl")

import numpy as np  # noqa: E402

STEPS = 40
RESETS = 3
ROUNDS = 5


def timed_steps(env, n: int, rng) -> float:
    """Mean seconds per step with small random delta actions (arm moves, so every frame differs)."""
    env.reset(seed=0)
    t = time.perf_counter()
    for _ in range(n):
        env.step((rng.uniform(-0.3, 0.3, env.action_space.shape)).astype(np.float32))
    return (time.perf_counter() - t) / n


def timed_resets(env, n: int) -> float:
    t = time.perf_counter()
    for seed in range(n):
        env.reset(seed=seed)
    return (time.perf_counter() - t) / n


def physics_step_time(task: str, n: int, rng) -> float:
    """Seconds per step of the same robosuite scene built without cameras: the controller + physics floor
    that no render setting can go below."""
    from lerobot_dinov3.sim.robosuite_env import make_robosuite_env

    env = make_robosuite_env(task, use_cameras=False)
    env.reset()
    t = time.perf_counter()
    for _ in range(n):
        env.step(rng.uniform(-0.3, 0.3, 7))
    seconds = (time.perf_counter() - t) / n
    env.close()
    return seconds


def vector_step_time(cfg, n: int) -> tuple[float, float]:
    """(startup+first reset seconds, seconds per batched step) for 2 async workers."""
    t = time.perf_counter()
    vec = next(iter(cfg.create_envs(n_envs=2, use_async_envs=True).values()))[0]
    vec.reset(seed=[0, 1])
    startup = time.perf_counter() - t
    rng = np.random.default_rng(0)
    low, high = vec.single_action_space.low, vec.single_action_space.high
    t = time.perf_counter()
    for _ in range(n):
        if cfg.type == "robomimic":
            action = rng.uniform(-0.3, 0.3, (2, *vec.single_action_space.shape))
        else:
            action = rng.uniform(low, high, (2, *vec.single_action_space.shape))
        vec.step(action.astype(np.float32))
    per_step = (time.perf_counter() - t) / n
    vec.close()
    return startup, per_step


def fast_variants(env, rng) -> dict[str, float]:
    """Median step time of the fast setting as is and with frustum culling switched off (what culling
    saves), measured in interleaved rounds so the machine's drift affects both alike."""
    draw = env.sim_env.sim._render_context_offscreen.render
    times = {"step_fast": [], "step_nocull": []}
    for _ in range(ROUNDS):
        times["step_fast"].append(timed_steps(env, STEPS, rng))
        draw.cull = False
        times["step_nocull"].append(timed_steps(env, STEPS, rng))
        draw.cull = True
    return {name: statistics.median(values) for name, values in times.items()}


def episodes_per_min(batch: int, steps: int, step_s: float, reset_s: float) -> float:
    return 60.0 * batch / (steps * step_s + reset_s)


def main() -> None:
    from lerobot_dinov3.envs.configs import PushtDPEnvConfig, RobomimicEnvConfig
    from lerobot_dinov3.envs.pusht_env import PushtDPEnv
    from lerobot_dinov3.envs.robomimic_env import RobomimicEnv
    from lerobot_dinov3.features import PUSHT_MAX_STEPS, ROBOMIMIC_MAX_STEPS

    print(f"# sim_step benchmark  {time.strftime('%Y-%m-%d %H:%M')}  {platform.node()}  cpus={os.cpu_count()}")
    print(f"# load average at start: {os.getloadavg()[0]:.2f}  MUJOCO_GL={os.environ['MUJOCO_GL']}")
    from lerobot_dinov3.grid.provenance import describe_machine

    print(f"# machine: {describe_machine()}")
    print(
        f"# step = mean of {STEPS} steps with two 84x84 cameras (fast = MSAA and reflections off + frustum culling; "
        f"fast columns: median of {ROUNDS} interleaved rounds); reset = mean of {RESETS} seeded resets"
    )
    header = (
        f"{'task':8s} {'step fast ms':>12s} {'fast, no cull ms':>16s} {'step default ms':>15s} {'no-camera ms':>12s} {'reset fast ms':>13s} "
        f"{'reset default ms':>16s} {'make s':>7s} {'ep/min b=1':>10s} {'async b=2 step ms':>17s} {'ep/min b=2':>10s}"
    )
    print(header)
    rng = np.random.default_rng(0)
    for task in ("lift", "can", "square"):
        row = {}
        for setting in ("fast", "default"):
            t = time.perf_counter()
            env = RobomimicEnv(task=task, render_setting=setting)
            env.reset(seed=0)
            if setting == "fast":
                row["make"] = time.perf_counter() - t
            if setting == "fast":
                row.update(fast_variants(env, rng))
            else:
                row["step_default"] = timed_steps(env, STEPS, rng)
            row[f"reset_{setting}"] = timed_resets(env, RESETS)
            env.close()
        row["physics"] = physics_step_time(task, STEPS, rng)
        _, vec_step = vector_step_time(RobomimicEnvConfig(task=task), STEPS)
        b1 = episodes_per_min(1, ROBOMIMIC_MAX_STEPS, row["step_fast"], row["reset_fast"])
        b2 = episodes_per_min(2, ROBOMIMIC_MAX_STEPS, vec_step, row["reset_fast"])
        print(
            f"{task:8s} {row['step_fast'] * 1e3:12.1f} {row['step_nocull'] * 1e3:16.1f} {row['step_default'] * 1e3:15.1f} {row['physics'] * 1e3:12.1f} "
            f"{row['reset_fast'] * 1e3:13.1f} {row['reset_default'] * 1e3:16.1f} {row['make']:7.2f} "
            f"{b1:10.2f} {vec_step * 1e3:17.1f} {b2:10.2f}",
            flush=True,
        )

    env = PushtDPEnv()
    step = timed_steps_pusht(env, 100, rng)
    reset = timed_resets(env, 20)
    env.close()
    _, vec_step = vector_step_time(PushtDPEnvConfig(), 100)
    print(
        f"{'pusht':8s} {step * 1e3:12.1f} {'n/a':>16s} {'n/a':>15s} {'n/a':>12s} {reset * 1e3:13.1f} {'n/a':>16s} {'':>7s} "
        f"{episodes_per_min(1, PUSHT_MAX_STEPS, step, reset):10.2f} {vec_step * 1e3:17.1f} "
        f"{episodes_per_min(2, PUSHT_MAX_STEPS, vec_step, reset):10.2f}"
    )
    print(f"# load average at end: {os.getloadavg()[0]:.2f}")


def timed_steps_pusht(env, n: int, rng) -> float:
    env.reset(seed=0)
    t = time.perf_counter()
    for _ in range(n):
        env.step(rng.uniform(50, 450, 2).astype(np.float32))
    return (time.perf_counter() - t) / n


if __name__ == "__main__":
    main()
