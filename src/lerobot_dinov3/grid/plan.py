"""The grid as a plan: which cells, how many steps, which checkpoints are evaluated, and the exact
lerobot-train / lerobot-eval command lines. Nothing here starts a process or writes a file; the runner
(runner.py) executes a plan, on this machine or as cluster jobs (jobs.py).
"""

from __future__ import annotations

import json
import math
import shutil
import sys
from dataclasses import dataclass, field
from pathlib import Path

from lerobot_dinov3.errors import UserError
from lerobot_dinov3.grid.cells import Cell
from lerobot_dinov3.grid.config import GridConfig
from lerobot_dinov3.study import settings


@dataclass
class DatasetInfo:
    task: str
    root: Path
    episodes: int
    frames: int
    action_mode: str | None  # robomimic: delta/abs from the action dimension
    init_states: int  # stored initial states (0 if none)

    @property
    def repo_id(self) -> str:
        return f"local/{self.root.name}"


def inspect_dataset(task: str, root: Path, need_init_states: bool) -> DatasetInfo:
    from lerobot_dinov3 import features as layout

    info_path = root / "meta" / "info.json"
    if not info_path.is_file():
        raise UserError(
            f"{task}: {root} is not a converted LeRobot dataset (no meta/info.json); "
            f"convert one with `lerobot-dinov3 convert`"
        )
    info = json.loads(info_path.read_text())
    features = info.get("features", {})
    spec = settings.TASKS[task]
    images = [layout.PUSHT_IMAGE_KEY] if spec.env_type == "pusht_dp" else list(layout.ROBOMIMIC_CAMERAS.values())
    missing = [k for k in images if k not in features]
    if missing:
        raise UserError(f"{task}: dataset {root} lacks {', '.join(missing)}; is it a {task} dataset?")
    action_mode = None
    action_dim = int(features.get(layout.ACTION_KEY, {}).get("shape", [0])[0])
    if spec.env_type == "robomimic":
        by_dim = {d: name for name, d in layout.ROBOMIMIC_ACTION_DIMS.items()}
        if action_dim not in by_dim:
            raise UserError(f"{task}: dataset {root} has {action_dim}-d actions; expected 7 (delta) or 10 (abs)")
        action_mode = by_dim[action_dim]
    n_states = 0
    states_path = root / "meta" / "init_states.npz"
    if states_path.is_file():
        from lerobot_dinov3.envs.init_states import load_init_states

        _, states = load_init_states(states_path)
        n_states = len(states)
        # A dataset given for the wrong task is caught here instead of in the simulator hours later.
        width = {**layout.ROBOMIMIC_INIT_STATE_SIZES, "pusht": layout.PUSHT_INIT_STATE_SIZE}[task]
        if states[0].shape[0] != width:
            raise UserError(
                f"{task}: {states_path} holds {states[0].shape[0]}-value states, but {task} states "
                f"have {width}; is it a {task} dataset?"
            )
    elif need_init_states and spec.env_type != "pusht_dp":  # DP's Push-T train rows are seeds, not states
        raise UserError(
            f"{task}: {root} has no meta/init_states.npz, needed for the train rows (rollouts from "
            "the dataset's initial states); re-convert it with `lerobot-dinov3 convert`, or pass "
            "--splits test"
        )
    return DatasetInfo(task, root, int(info["total_episodes"]), int(info["total_frames"]), action_mode, n_states)


@dataclass
class Plan:
    runs_dir: Path
    cells: list[Cell]
    datasets: dict[str, DatasetInfo]
    steps: dict[str, int]
    save_every: dict[str, int]
    eval_steps: dict[str, list[int]]
    splits: list[str]
    episodes: dict[tuple[str, str], int]  # (task, split) -> rollouts per checkpoint
    pretrained: dict[str, str]
    config: GridConfig
    config_dir: Path
    scripts: dict[str, str] = field(default_factory=dict)

    def config_path(self, cell: Cell) -> Path:
        return self.config_dir / recipe_config_name(self.config.recipe, cell.task, cell.encoder, cell.regime)


