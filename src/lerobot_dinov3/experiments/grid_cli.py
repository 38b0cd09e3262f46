"""`lerobot-dinov3 grid`: train and evaluate the study's task x encoder x regime grid with LeRobot's own tools.

Each cell runs the real console scripts as subprocesses, exactly what a user would type:

    lerobot-train --config_path=configs/<task>_<encoder>_<regime>.json --dataset.root=... --output_dir=CELL/train
    lerobot-eval  --policy.path=CELL/train/checkpoints/<N>/pretrained_model --seed=100000 ...   (test rows)
    lerobot-eval  ... --env.init_states_path=<dataset root> --seed=0 ...                        (train rows)

so a grid result is a LeRobot result, not a re-implementation of one. Resumable at three levels:
a cell with done.json is skipped; an interrupted training resumes from its last complete checkpoint
(`lerobot-train --resume=true --config_path=<ckpt>/pretrained_model/train_config.json`); an evaluation
with eval_info.json is not redone. A frozen/finetune cell whose pretrained weights cannot be loaded is
recorded as `weights_unavailable` (status.json + the summary line), and the grid moves on.

Cells run one after another here (`--launcher local`), or each as its own submitit job on a SLURM cluster
or as concurrent local jobs (`--launcher slurm|submitit-local`, see grid_jobs.py); each cell can train on
`--processes N` (accelerate launch, DDP). Whichever runs a cell holds its lock (cell_lock.py), so a cell is
never run twice at once. `--status RUNS_DIR` says where every cell stands (grid_status.py).

Extra lerobot-train / lerobot-eval flags go through verbatim: `--train-arg=--policy.down_dims=[64,128,256]`
`--eval-arg=--policy.num_inference_steps=10` (write them with `=`, since they start with dashes).
"""

from __future__ import annotations

import json
import math
import os
import re
import shutil
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

from lerobot_dinov3.errors import UserError
from lerobot_dinov3.experiments import cells as C
from lerobot_dinov3.experiments import study

_STEP = re.compile(r"\bstep:(\d+)\b")


