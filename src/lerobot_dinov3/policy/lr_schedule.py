"""Warmup-stable-decay: a linear warm-up, the peak rate held, then a cosine down to zero over the run's last steps.

Why this shape: with the rate held constant a run is its own shorter run continued, so success can be read off
any checkpoint and a run can be extended through the grid's resume; only the last `num_decay_steps` anneal.
It is also the one schedule that can be branched off a checkpoint of a `constant_with_warmup` run: resume that
checkpoint with `--scheduler.type=warmup_stable_decay --scheduler.num_decay_steps=N --steps=<total>` and the
rate follows this schedule from the checkpoint's step (constant until `total - N`).

The rule is transformers' `get_wsd_schedule` (linear warm-up, cosine decay, `min_lr_ratio=0`;
tests/test_lr_schedule.py checks the two agree step by step). It is built here as a plain function rather than
through that helper because LeRobot reloads a scheduler's state by matching its saved structure exactly: a plain
function saves as `null` in `lr_lambdas`, as diffusers' and LeRobot's own schedules do, whereas the helper's
`functools.partial` saves as an object, and a checkpoint of a constant run could not be resumed into it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from lerobot.optim.schedulers import LRSchedulerConfig


@LRSchedulerConfig.register_subclass("warmup_stable_decay")
@dataclass
class WarmupStableDecaySchedulerConfig(LRSchedulerConfig):
    num_warmup_steps: int = 100
    num_decay_steps: int = 0
    # Only so that a checkpoint of a diffusers schedule (`type: diffuser`, whose `name` draccus carries over from
    # the saved config when `--scheduler.type` switches) can be resumed into this one; always this schedule's name.
    name: str = "warmup_stable_decay"

    def __post_init__(self):
        self.name = "warmup_stable_decay"

    def build(self, optimizer, num_training_steps: int):
        from torch.optim.lr_scheduler import LambdaLR

        warmup, decay = self.num_warmup_steps, self.num_decay_steps
        if warmup < 0 or decay < 0 or warmup + decay > num_training_steps:
            raise ValueError(
                f"warmup_stable_decay: num_warmup_steps ({warmup}) and num_decay_steps ({decay}) must be >= 0 "
                f"and fit in the run's {num_training_steps} steps; lower --policy.scheduler_decay_steps "
                "(or --scheduler.num_decay_steps on a resume) or raise --steps."
            )
        decay_start = num_training_steps - decay

        def rate_factor(step: int) -> float:
            if step < warmup:
                return step / max(1, warmup)
            if step < decay_start:
                return 1.0
            progress = min(1.0, (step - decay_start) / max(1, decay))
            return 0.5 * (1.0 + math.cos(math.pi * progress))

        return LambdaLR(optimizer, rate_factor)
