"""Run expert attempts in worker processes and hand results back in attempt order.

- Workers start with "spawn": robosuite's EGL contexts (and MuJoCo's GL state) do not survive fork, and
  every worker builds its own sims once, in its own process.
- Attempt k always uses the seeds derived from (--seed, k) (seeds.py), and results are consumed strictly
  in attempt order, keeping the first N successes. So the output does not depend on --workers or on which
  worker finished first: the same seed gives the same file.
- At most a few attempts are in flight beyond what is still needed, so little work is thrown away when
  the last demo arrives.
- Workers start light: they import only the simulator modules they run (`import lerobot_dinov3` itself
  imports nothing). A spawned child normally re-imports the parent's main script, which may import torch
  and LeRobot (seconds per process); while the pool starts, the parent's main module is
  hidden, so children do not.
"""

from __future__ import annotations

import contextlib
import multiprocessing as mp
import os
import sys
import types
from collections import deque
from collections.abc import Iterator

from lerobot_dinov3.experts.seeds import attempt_rng, attempt_seed

_WORKER = None


def make_worker(kind: str, task: str | None, seed: int, render: bool = True):
    if kind == "robomimic":
        from lerobot_dinov3.experts.robosuite_rollout import RobosuiteWorker

        return RobosuiteWorker(task, render=render, seed=seed)
    from lerobot_dinov3.experts.pusht_rollout import PushtWorker

    return PushtWorker(render=render)


def _init(kind, task, seed, render):
    global _WORKER
    # One llvmpipe thread per process: with several workers on a small machine, extra render threads
    # only contend for the same cores.
    os.environ.setdefault("LP_NUM_THREADS", "1")
    _WORKER = make_worker(kind, task, seed, render)


def _run(seed: int, attempt: int):
    env_seed = attempt_seed(seed, attempt)
    return attempt, env_seed, _WORKER.attempt(env_seed, attempt_rng(seed, attempt))


@contextlib.contextmanager
def _main_module_hidden():
    """While workers start, present a main module without a file, so children do not re-import it."""
    main = sys.modules.get("__main__")
    sys.modules["__main__"] = types.ModuleType("__main__")
    try:
        yield
    finally:
        if main is not None:
            sys.modules["__main__"] = main


def attempts(
    kind: str, task: str | None, num_demos: int, seed: int, workers: int, max_attempts: int, render: bool = True
) -> Iterator[tuple[int, int, object]]:
    """Yield (attempt, env_seed, rollout) in attempt order until `num_demos` successes or `max_attempts`."""
    if workers <= 1:
        worker = make_worker(kind, task, seed, render)
        try:
            kept = 0
            for k in range(max_attempts):
                if kept >= num_demos:
                    return
                env_seed = attempt_seed(seed, k)
                rollout = worker.attempt(env_seed, attempt_rng(seed, k))
                kept += bool(rollout.success)
                yield k, env_seed, rollout
        finally:
            worker.close()
        return

    ctx = mp.get_context("spawn")
    with _main_module_hidden():
        pool = ctx.Pool(workers, initializer=_init, initargs=(kind, task, int(seed), bool(render)))
    try:
        in_flight: deque = deque()
        submitted = kept = 0
        while kept < num_demos:
            while submitted < max_attempts and len(in_flight) < min(2 * workers, num_demos - kept + workers - 1):
                in_flight.append(pool.apply_async(_run, (int(seed), submitted)))
                submitted += 1
            if not in_flight:
                return
            attempt, env_seed, rollout = in_flight.popleft().get()
            kept += bool(rollout.success)
            yield attempt, env_seed, rollout
    finally:
        pool.terminate()
        pool.join()