def add_arguments(parser) -> None:
    from lerobot_dinov3.experiments import grid_jobs

    parser.add_argument("--status", type=Path, metavar="RUNS_DIR",
                        help="print every cell's state under RUNS_DIR (pending, running with its job, done, "
                        "failed with the reason and log) and exit")  # fmt: skip
    parser.add_argument("--tasks", default=",".join(study.TASKS), help="comma list of %(default)s")
    parser.add_argument("--encoders", default="dinov3_vits16,resnet18", help="comma list (default %(default)s)")
    parser.add_argument("--regimes", default=",".join(study.REGIMES), help="comma list (default %(default)s)")
    parser.add_argument("--out", type=Path, metavar="RUNS_DIR", help="where the cells are written (required)")
    parser.add_argument(
        "--dataset",
        action="append",
        default=[],
        metavar="TASK=ROOT",
        help="converted dataset of a task (repeatable), e.g. lift=data/lift_ph_abs",
    )
    parser.add_argument(
        "--datasets-dir",
        type=Path,
        metavar="DIR",
        help="directory holding one converted dataset per task, named after it (DIR/lift, ...)",
    )
    budget = parser.add_mutually_exclusive_group()
    budget.add_argument("--steps", type=int, help="training steps per cell (default: --epochs 100)")
    budget.add_argument("--epochs", type=float, help=f"train this many epochs of each dataset (default {study.EPOCHS})")
    parser.add_argument(
        "--batch-size", type=int, default=study.BATCH_SIZE, help="default %(default)s (16 x 2 accumulation)"
    )
    parser.add_argument("--save-every", type=int, help="checkpoint interval in steps (default: a fifth of the steps)")
    parser.add_argument("--eval-every", type=int, help="evaluate every N steps, a multiple of --save-every "
                        "(default: every checkpoint); the final checkpoint is always evaluated")  # fmt: skip
    parser.add_argument("--eval-episodes", type=int, default=50, help="test rollouts per checkpoint (default 50)")
    parser.add_argument("--train-episodes", type=int,
                        help="train rollouts per checkpoint (default: --eval-episodes, at most one per stored "
                        "initial state)")  # fmt: skip
    parser.add_argument("--splits", default="test,train", help="which rows to evaluate (default %(default)s)")
    parser.add_argument("--eval-batch-size", type=int, default=0, help="parallel envs per lerobot-eval (0: auto)")
    parser.add_argument("--device", help="--policy.device for training and evaluation (default: LeRobot's choice)")
    parser.add_argument("--pretrained", action="append", default=[], metavar="ENCODER=SOURCE",
                        help="pretrained weights for frozen/finetune cells: a Hub id or local directory "
                        "(default: torchvision ImageNet-1k for resnet18, the gated facebook/dinov3 repo)")  # fmt: skip
    parser.add_argument(
        "--train-arg",
        action="append",
        default=[],
        metavar="FLAG",
        help="extra lerobot-train flag, written with '=': --train-arg=--num_workers=8 (repeatable)",
    )
    parser.add_argument(
        "--eval-arg",
        action="append",
        default=[],
        metavar="FLAG",
        help="extra lerobot-eval flag: --eval-arg=--policy.num_inference_steps=10 (repeatable)",
    )
    parser.add_argument("--prune-training-state", action="store_true",
                        help="when a cell is done, delete the optimizer/scheduler/RNG state of all but its final "
                        "checkpoint (about 2/3 of each checkpoint; only the latest is ever resumed from)")  # fmt: skip
    parser.add_argument("--config-dir", type=Path, help="use these <task>_<encoder>_<regime>.json files instead")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    parser.add_argument("--processes", type=int, default=1,
                        help="train each cell on N processes (accelerate launch, DDP: one per GPU; gloo on CPU); "
                        "the batch size is per process")  # fmt: skip
    parser.add_argument("--dry-run", action="store_true",
                        help="print the plan and the first commands (with --launcher slurm, the sbatch script); "
                        "run nothing")  # fmt: skip
    grid_jobs.add_arguments(parser)


# ---- planning ------------------------------------------------------------------------------------------


def _comma_list(value: str, valid, what: str) -> list[str]:
    items = [v.strip() for v in value.split(",") if v.strip()]
    unknown = [v for v in items if v not in valid]
    if not items or unknown:
        raise UserError(f"unknown {what} {', '.join(unknown) or repr(value)}; valid: {', '.join(valid)}")
    return list(dict.fromkeys(items))


def _pairs(values: list[str], valid, what: str) -> dict[str, str]:
    out = {}
    for value in values:
        key, sep, rest = value.partition("=")
        if not sep or not rest:
            raise UserError(f"--{what} expects KEY=VALUE, got {value!r}")
        if key not in valid:
            raise UserError(f"--{what} {value!r}: unknown {key!r}; valid: {', '.join(valid)}")
        out[key] = rest
    return out


@dataclass
class DatasetInfo:
    task: str
    root: Path
    episodes: int
    frames: int
    action_space: str | None  # robomimic: delta/abs from the action dimension
    init_states: int  # stored initial states (0 if none)

    @property
    def repo_id(self) -> str:
        return f"local/{self.root.name}"


# Flattened MuJoCo state sizes (time, qpos, qvel) per robomimic task, and Push-T's 5-d state: a dataset
# given for the wrong task is caught here instead of in the simulator hours later.
_STATE_SIZES = {"lift": 32, "can": 71, "square": 45, "pusht": 5}


