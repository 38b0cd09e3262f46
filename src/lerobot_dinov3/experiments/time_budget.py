"""How many training steps fit a wall-clock budget on this machine, measured, not assumed.

The CPUs this package runs on differ several-fold in fp32 speed, so a fixed step count that fits two hours on
one machine takes four on another; and a shared machine's speed drifts within a run. A recipe with a budget
therefore trains in segments (`lerobot-dinov3 grid --train-only`, each resuming from the last), times the
newest segment's steps between its first and last checkpoints from lerobot-train's own log, and after each
segment gives the run the most steps that still leave room for what follows: the remaining restarts of
lerobot-train, the evaluation and the report. A machine that slows down mid-run then trains fewer steps
instead of running over.

An evaluation's cost is counted in training steps of the same machine, because both are bound by the same
cores. It is largest where most episodes fail and run to the horizon, as early in a run; the figures below are
at or above the largest measured (docs/results/README.md, "How the budget is kept").

    python -m lerobot_dinov3.experiments.time_budget CELL/logs/train.log --seconds-left 5400 --max-steps 1200 \
        --encoder resnet18 --episodes 50 --batch-size 32 --segment-steps 300 --record FILE
"""

from __future__ import annotations

import argparse
import re
import sys
import time
from dataclasses import asdict, dataclass
from pathlib import Path

from lerobot_dinov3.errors import UserError

# One 50-episode evaluation, in batch-32 training steps of the same machine.
EVAL_STEPS_PER_50_EPISODES = {"resnet18": 150, "dinov3_vits16": 180}
# What follows the training once, and each further segment: interpreter and LeRobot start-ups, dataset and
# checkpoint loading, simulator builds (lerobot-eval), the report.
FIXED_OVERHEAD_S = 180.0
RESTART_S = 60.0
# A shared machine's speed drifts within a run, so the rest of the run is planned at this fraction of the
# speed measured at its start.
SPEED_MARGIN = 0.9
# Step counts are rounded down to a multiple of this, so that the recipe's checkpoint interval divides them.
STEP_MULTIPLE = 20

_CHECKPOINT = re.compile(r"(\d{4}-\d\d-\d\d \d\d:\d\d:\d\d) .*Checkpoint policy after step (\d+)\b")


def checkpoint_times(train_log: Path) -> list[dict[int, float]]:
    """When lerobot-train logged each checkpoint (epoch seconds), one dict per command the grid ran (its
    log gives each command a `=====` header), oldest first."""
    try:
        text = train_log.read_text(errors="replace")
    except OSError as e:
        raise UserError(f"{train_log}: cannot read the training log ({e.strerror})") from None
    runs = []
    for run in text.split("\n====="):
        times = {int(m[2]): time.mktime(time.strptime(m[1], "%Y-%m-%d %H:%M:%S")) for m in _CHECKPOINT.finditer(run)}
        if times:
            runs.append(times)
    return runs


@dataclass(frozen=True)
class Timing:
    first_step: int  # the newest run's first checkpoint
    last_step: int  # and its last: the steps trained
    seconds_per_step: float


def newest_timing(train_log: Path) -> Timing:
    """The wall-clock seconds per step between the first and last checkpoints of the newest lerobot-train run
    in the log (data loading, logging and saving included, its start-up excluded)."""
    runs = checkpoint_times(train_log)
    if not runs or len(runs[-1]) < 2:
        found = sorted(runs[-1]) if runs else []
        raise UserError(
            f"{train_log}: the newest lerobot-train run logged {len(found)} checkpoint(s) {found or ''}, so its "
            "steps cannot be timed: expected two or more ('Checkpoint policy after step N' lines) in one run"
        )
    times = runs[-1]
    first, last = min(times), max(times)
    # Timestamps have one-second resolution: a step can never be measured as free.
    return Timing(first, last, max(times[last] - times[first], 1.0) / (last - first))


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


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m lerobot_dinov3.experiments.time_budget",
        description="Print the total training steps that fit the rest of a wall-clock budget, timed from the "
        "newest lerobot-train run in a cell's train log (how the choice was made goes to stderr); optionally "
        "record the choice as JSON.",
    )
    parser.add_argument("train_log", type=Path, help="the cell's logs/train.log")
    parser.add_argument("--seconds-left", type=float, required=True, help="what is left of the budget now")
    parser.add_argument("--max-steps", type=int, required=True, help="the most steps the run may train")
    parser.add_argument("--encoder", required=True, choices=sorted(EVAL_STEPS_PER_50_EPISODES))
    parser.add_argument("--episodes", type=int, default=50, help="evaluation episodes after training")
    parser.add_argument("--batch-size", type=int, default=32)
    parser.add_argument("--eval-every", type=int, help="the run also evaluates every N steps (default: the last only)")
    parser.add_argument("--segment-steps", type=int, help="the rest is trained in runs of at most N steps")
    parser.add_argument("--record", type=Path, help="write the choice, the measured step and the CPU here")
    args = parser.parse_args(argv)
    try:
        timing = newest_timing(args.train_log)
        chosen = steps_within_budget(
            args.seconds_left,
            timing.seconds_per_step,
            timing.last_step,
            args.max_steps,
            args.encoder,
            args.episodes,
            args.batch_size,
            args.eval_every,
            args.segment_steps,
        )
    except UserError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    if args.record is not None:
        from lerobot_dinov3.experiments.cells import write_json_atomic
        from lerobot_dinov3.policy.precision import describe_machine

        timed = [timing.first_step, timing.last_step]
        write_json_atomic(args.record, {**asdict(chosen), "timed_steps": timed, "machine": describe_machine()})
    print(
        f"{timing.seconds_per_step:.2f} s/step over steps {timing.first_step}-{timing.last_step}: {chosen.steps} "
        f"of at most {chosen.max_steps} steps fit, with {chosen.reserved_s / 60:.0f} of the "
        f"{chosen.seconds_left / 60:.0f} minutes left kept for {chosen.segments} more training run(s), "
        f"{chosen.evaluations} evaluation(s) and the report",
        file=sys.stderr,
    )
    print(chosen.steps)
    return 0


if __name__ == "__main__":
    sys.exit(main())
