"""What one `lerobot-dinov3 grid` call asks for: typed, and checked once, where the command line is read.

The planner (plan.py), the runner (runner.py) and every submitit job (jobs.py pickles it and plans again on
the node) take a `GridConfig`, never argparse's Namespace. `GridConfig.from_args` turns the flags' strings into
values (comma lists, KEY=VALUE pairs, seeds); the dataclass checks what the values must satisfy whichever way
it is built, so a bad flag fails in one line before anything is planned. What needs the filesystem (the
datasets, the recipe's files) is checked by the planner, where a job reads them.

The flags stay argparse's (cli.py defines them): draccus, which LeRobot parses its configs with, spells flags
`--batch_size` and has no repeatable flags or verbatim pass-through (`--train-arg=--policy.x=1`), so moving to it
would change the command line.
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass, field, fields
from pathlib import Path

from lerobot_dinov3.errors import UserError
from lerobot_dinov3.study import settings

LAUNCHERS = ("local", "slurm", "submitit-local")


@dataclass(frozen=True)
class JobsConfig:
    """How each cell's job is submitted with `--launcher slurm|submitit-local` (jobs.py)."""

    launcher: str = "local"
    partition: str | None = None
    gpus_per_cell: int | None = None  # None: --processes, or 0 with --device cpu
    cpus_per_cell: int = 8
    mem_gb: int = 64
    time_min: int = 24 * 60
    signal_delay_s: int = 180
    max_requeues: int = 20
    sbatch: dict[str, str] = field(default_factory=dict)  # sbatch option (underscored) -> value
    job_setup: tuple[str, ...] = ()
    wait: bool = False

    def __post_init__(self):
        if self.launcher not in LAUNCHERS:
            raise UserError(f"--launcher {self.launcher!r} is not valid; choose one of {', '.join(LAUNCHERS)}")
        for name in ("gpus_per_cell", "cpus_per_cell", "mem_gb", "time_min", "signal_delay_s", "max_requeues"):
            value = getattr(self, name)
            if value is not None and value < (0 if name in ("gpus_per_cell", "max_requeues") else 1):
                raise UserError(f"--{name.replace('_', '-')} must be positive, got {value}")
        if self.signal_delay_s >= self.time_min * 60:
            raise UserError(
                f"--signal-delay-s ({self.signal_delay_s}) must be shorter than --time-min ({self.time_min} min)"
            )
        if self.launcher == "local" and (self.wait or self.sbatch or self.partition or self.job_setup):
            raise UserError("--partition, --sbatch, --job-setup and --wait apply to --launcher slurm")