def inspect_dataset(task: str, root: Path, need_init_states: bool) -> DatasetInfo:
    from lerobot_dinov3 import features as F

    info_path = root / "meta" / "info.json"
    if not info_path.is_file():
        raise UserError(f"{task}: {root} is not a converted LeRobot dataset (no meta/info.json); "
                        f"convert one with `lerobot-dinov3 convert`")  # fmt: skip
    info = json.loads(info_path.read_text())
    features = info.get("features", {})
    spec = study.TASKS[task]
    images = [F.PUSHT_IMAGE_KEY] if spec.env_type == "pusht_dp" else list(F.ROBOMIMIC_CAMERAS.values())
    missing = [k for k in images if k not in features]
    if missing:
        raise UserError(f"{task}: dataset {root} lacks {', '.join(missing)}; is it a {task} dataset?")
    action_space = None
    action_dim = int(features.get(F.ACTION_KEY, {}).get("shape", [0])[0])
    if spec.env_type == "robomimic":
        by_dim = {d: name for name, d in F.ROBOMIMIC_ACTION_DIMS.items()}
        if action_dim not in by_dim:
            raise UserError(f"{task}: dataset {root} has {action_dim}-d actions; expected 7 (delta) or 10 (abs)")
        action_space = by_dim[action_dim]
    n_states = 0
    states_path = root / "meta" / "init_states.npz"
    if states_path.is_file():
        from lerobot_dinov3.envs.init_states import load_init_states

        _, states = load_init_states(states_path)
        n_states = len(states)
        if states[0].shape[0] != _STATE_SIZES[task]:
            raise UserError(f"{task}: {states_path} holds {states[0].shape[0]}-value states, but {task} states "
                            f"have {_STATE_SIZES[task]}; is it a {task} dataset?")  # fmt: skip
    elif need_init_states:
        raise UserError(f"{task}: {root} has no meta/init_states.npz, needed for the train rows (rollouts from "
                        "the dataset's initial states); re-convert it with `lerobot-dinov3 convert`, or pass "
                        "--splits test")  # fmt: skip
    return DatasetInfo(task, root, int(info["total_episodes"]), int(info["total_frames"]), action_space, n_states)


@dataclass
class Plan:
    runs_dir: Path
    cells: list[C.Cell]
    datasets: dict[str, DatasetInfo]
    steps: dict[str, int]
    save_every: dict[str, int]
    eval_steps: dict[str, list[int]]
    splits: list[str]
    episodes: dict[tuple[str, str], int]  # (task, split) -> rollouts per checkpoint
    pretrained: dict[str, str]
    args: object
    config_dir: Path
    scripts: dict[str, str] = field(default_factory=dict)


def _script(name: str) -> str:
    beside = Path(sys.executable).parent / name
    if beside.exists():
        return str(beside)
    found = shutil.which(name)
    if not found:
        raise UserError(f"{name} not found; install LeRobot 0.6.1 in this environment")
    return found


def find_scripts(args) -> dict[str, str]:
    names = ("lerobot-train", "lerobot-eval") + (("accelerate",) if args.processes > 1 else ())
    return {name: _script(name) for name in names}


