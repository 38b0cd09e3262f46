"""Running a grid plan's cells: training to the final step (resuming from the last good checkpoint),
evaluating every planned checkpoint, recording each cell's outcome, and the manifest of what was asked.

Every step is one of LeRobot's console scripts, run by `logged_run.run_logged` with its output in the
cell's logs; a cell is only ever run by the holder of its lock (cell_lock.py).
"""

from __future__ import annotations

import functools
import json
import os
import re
import shutil
import threading
import time
from pathlib import Path

from lerobot_dinov3.grid.cells import (
    DONE,
    FAILED,
    GRID_MANIFEST,
    PENDING,
    RUNNING,
    WEIGHTS_UNAVAILABLE,
    Cell,
    read_manifest,
    write_json_atomic,
)
from lerobot_dinov3.grid.plan import Plan, asked_decay_steps, eval_command, train_command

_STEP = re.compile(r"\bstep:(\d+)\b")
_END_OF_TRAINING = "End of training"  # lerobot-train's last log line before the optional push and teardown
BUSY = "busy"
TRAINED = "trained"  # --train-only: trained to its steps, not evaluated, not finished


def subprocess_environment() -> dict[str, str]:
    env = dict(os.environ)
    env.setdefault("TOKENIZERS_PARALLELISM", "false")
    env["PYTHONUNBUFFERED"] = "1"  # lines reach the cell log as they are printed
    return env


class Progress:
    def __init__(self, total: int, enabled: bool):
        self.bar = None
        if enabled:
            from tqdm import tqdm

            self.bar = tqdm(total=total, desc="grid", unit="cell", dynamic_ncols=True)

    def note(self, text: str) -> None:
        if self.bar is not None:
            self.bar.set_postfix_str(text, refresh=True)

    def write(self, text: str) -> None:
        if self.bar is not None:
            self.bar.write(text)
        else:
            print(text, flush=True)

    def advance(self) -> None:
        if self.bar is not None:
            self.bar.update(1)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()
            self.bar = None


def _first_error_line(log: Path, markers: tuple[str, ...] = ("Error", "error:")) -> str:
    from lerobot_dinov3.grid.logged_run import log_tail

    lines = [ln.strip() for ln in log_tail(log, 200).splitlines() if ln.strip() and not ln.startswith("=====")]
    hits = [ln for ln in lines if any(m in ln for m in markers)]
    return (hits[-1] if hits else (lines[-1] if lines else ""))[:500]


def resume_point(cell: Cell, say) -> Path | None:
    """The newest complete checkpoint whose files all load. A complete one that does not (damaged since it
    was written, or a check that is wrong) is moved aside with its evaluations, into
    `train/damaged_checkpoints/`, never deleted (hours of training are not thrown away on a check's word),
    and `checkpoints/last` is pointed at the one before, which the resumed run then continues from. (A
    checkpoint newer than `last` was still being written when the run was killed: `train_cell` deletes it.)"""
    from lerobot_dinov3.hub.checkpoint_check import checkpoint_problem

    checkpoints = cell.checkpoints()
    while checkpoints:
        step = max(checkpoints)
        problem = checkpoint_problem(checkpoints[step])
        if problem is None:
            return checkpoints[step]
        damaged = cell.train_dir / DAMAGED_CHECKPOINTS
        aside = _move_aside(checkpoints.pop(step), damaged)
        for evaluation in sorted((cell.dir / "eval").glob(f"*_step_{step:06d}")):
            _move_aside(evaluation, damaged)  # its weights are no longer the cell's: evaluated again if asked
        say(f"{cell.name}: checkpoint {step} is damaged ({problem}); moved to {aside}; resuming from the one before")
        last = cell.train_dir / "checkpoints" / "last"
        last.unlink()
        if checkpoints:
            last.symlink_to(checkpoints[max(checkpoints)].name)
    return None


DAMAGED_CHECKPOINTS = "damaged_checkpoints"


def _move_aside(checkpoint: Path, folder: Path) -> Path:
    folder.mkdir(exist_ok=True)
    target, n = folder / checkpoint.name, 1
    while target.exists():
        target, n = folder / f"{checkpoint.name}.{n}", n + 1
    checkpoint.rename(target)
    return target


