"""How many training steps fit what is left of a wall-clock budget, given the step measured on this machine.

`lerobot-dinov3 grid --budget-min N` (budget.py) times the cell's training as it goes and asks this module,
after every segment, for the most steps that still leave room for what follows: the lerobot-train runs still to
come and the evaluations.

An evaluation's cost is counted in training steps of the same machine, because both are bound by the same
cores. It is largest where most episodes fail and run to the horizon, as early in a run; the figures below are
at or above the largest measured (docs/results/README.md, "How the budget is kept").
"""

from __future__ import annotations

from dataclasses import dataclass

from lerobot_dinov3.errors import UserError

# One 50-episode evaluation, in batch-32 training steps of the same machine.
EVAL_STEPS_PER_50_EPISODES = {"resnet18": 150, "dinov3_vits16": 180}
# What follows the training once, and each further segment: interpreter and LeRobot start-ups, dataset and
# checkpoint loading, simulator builds (lerobot-eval).
FIXED_OVERHEAD_S = 180.0
RESTART_S = 60.0
# A shared machine's speed drifts within a run, so the rest of the run is planned at this fraction of the
# speed measured at its start.
SPEED_MARGIN = 0.9
# Step counts are rounded down to a multiple of this, so that the recipe's checkpoint interval divides them.
STEP_MULTIPLE = 20


@dataclass(frozen=True)
class BudgetedSteps:
    steps: int  # the run's total steps
    max_steps: int  # what the recipe would train without the budget
    seconds_per_step: float
    seconds_left: float  # of the budget, when the steps were chosen
    reserved_s: float  # of those, for restarting, evaluating and reporting
    done_steps: int  # trained when the steps were chosen
    evaluations: int  # checkpoints the run evaluates, each counted in reserved_s
    segments: int  # lerobot-train runs still to come, each counted in reserved_s


def evaluated_steps(steps: int, eval_every: int | None) -> list[int]:
    """The checkpoints a grid run of `steps` evaluates: every `eval_every` steps and always the last."""
    every = eval_every or steps
    return sorted(set(range(every, steps + 1, every)) | {steps})


def steps_within_budget(
    seconds_left: float,
    step_s: float,
    done_steps: int,
    max_steps: int,
    encoder: str,
    episodes: int = 50,
    batch_size: int = 32,
    eval_every: int | None = None,
    segment_steps: int | None = None,
) -> BudgetedSteps:
    """The most steps (at most `max_steps`, at least `done_steps`) whose remaining training, in segments of at
    most `segment_steps` (one if None), with the evaluations (the final checkpoint's, and every `eval_every`
    steps' if given) and the report after it, fits in `seconds_left`. An evaluation's share scales with the
    episodes and, since the measured step does, inversely with the batch (a smaller batch's step is cheaper but
    not proportionally, so this errs towards reserving too much)."""
    if encoder not in EVAL_STEPS_PER_50_EPISODES:
        raise UserError(f"unknown encoder {encoder!r}; valid: {', '.join(EVAL_STEPS_PER_50_EPISODES)}")
    if (
        step_s <= 0
        or episodes < 0
        or batch_size <= 0
        or max_steps < done_steps
        or (eval_every is not None and eval_every <= 0)
        or (segment_steps is not None and segment_steps <= 0)
    ):
        raise UserError(
            f"cannot plan a budget from a step of {step_s} s, {episodes} episodes, batch {batch_size}, "
            f"{done_steps} steps done of at most {max_steps}, an evaluation every {eval_every} steps, "
            f"segments of {segment_steps} steps"
        )
    eval_s = EVAL_STEPS_PER_50_EPISODES[encoder] * step_s * (episodes / 50) * (32 / batch_size)

    def segments(steps: int) -> int:
        return -(-(steps - done_steps) // (segment_steps or max(steps - done_steps, 1)))

    def reserved(steps: int) -> float:
        return FIXED_OVERHEAD_S + RESTART_S * segments(steps) + eval_s * len(evaluated_steps(steps, eval_every))

    def fits(steps: int) -> bool:
        return (steps - done_steps) * step_s <= (seconds_left - reserved(steps)) * SPEED_MARGIN

    # The recipe's own steps, or else the most multiple of STEP_MULTIPLE that fits (a few hundred candidates at
    # most), or else no more than are done.
    below = max_steps - (max_steps % STEP_MULTIPLE or STEP_MULTIPLE)
    candidates = [max_steps, *range(below, done_steps, -STEP_MULTIPLE)]
    chosen = next((steps for steps in candidates if fits(steps)), done_steps)
    return BudgetedSteps(
        chosen,
        max_steps,
        step_s,
        seconds_left,
        reserved(chosen),
        done_steps,
        len(evaluated_steps(chosen, eval_every)),
        segments(chosen),
    )