def make_plan(args) -> Plan:
    from lerobot_dinov3.experiments.write_configs import CONFIG_DIR

    if args.out is None:
        raise UserError("--out RUNS_DIR is required (or --status RUNS_DIR to see where a grid stands)")
    if args.processes < 1:
        raise UserError(f"--processes must be positive, got {args.processes}")

    tasks = _comma_list(args.tasks, list(study.TASKS), "task")
    encoders = _comma_list(args.encoders, study.ENCODERS, "encoder")
    regimes = _comma_list(args.regimes, study.REGIMES, "regime")
    splits = _comma_list(args.splits, study.SPLITS, "split")
    pretrained = {**study.PRETRAINED_SOURCES, **_pairs(args.pretrained, study.ENCODERS, "pretrained")}
    for name, value in (("steps", args.steps), ("epochs", args.epochs), ("save-every", args.save_every),
                        ("eval-every", args.eval_every), ("eval-episodes", args.eval_episodes),
                        ("train-episodes", args.train_episodes), ("batch-size", args.batch_size)):  # fmt: skip
        if value is not None and value <= 0:
            raise UserError(f"--{name} must be positive, got {value}")
    if args.eval_batch_size < 0:
        raise UserError(f"--eval-batch-size must be >= 0, got {args.eval_batch_size}")

    given = _pairs(args.dataset, list(study.TASKS), "dataset")
    roots: dict[str, Path] = {t: Path(r).expanduser() for t, r in given.items() if t in tasks}
    for task in tasks:
        if task not in roots and args.datasets_dir is not None and (args.datasets_dir / task).is_dir():
            roots[task] = args.datasets_dir / task
    missing = [t for t in tasks if t not in roots]
    if missing:
        where = f" (looked for {', '.join(str(args.datasets_dir / t) for t in missing)})" if args.datasets_dir else ""
        raise UserError(f"no dataset for {', '.join(missing)}{where}; pass --dataset TASK=ROOT or --datasets-dir DIR")
    datasets = {t: inspect_dataset(t, roots[t].resolve(), "train" in splits) for t in tasks}

    steps, save_every, eval_steps, episodes = {}, {}, {}, {}
    for task in tasks:
        ds = datasets[task]
        n = args.steps or study.steps_for_epochs(args.epochs or study.EPOCHS, ds.episodes, ds.frames, args.batch_size)
        save = args.save_every or max(1, math.ceil(n * study.CHECKPOINT_EVERY_EPOCHS / study.EPOCHS))
        every = args.eval_every or save
        if every % save:
            raise UserError(f"--eval-every ({every}) must be a multiple of --save-every ({save}): only saved "
                            "checkpoints can be evaluated")  # fmt: skip
        steps[task], save_every[task] = n, save
        eval_steps[task] = sorted({s for s in range(every, n + 1, every)} | {n})
        episodes[(task, "test")] = args.eval_episodes
        # One rollout per stored initial state at most: more would repeat the same starts.
        wanted = args.train_episodes or args.eval_episodes
        episodes[(task, "train")] = min(wanted, ds.init_states) if ds.init_states else wanted

    config_dir = (args.config_dir or CONFIG_DIR).resolve()
    for task in tasks:
        for encoder in encoders:
            for regime in regimes:
                path = config_dir / study.config_name(task, encoder, regime)
                if not path.is_file():
                    raise UserError(f"config {path} not found")
    runs_dir = args.out.resolve()
    cells = [C.Cell(runs_dir, t, e, r) for t in tasks for e in encoders for r in regimes]
    return Plan(runs_dir, cells, datasets, steps, save_every, eval_steps, splits, episodes, pretrained, args,
                config_dir)  # fmt: skip


# ---- commands ------------------------------------------------------------------------------------------


def launcher_prefix(plan: Plan) -> list[str]:
    """lerobot-train itself, or `accelerate launch` of it on --processes N processes (LeRobot's multi-GPU way;
    its torchrun launcher also starts N CPU processes over gloo where there is no GPU). Each launch gets a free
    rendezvous port: two cells on one machine (submitit-local, or two SLURM jobs sharing a node) would both
    take torchrun's default 29500, and the second would fail with EADDRINUSE."""
    processes = plan.args.processes
    if processes == 1:
        return [plan.scripts["lerobot-train"]]
    return [plan.scripts["accelerate"], "launch", "--multi_gpu", f"--num_processes={processes}", "--num_machines=1",
            f"--main_process_port={_free_port()}", "--mixed_precision=no", "--dynamo_backend=no",
            plan.scripts["lerobot-train"]]  # fmt: skip


def _free_port() -> int:
    import socket

    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


