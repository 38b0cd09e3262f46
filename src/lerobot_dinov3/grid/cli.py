"""`lerobot-dinov3 grid`: train and evaluate the study's task x encoder x regime grid with LeRobot's own tools.

Each cell runs the real console scripts as subprocesses, exactly what a user would type:

    lerobot-train --config_path=configs/<task>_<encoder>_<regime>.json --dataset.root=... --output_dir=CELL/train
    lerobot-eval  --policy.path=CELL/train/checkpoints/<N>/pretrained_model --seed=100000 ...   (test rows)
    lerobot-eval  ... --env.init_states_path=<dataset root> --seed=0 ...    (train rows; Push-T: --seed=0 alone)

so a grid result is a LeRobot result, not a re-implementation of one. Resumable at three levels:
a cell with done.json is skipped; an interrupted training resumes from its last complete checkpoint
(`lerobot-train --resume=true --config_path=<ckpt>/pretrained_model/train_config.json`); an evaluation
with eval_info.json is not redone. A frozen/finetune cell whose pretrained weights cannot be loaded is
recorded as `weights_unavailable` (status.json + the summary line); the grid moves on to the other cells and
exits non-zero, saying how to make the weights loadable. `--seeds 0,1,2` trains each cell once per seed, in
CELL/seed<k>/. Each evaluation leaves a provenance.json beside its eval_info.json (provenance.py).

Cells run one after another here (`--launcher local`), or each as its own submitit job on a SLURM cluster
or as concurrent local jobs (`--launcher slurm|submitit-local`, see jobs.py); each cell can train on
`--processes N` (accelerate launch, DDP). Whichever runs a cell holds its lock (cell_lock.py), so a cell is
never run twice at once. `--status RUNS_DIR` says where every cell stands (status.py).

The plan (cells, steps, command lines) is plan.py; running it is runner.py.

Extra lerobot-train / lerobot-eval flags go through verbatim: `--train-arg=--policy.down_dims=[64,128,256]`
`--eval-arg=--policy.num_inference_steps=10` (write them with `=`, since they start with dashes).
"""

from __future__ import annotations

import contextlib
from pathlib import Path

from lerobot_dinov3.atomic_output import sigterm_as_interrupt
from lerobot_dinov3.cli_args import add_repeatable
from lerobot_dinov3.extras import SIM_MODULES, require_extra
from lerobot_dinov3.grid import jobs as grid_jobs
from lerobot_dinov3.grid.cells import DONE, FAILED, NOT_RUN, WEIGHTS_UNAVAILABLE
from lerobot_dinov3.grid.config import GridConfig
from lerobot_dinov3.grid.plan import find_scripts, make_plan, print_plan, processes_note
from lerobot_dinov3.grid.runner import BUSY, TRAINED, Progress, run_locked_cell, write_manifest
from lerobot_dinov3.study import settings