def recipe_config_name(recipe: str, task: str, encoder: str, regime: str) -> str:
    return settings.cpu_config_name(task, encoder) if recipe == "cpu" else settings.config_name(task, encoder, regime)


def _recipe_defaults(path: Path) -> tuple[int, int]:
    """The steps and checkpoint interval a recipe's config file trains with."""
    try:
        config = json.loads(path.read_text())
        return int(config["steps"]), int(config["save_freq"])
    except (OSError, ValueError, KeyError, TypeError) as e:
        raise UserError(f"{path}: cannot read the recipe's 'steps' and 'save_freq' ({e})") from None


def _script(name: str) -> str:
    beside = Path(sys.executable).parent / name
    if beside.exists():
        return str(beside)
    found = shutil.which(name)
    if not found:
        raise UserError(f"{name} not found; install LeRobot 0.6.1 in this environment")
    return found


def find_scripts(config: GridConfig) -> dict[str, str]:
    names = ("lerobot-train", "lerobot-eval") + (("accelerate",) if config.processes > 1 else ())
    return {name: _script(name) for name in names}


def make_plan(config: GridConfig) -> Plan:
    """The cells `config` asks for, with the datasets they train on read and checked, and the recipe's
    files found: what needs the filesystem, so a job plans again where it runs."""
    from lerobot_dinov3.study.write_configs import CONFIG_DIR

    tasks, encoders, regimes = config.tasks, config.encoders, config.regimes
    pretrained = {**settings.PRETRAINED_SOURCES, **config.pretrained}
    roots: dict[str, Path] = {t: r for t, r in config.dataset.items() if t in tasks}
    for task in tasks:
        if task not in roots and config.datasets_dir is not None and (config.datasets_dir / task).is_dir():
            roots[task] = config.datasets_dir / task
    missing = [t for t in tasks if t not in roots]
    if missing:
        where = (
            f" (looked for {', '.join(str(config.datasets_dir / t) for t in missing)})" if config.datasets_dir else ""
        )
        raise UserError(f"no dataset for {', '.join(missing)}{where}; pass --dataset TASK=ROOT or --datasets-dir DIR")
    datasets = {t: inspect_dataset(t, roots[t].resolve(), "train" in config.splits) for t in tasks}

    recipe_dir = settings.CPU_RECIPE_DIR if config.recipe == "cpu" else ""
    config_dir = (config.config_dir or CONFIG_DIR / recipe_dir).resolve()
    for task in tasks:
        for encoder in encoders:
            for regime in regimes:
                path = config_dir / recipe_config_name(config.recipe, task, encoder, regime)
                if not path.is_file():
                    raise UserError(f"config {path} not found")
    recipe = {}  # the cpu recipe's steps and checkpoint interval per task, from its files
    if config.recipe == "cpu" and not config.epochs:
        for task in tasks:
            found = {_recipe_defaults(config_dir / settings.cpu_config_name(task, e)) for e in encoders}
            if len(found) > 1 and not (config.steps and config.save_every):
                raise UserError(
                    f"{task}: the cpu recipe trains {', '.join(encoders)} for different steps "
                    f"({sorted(found)}); run one encoder per call, or pass --steps and --save-every"
                )
            recipe[task] = found.pop()

    steps, save_every, eval_steps, episodes = {}, {}, {}, {}
    for task in tasks:
        ds = datasets[task]
        n = config.steps or (
            recipe[task][0]
            if task in recipe
            else settings.steps_for_epochs(config.epochs or settings.EPOCHS, ds.episodes, ds.frames, config.batch_size)
        )
        save = config.save_every or (
            min(recipe[task][1], n)
            if task in recipe and not config.steps
            else max(1, math.ceil(n * settings.CHECKPOINT_EVERY_EPOCHS / settings.EPOCHS))
        )
        every = config.eval_every or save
        if every % save:
            raise UserError(
                f"--eval-every ({every}) must be a multiple of --save-every ({save}): only saved "
                "checkpoints can be evaluated"
            )
        steps[task], save_every[task] = n, save
        eval_steps[task] = sorted({s for s in range(every, n + 1, every)} | {n})
        episodes[(task, "test")] = config.eval_episodes
        if settings.TASKS[task].env_type == "pusht_dp":
            # Diffusion Policy's Push-T train rows: seeds 0.. (n_train 6), never a repeated start.
            episodes[(task, "train")] = config.train_episodes or settings.PUSHT_TRAIN_EPISODES
        else:
            # One rollout per stored initial state at most: more would repeat the same starts.
            wanted = config.train_episodes or config.eval_episodes
            episodes[(task, "train")] = min(wanted, ds.init_states) if ds.init_states else wanted

    runs_dir = config.out.resolve()
    seeds = config.seeds or [None]
    cells = [Cell(runs_dir, t, e, r, seed) for t in tasks for e in encoders for r in regimes for seed in seeds]
    splits = list(config.splits)
    return Plan(
        runs_dir, cells, datasets, steps, save_every, eval_steps, splits, episodes, pretrained, config, config_dir
    )