def train_command(plan: Plan, cell: C.Cell, resume_from: Path | None) -> list[str]:
    ds = plan.datasets[cell.task]
    cmd = launcher_prefix(plan)
    if resume_from is not None:
        # Everything else (policy, batch, extra flags) comes back from the checkpoint's own config; paths
        # are passed again in case RUNS_DIR or the dataset moved since, and the budget in case it grew.
        return cmd + ["--resume=true", f"--config_path={resume_from / 'pretrained_model' / 'train_config.json'}",
                      f"--output_dir={cell.train_dir}", f"--dataset.root={ds.root}",
                      f"--steps={plan.steps[cell.task]}", f"--save_freq={plan.save_every[cell.task]}"]  # fmt: skip
    cmd += [
        f"--config_path={plan.config_dir / study.config_name(cell.task, cell.encoder, cell.regime)}",
        f"--dataset.root={ds.root}",
        f"--dataset.repo_id={ds.repo_id}",
        f"--output_dir={cell.train_dir}",
        f"--job_name={cell.task}_{cell.encoder}_{cell.regime}",
        f"--steps={plan.steps[cell.task]}",
        f"--save_freq={plan.save_every[cell.task]}",
        f"--batch_size={plan.args.batch_size}",
    ]
    if ds.action_space is not None:
        cmd.append(f"--env.action_space={ds.action_space}")
    if cell.regime != "scratch":
        cmd.append(f"--policy.pretrained_encoder={plan.pretrained[cell.encoder]}")
    if plan.args.device:
        cmd.append(f"--policy.device={plan.args.device}")
    return cmd + list(plan.args.train_arg)


def eval_command(plan: Plan, cell: C.Cell, checkpoint: Path, split: str, out: Path) -> list[str]:
    ds = plan.datasets[cell.task]
    spec = study.TASKS[cell.task]
    cmd = [
        plan.scripts["lerobot-eval"],
        f"--policy.path={checkpoint / 'pretrained_model'}",
        f"--env.type={spec.env_type}",
    ]
    if spec.env_task is not None:
        cmd.append(f"--env.task={spec.env_task}")
    if ds.action_space is not None:
        cmd.append(f"--env.action_space={ds.action_space}")
    if split == "test":
        cmd.append(f"--seed={study.TEST_START_SEED}")
    else:
        cmd += [f"--seed={study.TRAIN_START_SEED}", f"--env.init_states_path={ds.root}"]
    n = plan.episodes[(cell.task, split)]
    cmd += [f"--eval.n_episodes={n}", f"--output_dir={out}"]
    if plan.args.eval_batch_size:
        cmd.append(f"--eval.batch_size={min(plan.args.eval_batch_size, n)}")
    if plan.args.device:
        cmd.append(f"--policy.device={plan.args.device}")
    return cmd + list(plan.args.eval_arg)


def subprocess_environment() -> dict[str, str]:
    env = dict(os.environ)
    env.setdefault("TOKENIZERS_PARALLELISM", "false")
    env["PYTHONUNBUFFERED"] = "1"  # lines reach the cell log as they are printed
    return env


# ---- running -------------------------------------------------------------------------------------------


class _Progress:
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


def _first_error_line(log: Path, markers: tuple[str, ...] = ("Error", "error:")) -> str:
    from lerobot_dinov3.experiments.logged_run import log_tail

    lines = [ln.strip() for ln in log_tail(log, 200).splitlines() if ln.strip() and not ln.startswith("=====")]
    hits = [ln for ln in lines if any(m in ln for m in markers)]
    return (hits[-1] if hits else (lines[-1] if lines else ""))[:500]


def resume_point(cell: C.Cell, say) -> Path | None:
    """The newest complete checkpoint whose files all load. A newer one that does not (torn by a kill
    mid-save, or damaged since) is deleted and `checkpoints/last` pointed at the one before, which the
    resumed run then continues from."""
    from lerobot_dinov3.experiments.checkpoint_check import checkpoint_problem

    checkpoints = cell.checkpoints()
    while checkpoints:
        step = max(checkpoints)
        problem = checkpoint_problem(checkpoints[step])
        if problem is None:
            return checkpoints[step]
        say(f"{cell.name}: checkpoint {step} is damaged ({problem}); resuming from the one before")
        shutil.rmtree(checkpoints.pop(step))
        last = cell.train_dir / "checkpoints" / "last"
        last.unlink()
        if checkpoints:
            last.symlink_to(checkpoints[max(checkpoints)].name)
    return None