def add_arguments(parser) -> None:
    """The grid's flags; the defaults are GridConfig's."""
    parser.add_argument(
        "--status",
        type=Path,
        metavar="RUNS_DIR",
        help="print every cell's state under RUNS_DIR (pending, running with its job, done, "
        "failed with the reason and log) and exit",
    )
    parser.add_argument("--tasks", default=",".join(GridConfig.tasks), help="comma list of %(default)s")
    parser.add_argument("--encoders", default=",".join(GridConfig.encoders), help="comma list (default %(default)s)")
    parser.add_argument(
        "--recipe",
        choices=settings.RECIPES,
        default=GridConfig.recipe,
        help="which configs the cells train with: `study` (the paper's appendix, configs/<task>_<encoder>_<regime>"
        ".json) or `cpu` (the CPU recipe from scratch, configs/cpu/<task>_<encoder>.json, its steps and "
        "checkpoint interval read from the file unless given); default %(default)s",
    )
    parser.add_argument(
        "--regimes", help=f"comma list (default {','.join(settings.REGIMES)}; with --recipe cpu only scratch)"
    )
    parser.add_argument("--out", type=Path, metavar="RUNS_DIR", help="where the cells are written (required)")
    add_repeatable(parser, "--dataset", "TASK=ROOT", "converted dataset of a task, e.g. lift=data/lift_ph_abs")
    parser.add_argument(
        "--datasets-dir",
        type=Path,
        metavar="DIR",
        help="directory holding one converted dataset per task, named after it (DIR/lift, ...)",
    )
    budget = parser.add_mutually_exclusive_group()
    budget.add_argument("--steps", type=int, help="training steps per cell (default: --epochs 100)")
    budget.add_argument(
        "--epochs", type=float, help=f"train this many epochs of each dataset (default {settings.EPOCHS})"
    )
    parser.add_argument(
        "--batch-size",
        type=int,
        default=GridConfig.batch_size,
        help="samples per optimizer step, over all --processes (default %(default)s: 16 x 2 accumulation)",
    )
    parser.add_argument(
        "--seeds",
        metavar="K,...",
        help="train each cell once per training seed (lerobot-train --seed=K), each in CELL/seed<K>/; "
        "default: once, with the config's seed, in CELL/",
    )
    parser.add_argument(
        "--budget-min",
        type=float,
        metavar="N",
        help="train each cell the most steps (at most --steps or the recipe's) whose training and evaluation fit "
        "N minutes on this machine, timed as it trains (grid/budget.py); recorded in the cell's budget.json",
    )
    parser.add_argument("--save-every", type=int, help="checkpoint interval in steps (default: a fifth of the steps)")
    parser.add_argument(
        "--eval-every",
        type=int,
        help="evaluate every N steps, a multiple of --save-every "
        "(default: every checkpoint); the final checkpoint is always evaluated",
    )
    parser.add_argument(
        "--eval-episodes", type=int, default=GridConfig.eval_episodes, help="test rollouts per checkpoint (default 50)"
    )
    parser.add_argument(
        "--train-episodes",
        type=int,
        help="train rollouts per checkpoint (default: robomimic --eval-episodes, at most one per stored initial "
        "state; Push-T 6, seeds 0..5, as Diffusion Policy)",
    )
    parser.add_argument(
        "--splits", default=",".join(GridConfig.splits), help="which rows to evaluate (default %(default)s)"
    )
    parser.add_argument(
        "--train-only",
        action="store_true",
        help="train each cell to --steps and evaluate nothing; the cell stays unfinished, and a later call "
        "without this flag (with the same or more --steps) trains on from there and evaluates",
    )
    parser.add_argument(
        "--eval-batch-size",
        type=int,
        default=GridConfig.eval_batch_size,
        help="parallel envs per lerobot-eval (0: auto)",
    )
    parser.add_argument("--device", help="--policy.device for training and evaluation (default: LeRobot's choice)")
    add_repeatable(
        parser,
        "--pretrained",
        "ENCODER=SOURCE",
        "pretrained weights for frozen/finetune cells: a Hub "
        "id or local directory (default: torchvision ImageNet-1k for resnet18, the gated facebook/dinov3 "
        "repo)",
    )
    add_repeatable(
        parser, "--train-arg", "FLAG", "extra lerobot-train flag, written with '=': --train-arg=--num_workers=8"
    )
    add_repeatable(parser, "--eval-arg", "FLAG", "extra lerobot-eval flag: --eval-arg=--policy.num_inference_steps=10")
    parser.add_argument(
        "--prune-training-state",
        action="store_true",
        help="when a cell is done, delete the optimizer/scheduler/RNG state of all but its final "
        "checkpoint (about 2/3 of each checkpoint; only the latest is ever resumed from)",
    )
    parser.add_argument(
        "--config-dir", type=Path, help="read the recipe's files from this directory instead (same file names)"
    )
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    parser.add_argument(
        "--processes",
        type=int,
        default=GridConfig.processes,
        help="train each cell on N processes (accelerate launch, DDP: one per GPU; gloo on CPU); each process "
        "takes --batch-size / N, so the steps and epochs are those of one process",
    )
    parser.add_argument(
        "--train-exit-grace",
        type=float,
        default=GridConfig.train_exit_grace,
        metavar="SECONDS",
        help="end a training command still running this long after its final checkpoint is written and it has "
        "logged the end of training (a DDP teardown that hangs would otherwise hold the cell, or a cluster job, "
        "forever); default %(default)g",
    )
    parser.add_argument(
        "--dry-run",
        action="store_true",
        help="print the plan and the first commands (with --launcher slurm, the sbatch script); run nothing",
    )
    grid_jobs.add_arguments(parser)