def launcher_prefix(plan: Plan) -> list[str]:
    """lerobot-train itself, or `accelerate launch` of it on --processes N processes (LeRobot's multi-GPU way;
    its torchrun launcher also starts N CPU processes over gloo where there is no GPU). Each launch gets a free
    rendezvous port: two cells on one machine (submitit-local, or two SLURM jobs sharing a node) would both
    take torchrun's default 29500, and the second would fail with EADDRINUSE."""
    processes = plan.config.processes
    if processes == 1:
        return [plan.scripts["lerobot-train"]]
    return [
        plan.scripts["accelerate"],
        "launch",
        "--multi_gpu",
        f"--num_processes={processes}",
        "--num_machines=1",
        f"--main_process_port={_free_port()}",
        "--mixed_precision=no",
        "--dynamo_backend=no",
        plan.scripts["lerobot-train"],
    ]


def _free_port() -> int:
    import socket

    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


def train_command(plan: Plan, cell: Cell, resume_from: Path | None) -> list[str]:
    ds = plan.datasets[cell.task]
    cmd = launcher_prefix(plan)
    if resume_from is not None:
        # Everything else (policy, batch, extra flags) comes back from the checkpoint's own config; paths
        # are passed again in case RUNS_DIR or the dataset moved since, the budget in case it grew, and a
        # decaying tail in case one is asked for now.
        return (
            cmd
            + [
                "--resume=true",
                f"--config_path={resume_from / 'pretrained_model' / 'train_config.json'}",
                f"--output_dir={cell.train_dir}",
                f"--dataset.root={ds.root}",
                f"--steps={plan.steps[cell.task]}",
                f"--save_freq={plan.save_every[cell.task]}",
            ]
            + decay_tail_on_resume(plan.config.train_arg)
        )
    cmd += [
        f"--config_path={plan.config_path(cell)}",
        f"--dataset.root={ds.root}",
        f"--dataset.repo_id={ds.repo_id}",
        f"--output_dir={cell.train_dir}",
        f"--job_name={cell.task}_{cell.encoder}_{cell.regime}" + ("" if cell.seed is None else f"_seed{cell.seed}"),
        f"--steps={plan.steps[cell.task]}",
        f"--save_freq={plan.save_every[cell.task]}",
        f"--batch_size={plan.config.process_batch}",
    ]
    if cell.seed is not None:
        cmd.append(f"--seed={cell.seed}")
    if ds.action_mode is not None:
        cmd.append(f"--env.action_space={ds.action_mode}")
    if cell.regime != "scratch":
        cmd.append(f"--policy.pretrained_encoder={plan.pretrained[cell.encoder]}")
    if plan.config.device:
        cmd.append(f"--policy.device={plan.config.device}")
    return cmd + list(plan.config.train_arg)


def _last_train_arg(train_args: list[str], flag: str) -> str | None:
    """The value the last `{flag}=VALUE` of passed-through flags gives, as lerobot-train (or lerobot-eval) would
    read it; None if absent."""
    values = [arg.split("=", 1)[1] for arg in train_args if arg.startswith(f"{flag}=")]
    return values[-1] if values else None