def train_cell(plan: Plan, cell: C.Cell, progress: _Progress, env: dict) -> tuple[str, str]:
    """Bring the cell's training to its final step. Returns (status, message); status '' means trained."""
    from lerobot_dinov3.experiments.logged_run import log_tail, run_logged
    from lerobot_dinov3.experiments.weights import weights_failure

    final = plan.steps[cell.task]
    checkpoints = cell.checkpoints()
    if checkpoints and max(checkpoints) >= final:
        return "", ""
    log = cell.logs_dir / "train.log"
    resume_from = resume_point(cell, progress.write)
    if resume_from is None and cell.train_dir.exists():
        shutil.rmtree(cell.train_dir)  # killed before its first checkpoint: lerobot-train wants a fresh dir
    for partial in cell.partial_checkpoints():
        shutil.rmtree(partial)  # half-written by a killed run; lerobot-train writes it again
    cmd = train_command(plan, cell, resume_from)
    if resume_from is not None:
        with log.open("a") as f:
            f.write(f"\n===== grid: resuming from checkpoint {resume_from.name} (step {int(resume_from.name)})\n")
        progress.write(f"{cell.name}: resuming training from step {int(resume_from.name)}")
    cell.set_status(C.RUNNING, f"training to step {final}")

    def on_line(line: str) -> None:
        match = _STEP.search(line)
        if match:
            progress.note(f"{cell.name} train {match[1]}/{final}")

    progress.note(f"{cell.name} train")
    code = run_logged(cmd, log, env, on_line)
    if code != 0:
        problem = weights_failure(log_tail(log, 200).splitlines())
        if problem is not None:
            return C.WEIGHTS_UNAVAILABLE, problem
        return C.FAILED, f"lerobot-train exited with {code} ({_first_error_line(log)}); see {log}"
    checkpoints = cell.checkpoints()
    if not checkpoints or max(checkpoints) < final:
        return C.FAILED, f"lerobot-train finished without a step-{final} checkpoint; see {log}"
    return "", ""


def eval_cell(plan: Plan, cell: C.Cell, progress: _Progress, env: dict) -> tuple[str, str]:
    from lerobot_dinov3.experiments.logged_run import run_logged

    checkpoints = cell.checkpoints()
    for step in plan.eval_steps[cell.task]:
        if step not in checkpoints:
            return C.FAILED, f"checkpoint {step} is missing; cannot evaluate it"
        for split in plan.splits:
            out = cell.eval_dir(split, step)
            if (out / "eval_info.json").is_file():
                continue  # finished before: not redone
            if out.exists():
                shutil.rmtree(out)  # an evaluation that was interrupted
            log = cell.logs_dir / f"eval_{split}_step_{step:06d}.log"
            cell.set_status(C.RUNNING, f"evaluating {split} rows at step {step}")
            progress.note(f"{cell.name} eval {split} @{step}")
            code = run_logged(eval_command(plan, cell, checkpoints[step], split, out), log, env)
            if code != 0 or not (out / "eval_info.json").is_file():
                return (
                    C.FAILED,
                    f"lerobot-eval ({split}, step {step}) exited with {code} ({_first_error_line(log)}); see {log}",
                )
    return "", ""


def prune_training_state(cell: C.Cell) -> None:
    """Keep each non-final checkpoint's policy (evaluated, pushable) and its training_step.json; drop the
    rest of training_state/, which only a resume reads, and a resume only ever starts from the latest."""
    checkpoints = cell.checkpoints()
    for step, path in checkpoints.items():
        if step == max(checkpoints):
            continue
        for file in (path / "training_state").iterdir():
            if file.name != "training_step.json":
                file.unlink()