# ---- planning ------------------------------------------------------------------------------------------


def run(args) -> int:
    if args.status is not None:
        from lerobot_dinov3.grid.status import print_status

        return print_status(args.status.resolve())
    config = GridConfig.from_args(args)
    launcher = config.jobs.launcher
    require_extra("study", "the study grid", SIM_MODULES)
    if launcher != "local":
        require_extra("slurm", f"--launcher {launcher}")
    plan = make_plan(config)
    plan.scripts = find_scripts(config)
    if args.dry_run:
        print_plan(plan)
        if launcher == "slurm":
            print(f"\n# the sbatch script submitit writes for each cell ({plan.cells[0].name} shown):")
            print(grid_jobs.sbatch_script(plan))
        return 0

    note = processes_note(plan)
    if note:
        print(note, flush=True)
    plan.runs_dir.mkdir(parents=True, exist_ok=True)
    write_manifest(plan)
    # A SIGTERM (e.g. a job scheduler) unwinds like Ctrl-C: the running child is terminated, and the
    # next call resumes from the last checkpoint.
    progress = Progress(len(plan.cells), enabled=not args.no_progress)
    outcomes: dict[str, list[str]] = {}
    with sigterm_as_interrupt(), contextlib.closing(progress):
        if launcher != "local":
            jobs = grid_jobs.submit(plan, progress.write)
            if launcher == "slurm" and not config.jobs.wait:
                progress.close()
                print(
                    f"grid: {len(jobs)} job(s) submitted; where they stand: lerobot-dinov3 grid --status "
                    f"{plan.runs_dir}"
                )
                return 0
            if progress.bar is not None:
                progress.bar.reset(total=len(jobs))  # the bar counts this call's jobs
            grid_jobs.wait(jobs, progress, cancel_on_interrupt=launcher == "submitit-local")
            for cell in plan.cells:
                outcome = cell.status().get("status", NOT_RUN) if cell.name in jobs else "skipped"
                outcomes.setdefault(outcome, []).append(cell.name)
        else:
            for cell in plan.cells:
                outcome = run_locked_cell(plan, cell, "local", progress=progress)
                outcomes.setdefault(outcome, []).append(cell.name)
                message = cell.status().get("message", "") if outcome in (FAILED, WEIGHTS_UNAVAILABLE) else ""
                progress.write(f"{cell.name}: {outcome}" + (f": {message}" if message else ""))
                progress.advance()
    order = (DONE, TRAINED, "skipped", BUSY, WEIGHTS_UNAVAILABLE, FAILED)
    parts = [f"{len(v)} {k.replace('_', ' ')}" for k in order for v in [outcomes.get(k)] if v]
    parts += [f"{len(v)} {k}" for k, v in outcomes.items() if k not in order]
    print(
        f"grid: {len(plan.cells)} cells: {', '.join(parts)}. Results in {plan.runs_dir}; "
        f"tables: lerobot-dinov3 report {plan.runs_dir}"
    )
    for key in (WEIGHTS_UNAVAILABLE, FAILED):
        if outcomes.get(key):
            print(f"grid: {key.replace('_', ' ')}: {', '.join(outcomes[key])} (reason in each cell's status.json)")
    if outcomes.get(WEIGHTS_UNAVAILABLE):
        print(weights_fix(plan, outcomes[WEIGHTS_UNAVAILABLE]))
    unfinished = set(outcomes) - {DONE, TRAINED, "skipped"}
    return 1 if unfinished else 0


def weights_fix(plan, names: list[str]) -> str:
    """How to make the pretrained weights of the `weights_unavailable` cells loadable, then run the grid again."""
    encoders = sorted({cell.encoder for cell in plan.cells if cell.name in names})
    sources = ", ".join(f"{e}: {plan.pretrained[e]}" for e in encoders)
    return (
        f"grid: the pretrained weights of those cells did not load ({sources}). For the gated DINOv3 repo, accept "
        "its licence on its Hub page and log in (`hf auth login`, or set HF_TOKEN); offline, or for other weights, "
        "pass a local copy with --pretrained ENCODER=DIR. Then run the same grid command again: finished cells "
        "are skipped"
    )