def asked_decay_steps(train_args: list[str]) -> int:
    """The decaying tail the grid's train args ask for (`--train-arg=--policy.scheduler_decay_steps=N`), 0 if none."""
    asked = _last_train_arg(train_args, "--policy.scheduler_decay_steps")
    if asked is None:
        return 0
    if not asked.isdigit():
        raise UserError(f"--train-arg=--policy.scheduler_decay_steps expects a number of steps, got {asked!r}")
    return int(asked)


def decay_tail_on_resume(train_args: list[str]) -> list[str]:
    """A resume keeps the checkpoint's schedule, so a decaying tail asked for now is passed to lerobot-train as
    the schedule itself: that is how a finished `constant_with_warmup` cell, extended to more steps, anneals
    over its last N (see policy/lr_schedule.py). Without the flag a resume changes nothing."""
    decay = asked_decay_steps(train_args)
    if not decay:
        return []
    args = [
        f"--policy.scheduler_decay_steps={decay}",
        "--scheduler.type=warmup_stable_decay",
        f"--scheduler.num_decay_steps={decay}",
    ]
    warmup = _last_train_arg(train_args, "--policy.scheduler_warmup_steps")
    if warmup is not None:  # else the checkpoint's own warm-up length carries over
        args.append(f"--scheduler.num_warmup_steps={warmup}")
    return args


def eval_command(plan: Plan, cell: Cell, checkpoint: Path, split: str, out: Path) -> list[str]:
    ds = plan.datasets[cell.task]
    spec = settings.TASKS[cell.task]
    cmd = [
        plan.scripts["lerobot-eval"],
        f"--policy.path={checkpoint / 'pretrained_model'}",
        f"--env.type={spec.env_type}",
    ]
    if spec.env_task is not None:
        cmd.append(f"--env.task={spec.env_task}")
    if ds.action_mode is not None:
        cmd.append(f"--env.action_space={ds.action_mode}")
    if split == "test":
        cmd.append(f"--seed={settings.TEST_START_SEED}")
    elif spec.env_type == "pusht_dp":
        cmd.append(f"--seed={settings.TRAIN_START_SEED}")  # DP's Push-T train rows: env seeds 0.., no stored states
    else:
        cmd += [f"--seed={settings.TRAIN_START_SEED}", f"--env.init_states_path={ds.root}"]
    n = plan.episodes[(cell.task, split)]
    cmd += [f"--eval.n_episodes={n}", f"--output_dir={out}"]
    if plan.config.eval_batch_size:
        cmd.append(f"--eval.batch_size={min(plan.config.eval_batch_size, n)}")
    if plan.config.device:
        cmd.append(f"--policy.device={plan.config.device}")
    return cmd + list(plan.config.eval_arg)


def processes_note(plan: Plan) -> str | None:
    """What --processes N does to the batch, said before anything trains; None for one process."""
    n = plan.config.processes
    if n == 1:
        return None
    return (
        f"grid: --processes {n}: each process trains on batch {plan.config.process_batch} (--batch_size), an "
        f"effective batch of {plan.config.batch_size} per step, for the planned steps: the same samples and epochs as one process"
    )


def print_plan(plan: Plan) -> None:
    import shlex

    note = processes_note(plan)
    if note:
        print(note)
    for task, ds in plan.datasets.items():
        print(
            f"{task}: {ds.root} ({ds.episodes} episodes, {ds.frames} frames, actions {ds.action_mode or '-'}, "
            f"{ds.init_states} initial states) -> {plan.steps[task]} steps, checkpoints every "
            f"{plan.save_every[task]}, "
            + ("not evaluated (--train-only)" if plan.config.train_only else f"evaluated at {plan.eval_steps[task]}")
        )
    for cell in plan.cells:
        state = "done, skipped" if cell.is_done() else cell.status()["status"]
        print(f"{cell.name}: {state}")
    first = plan.cells[0]
    print("$ " + shlex.join(train_command(plan, first, None)))
    print(
        "$ "
        + shlex.join(
            eval_command(
                plan,
                first,
                first.train_dir / "checkpoints" / "<step>",
                "test",
                first.eval_dir("test", plan.steps[first.task]),
            )
        )
    )
