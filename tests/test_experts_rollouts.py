"""Each scripted expert succeeds from fixed seeds (camera-less rollouts: the images do not affect acting).

Attempts 0 and 1 of seed 0 are covered by test_experts_generate (through the CLI, with cameras); these are
further fixed attempts, kept few because a Can / Square episode takes ~3-8 s on 2 busy cores.
"""

from __future__ import annotations

import numpy as np
import pytest

from lerobot_dinov3.experts.seeds import EVAL_SEED_BAND, attempt_rng, attempt_seed

FIXED_SEEDS = {"lift": (3, 4, 5), "can": (3,), "square": (3,), "pusht": (3, 4)}


@pytest.mark.parametrize("task", ["lift", "can", "square"])
def test_robosuite_expert_succeeds_on_fixed_seeds(task):
    from lerobot_dinov3.experts.robosuite_rollout import MAX_STEPS, RobosuiteWorker

    worker = RobosuiteWorker(task, render=False)
    try:
        for k in FIXED_SEEDS[task]:
            rollout = worker.attempt(attempt_seed(0, k), attempt_rng(0, k))
            assert rollout.success, f"{task} attempt {k}: {rollout.failure}"
            assert len(rollout.actions) < MAX_STEPS
            assert np.all(np.abs(rollout.actions) <= 1.0)
            assert rollout.states.shape[0] == rollout.actions.shape[0]
    finally:
        worker.close()


def test_pusht_expert_succeeds_on_fixed_seeds():
    from lerobot_dinov3.experts.pusht_rollout import PushtWorker

    worker = PushtWorker()
    try:
        for k in FIXED_SEEDS["pusht"]:
            rollout = worker.attempt(attempt_seed(0, k), attempt_rng(0, k))
            assert rollout.success, f"pusht attempt {k}: {rollout.failure}"
    finally:
        worker.close()


def test_seeds_vary_and_avoid_the_evaluation_band():
    seeds = [attempt_seed(0, k) for k in range(200)]
    assert len(set(seeds)) == 200 and not any(s in EVAL_SEED_BAND for s in seeds)
    assert attempt_seed(0, 5) == attempt_seed(0, 5) != attempt_seed(1, 5)
    a, b = attempt_rng(0, 5).normal(size=3), attempt_rng(0, 5).normal(size=3)
    np.testing.assert_array_equal(a, b)


def test_demos_differ_between_seeds():
    """Seeded variation: different attempts start differently and act differently."""
    from lerobot_dinov3.experts.robosuite_rollout import RobosuiteWorker

    worker = RobosuiteWorker("lift", render=False)
    try:
        r0 = worker.attempt(attempt_seed(0, 0), attempt_rng(0, 0))
        r1 = worker.attempt(attempt_seed(0, 1), attempt_rng(0, 1))
        again = worker.attempt(attempt_seed(0, 0), attempt_rng(0, 0))
    finally:
        worker.close()
    assert not np.allclose(r0.states[0], r1.states[0])
    # Same attempt after other episodes in the same sim: identical (no history leaks between episodes).
    np.testing.assert_array_equal(r0.states, again.states)
    np.testing.assert_array_equal(r0.actions, again.actions)
