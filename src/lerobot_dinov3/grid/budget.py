"""`lerobot-dinov3 grid --budget-min N`: each cell trains the most steps whose training and evaluation fit N
minutes on the machine that runs it, measured as it trains, not assumed.

The CPUs this package runs on differ several-fold in fp32 speed, and a shared machine's speed drifts within a
run, so a fixed step count that fits two hours on one machine takes four on another. A budgeted cell trains its
first 40 steps alone and times steps 20-40 from the trainer's own progress: when each checkpoint's
`training_state/training_step.json` was written. It then trains on in segments of a quarter of its steps (at
least 200), each timed the same way, and after every one gives the run the most steps that still leave room
for what follows (time_budget.py): the remaining restarts of lerobot-train and the evaluations. A machine that
slows down mid-run trains fewer steps instead of running over. Each segment is a resumed lerobot-train run of
the same config, so the policy is the one an unbudgeted run of the chosen steps would train; a decaying tail
(`--train-arg=--policy.scheduler_decay_steps=N`) is left whole to the last run.

The choice is recorded in the cell's `budget.json`, and a later call trains to the recorded steps without
planning again (the clock restarts with each call). Every launcher runs cells through `runner.run_cell`,
so the budget holds the same way locally, in submitit jobs and on SLURM.
"""

from __future__ import annotations

import dataclasses
import json
import math
import shutil
import time
from dataclasses import asdict
from pathlib import Path

from lerobot_dinov3.errors import UserError
from lerobot_dinov3.grid.cells import Cell, write_json_atomic
from lerobot_dinov3.grid.plan import Plan
from lerobot_dinov3.grid.time_budget import evaluated_steps, steps_within_budget

TIMED_FROM, TIMED_TO = 20, 40  # the first run's checkpoints, timed against each other
MIN_SEGMENT = 200
BUDGET_FILE = "budget.json"


@dataclasses.dataclass(frozen=True)
class Timing:
    first_step: int
    last_step: int
    seconds_per_step: float


def checkpoint_written(checkpoint: Path) -> float:
    """When the trainer finished writing a checkpoint: its training_step.json is the last file it saves and
    the one pruning keeps."""
    return (checkpoint / "training_state" / "training_step.json").stat().st_mtime


def time_steps(cell: Cell, after: int) -> Timing:
    """Seconds per step between the first and last checkpoints newer than step `after`, i.e. of the run that
    resumed from it (data loading, logging and saving included, its start-up excluded)."""
    steps = {s: p for s, p in cell.checkpoints().items() if s > after}
    if len(steps) < 2:
        raise UserError(
            f"{cell.name}: the training run after step {after} saved {len(steps)} checkpoint(s) "
            f"{sorted(steps) or ''} in {cell.train_dir / 'checkpoints'}; timing it needs two or more"
        )
    first, last = min(steps), max(steps)
    seconds = checkpoint_written(steps[last]) - checkpoint_written(steps[first])
    return Timing(first, last, max(seconds, 1e-3) / (last - first))


def final_save_every(steps: int, eval_every: int | None) -> int:
    """The largest divisor of the evaluation interval (of the steps without one) that is at most a quarter of
    the run: every evaluated checkpoint then exists, and one is left to resume from at least every quarter."""
    every = eval_every or steps
    divisors = [d for d in range(1, every + 1) if every % d == 0 and d <= max(1, steps // 4)]
    return max(divisors)


def with_steps(plan: Plan, task: str, steps: int, save_every: int, eval_every: int | None) -> Plan:
    """The plan with one task's training length changed (a copy: other cells keep theirs)."""
    return dataclasses.replace(
        plan,
        steps={**plan.steps, task: steps},
        save_every={**plan.save_every, task: save_every},
        eval_steps={**plan.eval_steps, task: evaluated_steps(steps, eval_every)},
    )


def _without_decay_tail(plan: Plan) -> Plan:
    """The timed segments train at the constant rate: a decaying tail belongs to the last run only."""
    train_arg = tuple(a for a in plan.config.train_arg if not a.startswith("--policy.scheduler_decay_steps="))
    return dataclasses.replace(plan, config=dataclasses.replace(plan.config, train_arg=train_arg))


def budgeted_plan(plan: Plan, cell: Cell, train, say) -> tuple[Plan, str, str]:
    """Train the cell's timed segments and return the plan for its last run, with the steps that fit the
    budget, and (status, message) of the segments ('' when they trained). `train(plan)` trains the cell to
    that plan's steps (runner.train_cell)."""
    from lerobot_dinov3.grid.plan import asked_decay_steps

    started = time.time()
    config, task = plan.config, cell.task
    eval_every = config.eval_every
    max_steps = plan.steps[task]
    record = cell.dir / BUDGET_FILE
    if record.is_file():
        steps = int(json.loads(record.read_text())["steps"])
        say(f"{cell.name}: {steps} steps, as its budget chose before ({record}); to train further, run without it")
        return with_steps(plan, task, steps, final_save_every(steps, eval_every), eval_every), "", ""
    trained = max(cell.checkpoints(), default=0)
    if trained > TIMED_TO or max_steps <= 2 * TIMED_TO:
        why = "trained before without a budget" if trained > TIMED_TO else f"{max_steps} steps are too few to time"
        say(f"{cell.name}: {why}: training it to {max_steps} steps")
        return plan, "", ""
    if cell.train_dir.exists():
        # Interrupted while timing: steps of two runs cannot be timed against each other.
        shutil.rmtree(cell.train_dir)
    segment = max(MIN_SEGMENT, math.ceil(max_steps / 4 / 20) * 20)
    decay = asked_decay_steps(config.train_arg)
    constant = _without_decay_tail(plan)
    done, target, save = 0, TIMED_TO, TIMED_FROM
    while True:
        say(f"{cell.name}: budget: training to step {target}, then timing it and planning the rest")
        status, message = train(with_steps(constant, task, target, save, None))
        if status:
            return plan, status, message
        timing = time_steps(cell, after=done)
        done = target
        chosen = steps_within_budget(
            config.budget_min * 60 - (time.time() - started),
            timing.seconds_per_step,
            done,
            max_steps,
            cell.encoder,
            sum(plan.episodes[(task, split)] for split in plan.splits),
            config.batch_size,
            eval_every,
            segment,
        )
        from lerobot_dinov3.grid.provenance import describe_machine

        write_json_atomic(
            record,
            {
                **asdict(chosen),
                "budget_min": config.budget_min,
                "timed_steps": [timing.first_step, timing.last_step],
                "machine": describe_machine(),
            },
        )
        say(
            f"{cell.name}: budget: {timing.seconds_per_step:.2f} s/step over steps {timing.first_step}-"
            f"{timing.last_step}: {chosen.steps} of at most {max_steps} steps fit, {chosen.reserved_s / 60:.0f} of "
            f"the {chosen.seconds_left / 60:.0f} minutes left kept for {chosen.segments} more training run(s) and "
            f"{chosen.evaluations} evaluation(s)"
        )
        steps = chosen.steps
        if steps - done <= segment or steps - done - segment < decay:
            break
        target, save = done + segment, math.gcd(segment // 2, eval_every or segment // 2)
    return with_steps(plan, task, steps, final_save_every(steps, eval_every), eval_every), "", ""
