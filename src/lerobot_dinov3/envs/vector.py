"""Vector envs for lerobot-eval / lerobot-train periodic evaluation, built from picklable factories.

LeRobot's default `EnvConfig.create_envs` uses a lambda (not picklable by forkserver) and never imports
the env's package in the worker. Here every factory is a `functools.partial` of a module-level function,
so an AsyncVectorEnv worker unpickles it by importing the env module (which imports what it needs) and
creates its own simulator there.

Each sub-env is wrapped in LeRobot's `FreezeAfterEpisodeEnd`: once a sub-env's episode ends it replays the
terminal transition instead of auto-resetting into a discarded episode while its batch-mates finish, which
for the robosuite tasks saves the physics and rendering of every idle step. Autoreset mode is NEXT_STEP, as
in LeRobot's LIBERO/MetaWorld envs; `is_success` then arrives in `info` on the terminal step.
"""

from __future__ import annotations

import multiprocessing
from collections.abc import Callable, Sequence
from functools import partial

import gymnasium as gym
from lerobot.envs.utils import FreezeAfterEpisodeEnd


def make_frozen_env(factory: Callable[[], gym.Env]) -> gym.Env:
    return FreezeAfterEpisodeEnd(factory())


def build_vector_env(
    factory: Callable[[], gym.Env], n_envs: int, use_async: bool, preload: Sequence[str] = ()
) -> gym.vector.VectorEnv:
    """n_envs copies of `factory` (a picklable partial); async uses forkserver workers when n_envs > 1.

    Both vector envs call the factory once in the parent (gymnasium's AsyncVectorEnv builds a dummy env
    to read the spaces); the envs here create their simulator only on the first reset, so that is cheap
    and no GL context ever exists in the parent.

    `preload`: modules the forkserver server imports once before forking workers (only honoured if it
    has not started yet). Every worker otherwise re-imports torch, LeRobot and the simulator (seconds of
    CPU each, and a 3-task robomimic eval starts 3 x batch_size workers). Importing is
    safe there: no simulator or GL context is created at import time.
    """
    if n_envs < 1:
        raise ValueError(f"n_envs must be >= 1, got {n_envs}")
    fns = [partial(make_frozen_env, factory) for _ in range(n_envs)]
    if use_async and n_envs > 1:
        if preload:
            multiprocessing.get_context("forkserver").set_forkserver_preload([__name__, *preload])
        return gym.vector.AsyncVectorEnv(
            fns, context="forkserver", shared_memory=True, autoreset_mode=gym.vector.AutoresetMode.NEXT_STEP
        )
    return gym.vector.SyncVectorEnv(fns, autoreset_mode=gym.vector.AutoresetMode.NEXT_STEP)