def run_cell(plan: Plan, cell: C.Cell, progress: _Progress, env: dict) -> str:
    from lerobot_dinov3.experiments.weights import pretrained_weights_problem

    if cell.is_done():
        done_steps = cell.status().get("steps")
        if done_steps is not None and done_steps != plan.steps[cell.task]:
            progress.write(f"{cell.name}: finished earlier with {done_steps} steps (asked: {plan.steps[cell.task]}); "
                           f"delete {cell.dir} to run it again")  # fmt: skip
        return "skipped"
    cell.dir.mkdir(parents=True, exist_ok=True)
    source = plan.pretrained[cell.encoder] if cell.regime != "scratch" else None
    if source is not None and not cell.checkpoints():
        progress.note(f"{cell.name} checking weights")
        problem = pretrained_weights_problem(cell.encoder, source)
        if problem:
            cell.set_status(C.WEIGHTS_UNAVAILABLE, problem, source=source)
            return C.WEIGHTS_UNAVAILABLE
    status, message = train_cell(plan, cell, progress, env)
    if not status:
        status, message = eval_cell(plan, cell, progress, env)
    if status:
        cell.set_status(status, message, **({"source": source} if source else {}))
        return status
    if plan.args.prune_training_state:
        prune_training_state(cell)
    ds = plan.datasets[cell.task]
    cell.mark_done(
        steps=plan.steps[cell.task], eval_steps=plan.eval_steps[cell.task], splits=plan.splits,
        episodes={s: plan.episodes[(cell.task, s)] for s in plan.splits}, dataset=str(ds.root),
        dataset_episodes=ds.episodes, action_space=ds.action_space, pretrained=source,
    )  # fmt: skip
    return C.DONE


def run_locked_cell(
    plan: Plan, cell: C.Cell, launcher: str = "local", job_id: str | None = None, progress: _Progress | None = None
) -> str:
    """`run_cell` as the cell's only runner; 'busy' (and nothing touched) if another process runs it."""
    from lerobot_dinov3.experiments.cell_lock import CellBusy
    from lerobot_dinov3.experiments.grid_jobs import cell_lock

    progress = progress or _Progress(1, enabled=False)
    try:
        with cell_lock(cell, launcher, job_id):
            return run_cell(plan, cell, progress, subprocess_environment())
    except CellBusy as busy:
        progress.write(f"{cell.name}: skipped: {busy}")
        return BUSY


BUSY = "busy"


def write_manifest(plan: Plan) -> None:
    """Record what was asked, merged with earlier calls, so the report can show cells not run yet."""
    manifest = C.read_manifest(plan.runs_dir)
    cells = {tuple(c) for c in manifest.get("cells", [])} | {(c.task, c.encoder, c.regime) for c in plan.cells}
    runs = manifest.get("runs", [])
    runs.append({
        "time": time.strftime("%Y-%m-%d %H:%M:%S"),
        "cells": [c.name for c in plan.cells],
        "steps": plan.steps, "eval_steps": plan.eval_steps, "splits": plan.splits,
        "episodes": {f"{t}/{s}": n for (t, s), n in plan.episodes.items()},
        "batch_size": plan.args.batch_size, "device": plan.args.device,
        "datasets": {t: str(d.root) for t, d in plan.datasets.items()},
        "pretrained": plan.pretrained,
    })  # fmt: skip
    C.write_json_atomic(plan.runs_dir / C.GRID_MANIFEST, {"cells": sorted(cells), "runs": runs})


def _interrupt(signum, frame):
    raise KeyboardInterrupt