def train_cell(plan: Plan, cell: Cell, progress: Progress, env: dict) -> tuple[str, str]:
    """Bring the cell's training to its final step. Returns (status, message); status '' means trained."""
    from lerobot_dinov3.grid.logged_run import log_tail, run_logged
    from lerobot_dinov3.grid.weights import weights_failure

    final = plan.steps[cell.task]
    checkpoints = cell.checkpoints()
    if checkpoints and max(checkpoints) >= final:
        return "", ""
    log = cell.logs_dir / "train.log"
    resume_from = resume_point(cell, progress.write)
    damaged = cell.train_dir / DAMAGED_CHECKPOINTS
    if resume_from is None and damaged.is_dir() and any(damaged.iterdir()):
        return FAILED, (
            f"no checkpoint of {cell.train_dir} loads (each is in {damaged}, with the reason in the grid's "
            f"output); the cell does not start over on its own: delete {cell.train_dir} to train it from scratch"
        )
    if resume_from is None and cell.train_dir.exists():
        shutil.rmtree(cell.train_dir)  # killed before its first checkpoint: lerobot-train wants a fresh dir
    for partial in cell.partial_checkpoints():
        shutil.rmtree(partial)  # half-written by a killed run; lerobot-train writes it again
    cmd = train_command(plan, cell, resume_from)
    if resume_from is not None:
        with log.open("a") as f:
            f.write(f"\n===== grid: resuming from checkpoint {resume_from.name} (step {int(resume_from.name)})\n")
        progress.write(f"{cell.name}: resuming training from step {int(resume_from.name)}")
    cell.set_status(RUNNING, f"training to step {final}")

    ended = threading.Event()

    def on_line(line: str) -> None:
        match = _STEP.search(line)
        if match:
            progress.note(f"{cell.name} train {match[1]}/{final}")
        if _END_OF_TRAINING in line:
            ended.set()

    progress.note(f"{cell.name} train")
    nothing_left_but_exit = functools.cache(functools.partial(_nothing_left_but_exit, cell, final))
    code = run_logged(
        cmd,
        log,
        env,
        on_line,
        finished=lambda: ended.is_set() and nothing_left_but_exit(),
        exit_grace_s=plan.config.train_exit_grace,
    )
    if code != 0:
        problem = weights_failure(log_tail(log, 200).splitlines())
        if problem is not None:
            return WEIGHTS_UNAVAILABLE, problem
        return FAILED, f"lerobot-train exited with {code} ({_first_error_line(log)}); see {log}"
    checkpoints = cell.checkpoints()
    if not checkpoints or max(checkpoints) < final:
        return FAILED, f"lerobot-train finished without a step-{final} checkpoint; see {log}"
    return "", ""


def _nothing_left_but_exit(cell: Cell, final: int) -> bool:
    """Asked once lerobot-train has logged the end of training: whether its final checkpoint is the published
    one (`checkpoints/last`) and whole, and nothing it is set to do after that line could take long: a push
    to the Hub, or Weights & Biases uploading what is left of the run as the process exits."""
    from lerobot_dinov3.hub.checkpoint_check import checkpoint_problem

    last = cell.train_dir / "checkpoints" / "last"
    if not last.is_dir() or last.resolve().name != f"{final:06d}" or checkpoint_problem(last) is not None:
        return False
    config = json.loads((last / "pretrained_model" / "train_config.json").read_text())
    pushes = (config.get("policy") or {}).get("push_to_hub", False)
    return not pushes and not (config.get("wandb") or {}).get("enable", False)