@dataclass(frozen=True)
class GridConfig:
    """One grid call: which cells, how long they train, how they are evaluated, and where they run. Field
    names are the flags' (`--save-every` is `save_every`); the defaults are the command's."""

    out: Path  # RUNS_DIR
    tasks: tuple[str, ...] = tuple(settings.TASKS)
    encoders: tuple[str, ...] = ("dinov3_vits16", "resnet18")
    recipe: str = "study"
    regimes: tuple[str, ...] = settings.REGIMES  # the cpu recipe: scratch only
    dataset: dict[str, Path] = field(default_factory=dict)  # task -> converted dataset
    datasets_dir: Path | None = None
    steps: int | None = None  # None: --epochs, or the recipe's
    epochs: float | None = None
    batch_size: int = settings.BATCH_SIZE  # the effective batch, over all --processes
    seeds: tuple[int, ...] | None = None  # None: once, with the config's seed
    budget_min: float | None = None
    save_every: int | None = None
    eval_every: int | None = None
    eval_episodes: int = 50
    train_episodes: int | None = None
    splits: tuple[str, ...] = ("test", "train")
    train_only: bool = False
    eval_batch_size: int = 0  # 0: LeRobot's choice
    device: str | None = None
    pretrained: dict[str, str] = field(default_factory=dict)  # encoder -> weights, over settings.PRETRAINED_SOURCES
    train_arg: tuple[str, ...] = ()
    eval_arg: tuple[str, ...] = ()
    prune_training_state: bool = False
    config_dir: Path | None = None
    processes: int = 1
    train_exit_grace: float = 120.0  # seconds
    jobs: JobsConfig = field(default_factory=JobsConfig)

    def __post_init__(self):
        if self.processes < 1:
            raise UserError(f"--processes must be positive, got {self.processes}")
        if self.batch_size > 0 and self.batch_size % self.processes:
            raise UserError(
                f"--batch-size {self.batch_size} does not divide over --processes {self.processes}; pass a "
                "--batch-size that is a multiple of --processes (it is the effective batch, split over the processes)"
            )
        if self.budget_min is not None and not self.budget_min > 0:
            raise UserError(f"--budget-min must be a positive number of minutes, got {self.budget_min}")
        if not self.train_exit_grace >= 0:
            raise UserError(f"--train-exit-grace must be 0 or more seconds, got {self.train_exit_grace}")
        _known(self.tasks, list(settings.TASKS), "task")
        _known(self.encoders, settings.ENCODERS, "encoder")
        if self.recipe not in settings.RECIPES:
            raise UserError(f"--recipe {self.recipe!r} is not valid; choose one of {', '.join(settings.RECIPES)}")
        _known(self.regimes, settings.REGIMES, "regime")
        if self.recipe == "cpu" and self.regimes != ("scratch",):
            raise UserError(f"--recipe cpu trains from scratch only; got --regimes {','.join(self.regimes)}")
        _known(self.splits, settings.SPLITS, "split")
        _known_keys(self.pretrained, settings.ENCODERS, "pretrained")
        for name in ("steps", "epochs", "save_every", "eval_every", "eval_episodes", "train_episodes", "batch_size"):
            value = getattr(self, name)
            if value is not None and value <= 0:
                raise UserError(f"--{name.replace('_', '-')} must be positive, got {value}")
        if self.eval_batch_size < 0:
            raise UserError(f"--eval-batch-size must be >= 0, got {self.eval_batch_size}")
        _known_keys(self.dataset, list(settings.TASKS), "dataset")

    @property
    def process_batch(self) -> int:
        """lerobot-train's --batch_size: one process's share of --batch-size (LeRobot's effective batch is
        batch_size x processes, and the steps are planned for --batch-size), so N processes train the
        same samples in the same steps as one."""
        return self.batch_size // self.processes

    @classmethod
    def from_args(cls, args: argparse.Namespace) -> GridConfig:
        """The config the grid's flags (cli.py, jobs.py's cluster group) describe."""
        if args.out is None:
            raise UserError("--out RUNS_DIR is required (or --status RUNS_DIR to see where a grid stands)")
        given = {f.name: getattr(args, f.name) for f in fields(cls) if f.name != "jobs"}
        recipe = args.recipe
        default_regimes = ("scratch",) if recipe == "cpu" else settings.REGIMES
        return cls(
            **{
                **given,
                "tasks": _comma_list(args.tasks),
                "encoders": _comma_list(args.encoders),
                "regimes": _comma_list(args.regimes) if args.regimes else default_regimes,
                "splits": _comma_list(args.splits),
                "dataset": {task: Path(root).expanduser() for task, root in _pairs(args.dataset, "dataset").items()},
                "pretrained": _pairs(args.pretrained, "pretrained"),
                "seeds": _seeds(args.seeds),
                "train_arg": tuple(args.train_arg),
                "eval_arg": tuple(args.eval_arg),
            },
            jobs=JobsConfig(
                **{f.name: getattr(args, f.name) for f in fields(JobsConfig) if f.name not in ("sbatch", "job_setup")},
                sbatch=_sbatch_options(args.sbatch),
                job_setup=tuple(args.job_setup),
            ),
        )


def _comma_list(value: str) -> tuple[str, ...]:
    return tuple(dict.fromkeys(v.strip() for v in value.split(",") if v.strip()))


def _known(items: tuple[str, ...], valid, what: str) -> None:
    unknown = [v for v in items if v not in valid]
    if not items or unknown:
        raise UserError(f"unknown {what} {', '.join(unknown) or repr(','.join(items))}; valid: {', '.join(valid)}")


def _pairs(values: list[str], what: str) -> dict[str, str]:
    out = {}
    for value in values:
        key, sep, rest = value.partition("=")
        if not sep or not rest:
            raise UserError(f"--{what} expects KEY=VALUE, got {value!r}")
        out[key] = rest
    return out


def _known_keys(pairs: dict, valid, what: str) -> None:
    for key, value in pairs.items():
        if key not in valid:
            raise UserError(f"--{what} {f'{key}={value}'!r}: unknown {key!r}; valid: {', '.join(valid)}")


def _seeds(value: str | None) -> tuple[int, ...] | None:
    """`--seeds 0,1,2`: the training seeds, each cell trained once per seed (None: once, with its config's seed)."""
    if value is None:
        return None
    items = [v.strip() for v in value.split(",") if v.strip()]
    if not items or not all(v.isdigit() for v in items):
        raise UserError(f"--seeds expects a comma list of non-negative integers (e.g. 0,1,2), got {value!r}")
    return tuple(dict.fromkeys(int(v) for v in items))


def _sbatch_options(values: list[str]) -> dict[str, str]:
    options = {}
    for value in values:
        key, sep, rest = value.partition("=")
        key = key.strip().lstrip("-")
        if not sep or not key or not rest:
            raise UserError(f"--sbatch expects KEY=VALUE (e.g. account=robots), got {value!r}")
        options[key.replace("-", "_")] = rest
    return options
