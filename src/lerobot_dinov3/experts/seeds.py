"""Per-attempt seeds: attempt k of a run with --seed S always sees the same initial state and noise.

Deriving each attempt's seeds from (S, k) alone, instead of drawing them from one stream as attempts are
handed out, is what makes the output independent of the number of workers and of scheduling order.
Seeds in the evaluation range (Diffusion Policy tests on 100000..100049, we keep clear of a wider band)
are skipped so generated training demos never start from a test episode's initial state.
"""

from __future__ import annotations

import numpy as np

EVAL_SEED_BAND = range(100_000, 101_000)


def attempt_seed(seed: int, attempt: int) -> int:
    """A 31-bit env seed (np.random.seed / Push-T initial state) for attempt `attempt` of run `seed`."""
    for salt in range(100):
        value = int(np.random.SeedSequence([int(seed), int(attempt), salt]).generate_state(1)[0] >> 1)
        if value not in EVAL_SEED_BAND:
            return value
    raise RuntimeError("unreachable: 100 consecutive seeds in the evaluation band")


def attempt_rng(seed: int, attempt: int) -> np.random.Generator:
    """The expert's own generator (noise, speed, offsets), independent of the env's global numpy RNG."""
    return np.random.default_rng([int(seed), int(attempt), 7])


def model_seed(seed: int) -> int:
    """Global-numpy seed set before *building* a robosuite env in any worker of run `seed`.

    Some tasks randomise the model itself when the env is built (Lift draws the cube size, 2.0-2.2 cm):
    seeding that the same way in every worker, and in both sims of a worker, gives every demo of a run
    one model, so physics (camera-less sim), images (camera sim) and the stored model_file agree and the
    file does not depend on --workers.
    """
    return int(np.random.SeedSequence([int(seed), 2**32 - 1]).generate_state(1)[0] >> 1)