def eval_cell(plan: Plan, cell: Cell, progress: Progress, env: dict) -> tuple[str, str]:
    from lerobot_dinov3.grid.logged_run import run_logged
    from lerobot_dinov3.grid.provenance import eval_provenance, write_provenance

    checkpoints = cell.checkpoints()
    for step in plan.eval_steps[cell.task]:
        if step not in checkpoints:
            return FAILED, f"checkpoint {step} is missing; cannot evaluate it"
        for split in plan.splits:
            out = cell.eval_dir(split, step)
            if (out / "eval_info.json").is_file():
                continue  # finished before: not redone
            if out.exists():
                shutil.rmtree(out)  # an evaluation that was interrupted
            log = cell.logs_dir / f"eval_{split}_step_{step:06d}.log"
            cell.set_status(RUNNING, f"evaluating {split} rows at step {step}")
            progress.note(f"{cell.name} eval {split} @{step}")
            cmd = eval_command(plan, cell, checkpoints[step], split, out)
            # Before the evaluation, so a folder with eval_info.json always has it (provenance.py).
            states = plan.datasets[cell.task].init_states
            write_provenance(out, eval_provenance(checkpoints[step], split, cmd, states))
            code = run_logged(cmd, log, env)
            if code != 0 or not (out / "eval_info.json").is_file():
                return (
                    FAILED,
                    f"lerobot-eval ({split}, step {step}) exited with {code} ({_first_error_line(log)}); see {log}",
                )
    return "", ""


def prune_training_state(cell: Cell) -> None:
    """Keep each non-final checkpoint's policy (evaluated, pushable) and its training_step.json; drop the
    rest of training_state/, which only a resume reads, and a resume only ever starts from the latest."""
    checkpoints = cell.checkpoints()
    for step, path in checkpoints.items():
        if step == max(checkpoints):
            continue
        for file in (path / "training_state").iterdir():
            if file.name != "training_step.json":
                file.unlink()


_STEP_FREE_SCHEDULES = ("constant", "constant_with_warmup")


def wants_more_steps(plan: Plan, cell: Cell) -> bool:
    """A finished cell asked for more steps than it has (it then trains on: `_extend_finished_cell`)."""
    done_steps = cell.status().get("steps") if cell.is_done() else None
    return done_steps is not None and done_steps < plan.steps[cell.task]


def _extend_finished_cell(plan: Plan, cell: Cell, progress: Progress) -> bool:
    """A finished cell asked for more steps than it has trains on from its last checkpoint (which keeps
    its optimizer state: pruning spares the last one), so a run can grow across sessions; its finished
    evaluations are kept. Asked for the same or fewer steps, it stays finished; it also stays finished, saying
    why, if its final checkpoint is gone or an evaluation planned up to that step has no checkpoint (checked
    before training, not after). Returns whether it reopened."""
    done_steps, asked = cell.status().get("steps"), plan.steps[cell.task]
    if not wants_more_steps(plan, cell):
        if done_steps is not None and done_steps > asked:
            progress.write(
                f"{cell.name}: finished earlier with {done_steps} steps (asked: {asked}); "
                f"delete {cell.dir} to run it again"
            )
        return False
    checkpoints = cell.checkpoints()
    if done_steps not in checkpoints:
        progress.write(
            f"{cell.name}: finished earlier with {done_steps} steps, but its step-{done_steps} checkpoint is gone, "
            f"so it cannot train on; delete {cell.dir} to run it again"
        )
        return False
    unsaved = [step for step in plan.eval_steps[cell.task] if step <= done_steps and step not in checkpoints]
    if unsaved:
        progress.write(
            f"{cell.name}: cannot train on to {asked}: evaluations are planned at steps {unsaved}, which it has no "
            f"checkpoints of (it has {sorted(checkpoints)}); choose --eval-every so they fall on those"
        )
        return False
    message = f"finished earlier with {done_steps} steps; training on to {asked} from its last checkpoint"
    progress.write(f"{cell.name}: {message}")
    schedule = _scheduler_name(cell)
    if schedule is not None and schedule not in _STEP_FREE_SCHEDULES:
        progress.write(
            f"{cell.name}: note: its learning-rate schedule ({schedule}) depends on the total steps; "
            f"resumed, it follows the {asked}-step schedule from step {done_steps}, so the rate "
            "jumps there (constant_with_warmup does not)"
        )
    tail = asked_decay_steps(plan.config.train_arg)
    if tail:
        progress.write(f"{cell.name}: the learning rate decays to zero over steps {max(0, asked - tail)}-{asked}")
    cell.reopen(message)
    return True