def run(args) -> int:
    import signal

    from lerobot_dinov3.experiments import grid_jobs

    if args.status is not None:
        from lerobot_dinov3.experiments.grid_status import print_status

        return print_status(args.status.resolve())
    grid_jobs.check_arguments(args)
    plan = make_plan(args)
    plan.scripts = find_scripts(args)
    if args.dry_run:
        print_plan(plan)
        if args.launcher == "slurm":
            print(f"\n# the sbatch script submitit writes for each cell ({plan.cells[0].name} shown):")
            print(grid_jobs.sbatch_script(plan, args))
        return 0

    plan.runs_dir.mkdir(parents=True, exist_ok=True)
    write_manifest(plan)
    # A SIGTERM (e.g. a job scheduler) unwinds like Ctrl-C: the running child is terminated, and the
    # next call resumes from the last checkpoint.
    previous_handler = signal.signal(signal.SIGTERM, _interrupt)
    progress = _Progress(len(plan.cells), enabled=not args.no_progress)
    outcomes: dict[str, list[str]] = {}
    try:
        if args.launcher != "local":
            jobs = grid_jobs.submit(plan, args, progress.write)
            if args.launcher == "slurm" and not args.wait:
                progress.close()
                print(f"grid: {len(jobs)} job(s) submitted; where they stand: lerobot-dinov3 grid --status "
                      f"{plan.runs_dir}")  # fmt: skip
                return 0
            if progress.bar is not None:
                progress.bar.reset(total=len(jobs))  # the bar counts this call's jobs
            grid_jobs.wait(jobs, progress, cancel_on_interrupt=args.launcher == "submitit-local")
            for cell in plan.cells:
                outcome = cell.status().get("status", C.NOT_RUN) if cell.name in jobs else "skipped"
                outcomes.setdefault(outcome, []).append(cell.name)
        else:
            for cell in plan.cells:
                outcome = run_locked_cell(plan, cell, "local", progress=progress)
                outcomes.setdefault(outcome, []).append(cell.name)
                message = cell.status().get("message", "") if outcome in (C.FAILED, C.WEIGHTS_UNAVAILABLE) else ""
                progress.write(f"{cell.name}: {outcome}" + (f": {message}" if message else ""))
                progress.advance()
    finally:
        progress.close()
        signal.signal(signal.SIGTERM, previous_handler)
    order = (C.DONE, "skipped", BUSY, C.WEIGHTS_UNAVAILABLE, C.FAILED)
    parts = [f"{len(v)} {k.replace('_', ' ')}" for k in order for v in [outcomes.get(k)] if v]
    parts += [f"{len(v)} {k}" for k, v in outcomes.items() if k not in order]
    print(f"grid: {len(plan.cells)} cells: {', '.join(parts)}. Results in {plan.runs_dir}; "
          f"tables: lerobot-dinov3 report {plan.runs_dir}")  # fmt: skip
    for key in (C.WEIGHTS_UNAVAILABLE, C.FAILED):
        if outcomes.get(key):
            print(f"grid: {key.replace('_', ' ')}: {', '.join(outcomes[key])} (reason in each cell's status.json)")
    unfinished = set(outcomes) - {C.DONE, "skipped", C.WEIGHTS_UNAVAILABLE}
    return 1 if unfinished else 0


def print_plan(plan: Plan) -> None:
    import shlex

    for task, ds in plan.datasets.items():
        print(f"{task}: {ds.root} ({ds.episodes} episodes, {ds.frames} frames, actions {ds.action_space or '-'}, "
              f"{ds.init_states} initial states) -> {plan.steps[task]} steps, checkpoints every "
              f"{plan.save_every[task]}, evaluated at {plan.eval_steps[task]}")  # fmt: skip
    for cell in plan.cells:
        state = "done, skipped" if cell.is_done() else cell.status()["status"]
        print(f"{cell.name}: {state}")
    first = plan.cells[0]
    print("$ " + shlex.join(train_command(plan, first, None)))
    print("$ " + shlex.join(eval_command(plan, first, first.train_dir / "checkpoints" / "<step>", "test",
                                         first.eval_dir("test", plan.steps[first.task]))))  # fmt: skip