def _scheduler_name(cell: Cell) -> str | None:
    """The learning-rate schedule the cell's last checkpoint trained with: a diffusers schedule's name, or the
    type of any other (e.g. warmup_stable_decay)."""
    checkpoints = cell.checkpoints()
    config = checkpoints[max(checkpoints)] / "pretrained_model" / "train_config.json" if checkpoints else None
    try:
        scheduler = json.loads(config.read_text())["scheduler"] if config else None
        if scheduler is None:
            return None
        return scheduler["name"] if scheduler["type"] == "diffuser" else scheduler["type"]
    except (OSError, ValueError, KeyError, TypeError):
        return None


def run_cell(plan: Plan, cell: Cell, progress: Progress, env: dict) -> str:
    from lerobot_dinov3.grid.weights import pretrained_weights_problem

    if cell.is_done() and not _extend_finished_cell(plan, cell, progress):
        return "skipped"
    cell.dir.mkdir(parents=True, exist_ok=True)
    source = plan.pretrained[cell.encoder] if cell.regime != "scratch" else None
    if source is not None and not cell.checkpoints():
        progress.note(f"{cell.name} checking weights")
        problem = pretrained_weights_problem(cell.encoder, source)
        if problem:
            cell.set_status(WEIGHTS_UNAVAILABLE, problem, source=source)
            return WEIGHTS_UNAVAILABLE
    status, message = "", ""
    if plan.config.budget_min:
        from lerobot_dinov3.grid.budget import budgeted_plan

        plan, status, message = budgeted_plan(plan, cell, lambda p: train_cell(p, cell, progress, env), progress.write)
    if not status:
        status, message = train_cell(plan, cell, progress, env)
    if not status and plan.config.train_only:
        steps = plan.steps[cell.task]
        cell.set_status(PENDING, f"trained to step {steps}; not evaluated (--train-only)", trained_steps=steps)
        return TRAINED
    if not status:
        status, message = eval_cell(plan, cell, progress, env)
    if status:
        cell.set_status(status, message, **({"source": source} if source else {}))
        return status
    if plan.config.prune_training_state:
        prune_training_state(cell)
    ds = plan.datasets[cell.task]
    cell.mark_done(
        steps=plan.steps[cell.task],
        eval_steps=plan.eval_steps[cell.task],
        splits=plan.splits,
        episodes={s: plan.episodes[(cell.task, s)] for s in plan.splits},
        dataset=str(ds.root),
        dataset_episodes=ds.episodes,
        action_space=ds.action_mode,
        pretrained=source,
    )
    return DONE


def run_locked_cell(
    plan: Plan, cell: Cell, launcher: str = "local", job_id: str | None = None, progress: Progress | None = None
) -> str:
    """`run_cell` as the cell's only runner; 'busy' (and nothing touched) if another process runs it."""
    from lerobot_dinov3.grid.cell_lock import CellBusy, CellLock

    progress = progress or Progress(1, enabled=False)
    try:
        owner = {"launcher": launcher, **({"job_id": str(job_id)} if job_id else {})}
        with CellLock(cell.dir, **owner):
            return run_cell(plan, cell, progress, subprocess_environment())
    except CellBusy as busy:
        progress.write(f"{cell.name}: skipped: {busy}")
        return BUSY


def write_manifest(plan: Plan) -> None:
    """Record what was asked, merged with earlier calls, so the report can show cells not run yet."""
    manifest = read_manifest(plan.runs_dir)
    cells = {tuple(c) for c in manifest.get("cells", [])} | {c.key for c in plan.cells}
    runs = manifest.get("runs", [])
    runs.append(
        {
            "time": time.strftime("%Y-%m-%d %H:%M:%S"),
            "cells": [c.name for c in plan.cells],
            "steps": plan.steps,
            "eval_steps": plan.eval_steps,
            "splits": plan.splits,
            "episodes": {f"{t}/{s}": n for (t, s), n in plan.episodes.items()},
            "batch_size": plan.config.batch_size,
            "processes": plan.config.processes,
            "seeds": sorted({c.seed for c in plan.cells if c.seed is not None}) or None,
            "device": plan.config.device,
            "datasets": {t: str(d.root) for t, d in plan.datasets.items()},
            "pretrained": plan.pretrained,
        }
    )
    write_json_atomic(plan.runs_dir / GRID_MANIFEST, {"cells": sorted(cells), "runs": runs})
