"""`lerobot-dinov3 grid`: planning and commands (fast), and a real 1-cell grid end to end (slow).

The slow test runs the grid as a user would, in its own process group, on a tiny converted Lift dataset
whose initial states are real robosuite Lift states: it kills the whole group with SIGKILL once the first
checkpoint exists, re-runs (training resumes from that checkpoint, then lerobot-eval runs the test and
train rows), runs a third time (the finished cell is skipped), and checks the report's table and plots.
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import re
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from conftest import make_robomimic_like_dataset, subprocess_env, train_hooks_env
from lerobot_dinov3.cli import main
from lerobot_dinov3.envs.init_states import save_init_states
from lerobot_dinov3.errors import UserError
from lerobot_dinov3.grid import budget as grid_budget
from lerobot_dinov3.grid import cli as grid_cli
from lerobot_dinov3.grid import plan as grid_plan
from lerobot_dinov3.grid import runner as grid_runner
from lerobot_dinov3.grid.cells import DONE, FAILED, PENDING, WEIGHTS_UNAVAILABLE, Cell
from lerobot_dinov3.grid.config import GridConfig

TOKEN = "hf_gridsecret_0123456789abcdef"


@pytest.fixture(scope="module")
def lift_dataset(tmp_path_factory) -> Path:
    """Tiny Lift-shaped dataset (10-d abs actions) with 2 stored initial states of Lift's 32-value size."""
    root = make_robomimic_like_dataset(tmp_path_factory.mktemp("grid_data") / "lift_tiny", episodes=2, frames=24)
    save_init_states(root, {0: np.zeros(32), 1: np.zeros(32)})
    return root


def grid_args(out: Path, *extra: str) -> GridConfig:
    parser = argparse.ArgumentParser()
    grid_cli.add_arguments(parser)
    return GridConfig.from_args(parser.parse_args(["--out", str(out), *extra]))


def plan_for(tmp_path, dataset, *extra):
    plan = grid_plan.make_plan(grid_args(tmp_path / "runs", "--tasks", "lift", "--dataset", f"lift={dataset}", *extra))
    plan.scripts = {"lerobot-train": "lerobot-train", "lerobot-eval": "lerobot-eval"}
    return plan


def test_plan_budget_and_eval_steps(tmp_path, lift_dataset):
    plan = plan_for(tmp_path, lift_dataset, "--steps", "10", "--save-every", "2", "--eval-every", "4")
    assert len(plan.cells) == 6  # lift x {dinov3_vits16, resnet18} x 3 regimes
    assert plan.steps["lift"] == 10 and plan.save_every["lift"] == 2
    assert plan.eval_steps["lift"] == [4, 8, 10]  # every 4, and always the final checkpoint
    assert plan.datasets["lift"].action_mode == "abs"
    # train rows: at most one rollout per stored initial state; test rows: as asked
    assert plan.episodes[("lift", "test")] == 50 and plan.episodes[("lift", "train")] == 2
    # --epochs: steps from the dataset (2 episodes x 24 frames -> 2 x 17 windows), batch 2
    plan = plan_for(tmp_path, lift_dataset, "--epochs", "3", "--batch-size", "2")
    assert plan.steps["lift"] == 3 * 34 // 2 and plan.save_every["lift"] == 11  # a fifth, rounded up


def test_commands_follow_the_protocol(tmp_path, lift_dataset):
    plan = plan_for(tmp_path, lift_dataset, "--regimes", "frozen", "--encoders", "resnet18", "--steps", "6",
                    "--pretrained", "resnet18=/weights/r18", "--device", "cpu", "--train-arg=--num_workers=0",
                    "--eval-arg=--env.episode_length=5", "--eval-episodes", "3")  # fmt: skip
    cell = plan.cells[0]
    train = grid_plan.train_command(plan, cell, None)
    assert train[1].startswith("--config_path=") and train[1].endswith("configs/lift_resnet18_frozen.json")
    for flag in (f"--dataset.root={lift_dataset}", f"--output_dir={cell.train_dir}", "--steps=6", "--save_freq=2",
                 "--env.action_space=abs", "--policy.pretrained_encoder=/weights/r18", "--policy.device=cpu",
                 "--num_workers=0"):  # fmt: skip
        assert flag in train
    ckpt = cell.train_dir / "checkpoints" / "000002"
    resume = grid_plan.train_command(plan, cell, ckpt)
    assert resume[1:3] == ["--resume=true", f"--config_path={ckpt}/pretrained_model/train_config.json"]
    assert "--steps=6" in resume and f"--dataset.root={lift_dataset}" in resume
    assert not any(a.startswith(("--policy.", "--scheduler.")) for a in resume)  # the checkpoint's own config
    test = grid_plan.eval_command(plan, cell, ckpt, "test", cell.eval_dir("test", 2))
    assert "--seed=100000" in test and "--eval.n_episodes=3" in test
    assert not any(a.startswith("--env.init_states_path") for a in test)
    assert f"--output_dir={cell.dir}/eval/test_step_000002" in test and "--env.episode_length=5" in test
    train_rows = grid_plan.eval_command(plan, cell, ckpt, "train", cell.eval_dir("train", 2))
    assert "--seed=0" in train_rows and f"--env.init_states_path={lift_dataset}" in train_rows
    assert "--eval.n_episodes=2" in train_rows  # 2 stored initial states
    assert f"--policy.path={ckpt}/pretrained_model" in train_rows and "--env.task=lift" in train_rows


def test_a_decaying_tail_asked_for_on_resume_becomes_the_schedule(tmp_path, lift_dataset):
    """A resume keeps the checkpoint's schedule, so the tail is passed as the schedule itself (how a finished
    constant cell extended to more steps anneals over its last N; tests/test_lr_schedule.py loads it)."""
    plan = plan_for(tmp_path, lift_dataset, "--encoders", "resnet18", "--regimes", "scratch", "--steps", "12",
                    "--train-arg=--policy.scheduler_warmup_steps=3", "--train-arg=--policy.scheduler_decay_steps=4")  # fmt: skip
    cell = plan.cells[0]
    resume = grid_plan.train_command(plan, cell, cell.train_dir / "checkpoints" / "000008")
    for flag in ("--policy.scheduler_decay_steps=4", "--scheduler.type=warmup_stable_decay",
                 "--scheduler.num_decay_steps=4", "--scheduler.num_warmup_steps=3", "--steps=12"):  # fmt: skip
        assert flag in resume, resume
    fresh = grid_plan.train_command(plan, cell, None)
    assert "--policy.scheduler_decay_steps=4" in fresh and not any(a.startswith("--scheduler.") for a in fresh)
    with pytest.raises(UserError, match="expects a number of steps, got 'half'"):
        grid_plan.decay_tail_on_resume(["--policy.scheduler_decay_steps=half"])


def test_pusht_commands(tmp_path):
    # inspect_dataset reads only meta/info.json and meta/init_states.npz: a minimal Push-T-shaped root
    root = tmp_path / "pusht"  # --datasets-dir DIR looks for DIR/<task>
    (root / "meta").mkdir(parents=True)
    features = {"observation.image": {"shape": [96, 96, 3]}, "observation.state": {"shape": [2]},
                "action": {"shape": [2]}}  # fmt: skip
    (root / "meta" / "info.json").write_text(json.dumps({"features": features, "total_episodes": 3,
                                                         "total_frames": 60}))  # fmt: skip
    # no meta/init_states.npz: Diffusion Policy's Push-T train rows are env seeds, not stored states
    plan = grid_plan.make_plan(grid_args(tmp_path / "runs", "--tasks", "pusht", "--datasets-dir", str(tmp_path),
                                        "--encoders", "dinov3_vits16", "--regimes", "finetune", "--steps", "5"))  # fmt: skip
    plan.scripts = {"lerobot-train": "lerobot-train", "lerobot-eval": "lerobot-eval"}
    cell = plan.cells[0]
    assert plan.datasets["pusht"].root == root.resolve() and plan.episodes[("pusht", "train")] == 6  # DP's n_train
    train = grid_plan.train_command(plan, cell, None)
    assert train[1].endswith("configs/pusht_dinov3_vits16_finetune.json")
    assert "--policy.pretrained_encoder=facebook/dinov3-vits16-pretrain-lvd1689m" in train
    assert not any(a.startswith("--env.") for a in train)
    ev = grid_plan.eval_command(
        plan, cell, cell.train_dir / "checkpoints" / "000005", "train", cell.eval_dir("train", 5)
    )
    # DP's PushTImageRunner: train rows from env.seed(0..5), test rows from 100000..; neither replays the dataset
    assert "--env.type=pusht_dp" in ev and "--seed=0" in ev and "--eval.n_episodes=6" in ev
    assert not any(a.startswith(("--env.task", "--env.action_space", "--env.init_states_path")) for a in ev)
    save_init_states(root, {i: np.zeros(5) for i in range(3)})  # stored states change nothing, nor cap the rows
    plan = grid_plan.make_plan(grid_args(tmp_path / "runs", "--tasks", "pusht", "--datasets-dir", str(tmp_path),
                                        "--encoders", "dinov3_vits16", "--regimes", "finetune", "--steps", "5",
                                        "--train-episodes", "10"))  # fmt: skip
    plan.scripts = {"lerobot-train": "lerobot-train", "lerobot-eval": "lerobot-eval"}
    ev = grid_plan.eval_command(plan, cell, cell.train_dir / "checkpoints" / "000005", "train", cell.eval_dir("train", 5))  # fmt: skip
    assert "--seed=0" in ev and "--eval.n_episodes=10" in ev and not any("init_states_path" in a for a in ev)


def _flag(cmd: list[str], flag: str) -> str:
    return next(a.split("=", 1)[1] for a in cmd if a.startswith(f"{flag}="))


def test_processes_train_the_same_samples_as_one(tmp_path, lift_dataset, capsys):
    """--processes N splits --batch-size over the processes (LeRobot's effective batch is batch_size x processes)
    and keeps the steps: the same samples, so the same epochs, as one process."""
    samples = {}
    for processes in (1, 2):
        plan = plan_for(tmp_path, lift_dataset, "--encoders", "resnet18", "--regimes", "scratch", "--epochs", "3",
                        "--batch-size", "4", "--processes", str(processes))  # fmt: skip
        plan.scripts["accelerate"] = "accelerate"
        cmd = grid_plan.train_command(plan, plan.cells[0], None)
        launched = int(_flag(cmd, "--num_processes")) if processes > 1 else 1
        assert launched == processes and int(_flag(cmd, "--batch_size")) == 4 // processes
        samples[processes] = int(_flag(cmd, "--steps")) * int(_flag(cmd, "--batch_size")) * launched
    assert samples[1] == samples[2] == 26 * 4  # 3 epochs of 34 windows: ceil(102 / 4) steps of 4 samples
    with pytest.raises(UserError, match="--batch-size 5 does not divide over --processes 2"):
        plan_for(tmp_path, lift_dataset, "--batch-size", "5", "--processes", "2")
    assert main(["grid", "--tasks", "lift", "--encoders", "resnet18", "--regimes", "scratch", "--dataset",
                 f"lift={lift_dataset}", "--out", str(tmp_path / "r"), "--processes", "2", "--dry-run"]) == 0  # fmt: skip
    out = capsys.readouterr().out
    assert "--processes 2: each process trains on batch 16 (--batch_size), an effective batch of 32" in out
    assert "--batch_size=16" in out and "--num_processes=2" in out


def test_seeds_train_each_cell_once_per_seed(tmp_path, lift_dataset):
    plan = plan_for(tmp_path, lift_dataset, "--encoders", "resnet18", "--regimes", "scratch", "--seeds", "0,2,0")
    runs = tmp_path.resolve() / "runs"
    assert [c.name for c in plan.cells] == ["lift/resnet18/scratch/seed0", "lift/resnet18/scratch/seed2"]
    for cell, seed in zip(plan.cells, (0, 2), strict=True):
        cmd = grid_plan.train_command(plan, cell, None)
        assert cell.dir == runs / "lift" / "resnet18" / "scratch" / f"seed{seed}"
        assert f"--seed={seed}" in cmd and f"--output_dir={cell.dir / 'train'}" in cmd
        assert f"--job_name=lift_resnet18_scratch_seed{seed}" in cmd
    unseeded = plan_for(tmp_path, lift_dataset, "--encoders", "resnet18", "--regimes", "scratch")
    assert unseeded.cells[0].dir == runs / "lift" / "resnet18" / "scratch"  # the layout without --seeds
    assert not any(a.startswith("--seed=") for a in grid_plan.train_command(unseeded, unseeded.cells[0], None))
    with pytest.raises(UserError, match="--seeds expects a comma list of non-negative integers"):
        plan_for(tmp_path, lift_dataset, "--seeds", "0,one")


@pytest.mark.parametrize(
    "extra, message",
    [
        (["--tasks", "lift,can"], "no dataset for can"),
        (["--tasks", "lift", "--steps", "10", "--save-every", "3", "--eval-every", "4"], "multiple of --save-every"),
        (["--tasks", "lift", "--encoders", "vit_huge"], "unknown encoder vit_huge"),
        (["--tasks", "lift", "--pretrained", "resnet18"], "expects KEY=VALUE"),
        (["--tasks", "lift", "--steps", "0"], "--steps must be positive"),
        (["--tasks", "lift", "--train-exit-grace", "-1"], "--train-exit-grace must be 0 or more seconds, got -1"),
    ],
)
def test_bad_grid_input(tmp_path, lift_dataset, extra, message):
    with pytest.raises(UserError, match=message):
        grid_plan.make_plan(grid_args(tmp_path / "runs", "--dataset", f"lift={lift_dataset}", *extra))


def test_the_grid_config_is_the_flags_typed(tmp_path):
    """The command's defaults are GridConfig's; its values are typed (no comma string or KEY=VALUE left), it
    cannot be changed after the check, and a job gets it back from submitit's pickle as it was."""
    import dataclasses
    import pickle

    from lerobot_dinov3.grid.jobs import CellJob

    assert grid_args(tmp_path) == GridConfig(tmp_path)
    config = grid_args(tmp_path, "--tasks", "lift,can,lift", "--seeds", "2,0", "--dataset", "lift=~/data/lift",
                       "--sbatch=--account=robots", "--launcher", "slurm", "--train-arg=--num_workers=2")  # fmt: skip
    assert config.tasks == ("lift", "can") and config.seeds == (2, 0) and config.train_arg == ("--num_workers=2",)
    assert config.dataset == {"lift": Path("~/data/lift").expanduser()} and config.jobs.sbatch == {"account": "robots"}
    with pytest.raises(dataclasses.FrozenInstanceError):
        config.steps = 10
    job = pickle.loads(pickle.dumps(CellJob(config, "lift/resnet18/scratch")))
    assert job.config == config and job.cell_name == "lift/resnet18/scratch"
    # the checks hold however a config is built, not only from the command line
    with pytest.raises(UserError, match="--eval-episodes must be positive, got 0"):
        dataclasses.replace(config, eval_episodes=0)


def test_dataset_checks(tmp_path, lift_dataset):
    args = grid_args(tmp_path / "runs", "--tasks", "square", "--dataset", f"square={lift_dataset}")
    with pytest.raises(UserError, match="32-value states, but square states have 45"):
        grid_plan.make_plan(args)
    bare = make_robomimic_like_dataset(tmp_path / "no_states", episodes=1, frames=10)
    args = grid_args(tmp_path / "runs", "--tasks", "lift", "--datasets-dir", str(tmp_path), "--dataset", f"lift={bare}")
    with pytest.raises(UserError, match="no meta/init_states.npz.*--splits test"):
        grid_plan.make_plan(args)
    assert grid_plan.make_plan(grid_args(tmp_path / "r", "--tasks", "lift", "--dataset", f"lift={bare}",
                                        "--splits", "test")).datasets["lift"].init_states == 0  # fmt: skip
    with pytest.raises(UserError, match="not a converted LeRobot dataset"):
        grid_plan.make_plan(grid_args(tmp_path / "runs", "--tasks", "pusht", "--dataset", f"pusht={tmp_path}"))


def test_unloadable_weights_are_reported_not_skipped(tmp_path, lift_dataset, capsys):
    runs = tmp_path / "runs"
    code = main(["grid", "--tasks", "lift", "--encoders", "resnet18", "--regimes", "frozen", "--steps", "2",
                 "--dataset", f"lift={lift_dataset}", "--pretrained", f"resnet18={tmp_path / 'nowhere'}",
                 "--out", str(runs), "--no-progress"])  # fmt: skip
    assert code == 1  # a Table I cell that cannot train is not a finished grid
    out = capsys.readouterr().out
    assert "lift/resnet18/frozen: weights_unavailable" in out and "1 weights unavailable" in out
    assert "grid: weights unavailable: lift/resnet18/frozen" in out
    assert "hf auth login" in out and "--pretrained ENCODER=DIR" in out and f"resnet18: {tmp_path / 'nowhere'}" in out
    cell = Cell(runs.resolve(), "lift", "resnet18", "frozen")
    status = cell.status()
    assert status["status"] == WEIGHTS_UNAVAILABLE and "nowhere" in status["message"]
    assert not cell.train_dir.exists()  # nothing was trained with random weights instead
    manifest = json.loads((runs / "grid.json").read_text())
    assert manifest["cells"] == [["lift", "resnet18", "frozen"]]


def test_dry_run_prints_the_plan_and_runs_nothing(tmp_path, lift_dataset, capsys):
    runs = tmp_path / "runs"
    assert main(["grid", "--tasks", "lift", "--encoders", "resnet18", "--dataset", f"lift={lift_dataset}",
                 "--steps", "10", "--out", str(runs), "--dry-run"]) == 0  # fmt: skip
    out = capsys.readouterr().out
    assert "-> 10 steps, checkpoints every 2, evaluated at [2, 4, 6, 8, 10]" in out
    assert "lift/resnet18/finetune: not_run" in out and "lerobot-train --config_path=" in out
    assert "lerobot-eval" in out and "--seed=100000" in out
    assert not runs.exists()


def test_logs_never_contain_the_token(tmp_path):
    from lerobot_dinov3.grid.logged_run import run_logged

    env = {**os.environ, "HF_TOKEN": TOKEN}
    code = run_logged([sys.executable, "-c", f"print('token is {TOKEN}'); import sys; sys.exit(3)"],
                      tmp_path / "x.log", env)  # fmt: skip
    text = (tmp_path / "x.log").read_text()
    assert code == 3 and TOKEN not in text and "token is ***" in text and "exit code 3" in text


def test_a_command_is_not_waited_for_past_its_exit_or_its_work(tmp_path, monkeypatch):
    """A grandchild that keeps the output open after the command exits does not block the caller, and a
    command that has done its work but does not exit is ended, with what it started, after the grace."""
    import psutil

    from lerobot_dinov3.grid import logged_run

    monkeypatch.setattr(logged_run, "DRAIN_S", 0.5)
    keeps_pipe = (
        "import subprocess, sys; child = subprocess.Popen([sys.executable, '-c', 'import time; time.sleep(60)']); "
        "print('left', child.pid)"
    )
    start = time.monotonic()
    assert logged_run.run_logged([sys.executable, "-c", keeps_pipe], tmp_path / "pipe.log") == 0
    assert time.monotonic() - start < 30
    text = (tmp_path / "pipe.log").read_text()
    psutil.Process(int(re.search(r"left (\d+)", text)[1])).kill()
    assert "still holds its output open" in text and "exit code 0" in text

    marker = tmp_path / "done"
    hangs = (f"import pathlib, subprocess, sys, time; child = subprocess.Popen([sys.executable, '-c', 'import time; time.sleep(60)']); "
             f"print('child', child.pid, flush=True); pathlib.Path({str(marker)!r}).touch(); time.sleep(60); sys.exit(5)")  # fmt: skip
    start = time.monotonic()
    code = logged_run.run_logged(
        [sys.executable, "-c", hangs], tmp_path / "hang.log", finished=marker.is_file, exit_grace_s=1
    )
    assert code == 0 and time.monotonic() - start < 30
    text = (tmp_path / "hang.log").read_text()
    assert "still running 1 s later: ended it and every process it started" in text and "exit code 0" in text
    child = int(re.search(r"child (\d+)", text)[1])
    assert not psutil.pid_exists(child) or psutil.Process(child).status() == psutil.STATUS_ZOMBIE


# ---- end to end ----------------------------------------------------------------------------------------

STEPS, SAVE_EVERY = 8, 4


def grid_argv(dataset: Path, runs: Path, decay_tail: bool = True) -> list[str]:
    """The grid's arguments: constant rate after 2 warm-up steps, annealed over the last 4 with `decay_tail`."""
    tail = ["--train-arg=--policy.scheduler_decay_steps=4"] if decay_tail else []
    return [
        "grid", "--tasks", "lift", "--encoders", "resnet18", "--regimes", "scratch", "--dataset", f"lift={dataset}",
        "--out", str(runs), "--steps", str(STEPS), "--save-every", str(SAVE_EVERY), "--eval-every", str(STEPS),
        "--eval-episodes", "2", "--batch-size", "2", "--device", "cpu", "--eval-batch-size", "1",
        "--train-arg=--num_workers=0", "--train-arg=--log_freq=1", "--train-arg=--policy.down_dims=[16,32,64]",
        "--train-arg=--policy.use_separate_rgb_encoder_per_camera=false",
        "--train-arg=--policy.scheduler_name=constant_with_warmup", "--train-arg=--policy.scheduler_warmup_steps=2",
        "--eval-arg=--env.episode_length=8", "--eval-arg=--policy.num_inference_steps=4", *tail,
    ]  # fmt: skip


def main_captured(argv: list[str]) -> tuple[int, str]:
    import contextlib
    import io

    buf = io.StringIO()
    with contextlib.redirect_stdout(buf), contextlib.redirect_stderr(buf):
        code = main(argv)
    return code, buf.getvalue()


def _kill_when(argv: list[str], log_path: Path, ready, delay_s: float, **env: str) -> bool:
    """Run the grid as a user would, in its own process group, and SIGKILL the whole group (grid, lerobot-train
    or lerobot-eval) `delay_s` after `ready()` first holds. Returns whether it was still running then."""
    with log_path.open("w") as log:
        proc = subprocess.Popen([sys.executable, "-m", "lerobot_dinov3.cli", *argv],
                                env=subprocess_env(HF_TOKEN=TOKEN, **env), stdout=log, stderr=subprocess.STDOUT,
                                start_new_session=True)  # fmt: skip
        try:
            deadline = time.monotonic() + 240
            while not ready() and proc.poll() is None and time.monotonic() < deadline:
                time.sleep(0.05)
            time.sleep(delay_s)
            alive = proc.poll() is None
        finally:
            if proc.poll() is None:
                os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    return alive


@pytest.fixture(scope="module")
def grid_runs(tmp_path_factory, real_lift_dataset):
    """The grid killed three times with SIGKILL (the whole process group) at moments that fall in training and
    in evaluation, then run to the end, then run once more (the finished cell is skipped)."""
    import random

    runs = tmp_path_factory.mktemp("grid_e2e") / "runs"
    cell = Cell(runs, "lift", "resnet18", "scratch")
    argv = grid_argv(real_lift_dataset, runs)
    # The first run trains at the constant rate; every later one asks for the tail, as when a finished constant
    # cell is branched into it: the resumed steps anneal only if the grid passes the tail as the schedule.
    constant_argv = grid_argv(real_lift_dataset, runs, decay_tail=False)
    rng = random.Random(0)
    eval_log = cell.logs_dir / f"eval_test_step_{STEPS:06d}.log"
    train_log = cell.logs_dir / "train.log"
    logs = {"kills": []}

    # 1: as soon as lerobot-train is held at its first checkpoint, complete (mid-training; held there until killed)
    held = runs.parent / "held_at"
    hold = train_hooks_env(hold=held)
    logs["kills"].append(_kill_when(constant_argv, runs.parent / "run1.log", held.is_file, 0.0, **hold))
    logs["killed_at"] = sorted(cell.checkpoints())
    logs["held_at"] = held.read_text() if held.is_file() else None
    logs["run1"] = (runs.parent / "run1.log").read_text()
    # 2: at a random moment once the resumed lerobot-train has started; 3: at a random moment in evaluation
    resumed = lambda: train_log.is_file() and train_log.read_text().count("===== 20") >= 2  # noqa: E731
    logs["kills"].append(_kill_when(argv, runs.parent / "run_kill2.log", resumed, rng.uniform(0.0, 10.0)))
    logs["kills"].append(_kill_when(argv, runs.parent / "run_kill3.log", eval_log.is_file, rng.uniform(2.0, 8.0)))

    # 4: resumes and finishes; 5: skips the finished cell; then the report. In this process
    # (the subprocesses it starts are the real console scripts) to spare two interpreter start-ups.
    saved = os.environ.get("HF_TOKEN")
    os.environ["HF_TOKEN"] = TOKEN
    try:
        logs["run2"] = main_captured(grid_argv(real_lift_dataset, runs))
        logs["run3"] = main_captured(grid_argv(real_lift_dataset, runs))
        logs["report"] = main_captured(["report", str(runs)])
    finally:
        if saved is None:
            os.environ.pop("HF_TOKEN")
        else:
            os.environ["HF_TOKEN"] = saved
    return runs, cell, logs


@pytest.mark.slow
def test_killed_training_resumes_from_its_checkpoint(grid_runs):
    runs, cell, logs = grid_runs
    assert logs["held_at"] and logs["held_at"].endswith(f"checkpoints/{SAVE_EVERY:06d}"), logs["held_at"]
    assert logs["killed_at"] == [SAVE_EVERY], f"expected to kill after the first checkpoint: {logs['killed_at']}"
    assert logs["kills"] == [True, True, True], f"every kill must land on a running grid: {logs['kills']}"
    assert "lift/resnet18/scratch train" in logs["run1"] and "cell" in logs["run1"]  # tqdm over cells
    code, output = logs["run2"]
    assert code == 0, output[-4000:]
    train_log = (cell.logs_dir / "train.log").read_text()
    # Every resume (after kill 1, and after kill 2 if it landed before the last checkpoint) starts from the
    # one complete checkpoint there was.
    assert set(re.findall(r"===== grid: resuming from checkpoint (\d+)", train_log)) == {f"{SAVE_EVERY:06d}"}
    first, _, resumed = train_log.partition(f"===== grid: resuming from checkpoint {SAVE_EVERY:06d}")
    assert resumed, train_log[-3000:]
    assert "--resume=true" in resumed and f"checkpoints/{SAVE_EVERY:06d}/pretrained_model/train_config.json" in resumed
    steps_after = [int(s) for s in re.findall(r"\bstep:(\d+)\b", resumed)]
    assert steps_after and min(steps_after) == SAVE_EVERY + 1 and max(steps_after) == STEPS  # continues, not restarts

    def rates(text: str) -> dict[int, float]:  # the last logged rate of each step
        return {int(step): float(lr) for step, lr in re.findall(r"\bstep:(\d+)\b.*?\blr:(\S+)", text)}

    # The warm-up and the peak held to step 4 (the constant first run), then, resumed from its checkpoint, the
    # cosine tail down to zero.
    peak = rates(first)[SAVE_EVERY]
    assert rates(first)[1] == pytest.approx(peak / 2, rel=0.05), first[-3000:]
    tail = [rates(resumed)[step] for step in range(SAVE_EVERY + 1, STEPS + 1)]
    assert tail == pytest.approx([peak * f for f in (0.854, 0.5, 0.146, 0.0)], rel=0.05, abs=1e-12), tail
    assert sorted(cell.checkpoints()) == [4, 8]
    # `--budget-min` times a run's steps from the checkpoints lerobot-train writes: here one per run.
    assert grid_budget.time_steps(cell, after=0).seconds_per_step > 0
    with pytest.raises(UserError, match=rf"after step {SAVE_EVERY} saved 1 checkpoint\(s\) \[{STEPS}\]"):
        grid_budget.time_steps(cell, after=SAVE_EVERY)


@pytest.mark.slow
def test_grid_evaluates_test_and_train_rows(grid_runs):
    runs, cell, logs = grid_runs
    assert logs["run2"][0] == 0, logs["run2"][1][-4000:]
    assert cell.is_done() and cell.status()["status"] == DONE
    assert sorted(cell.evals()) == [("test", STEPS), ("train", STEPS)]
    for split in ("test", "train"):
        info = json.loads((cell.eval_dir(split, STEPS) / "eval_info.json").read_text())
        # Exactly the episodes asked for, once each: an evaluation a kill interrupted was redone from scratch.
        assert info["overall"]["n_episodes"] == 2 and len(info["per_task"][0]["metrics"]["successes"]) == 2
        assert len(list((cell.eval_dir(split, STEPS) / "videos").rglob("*.mp4"))) == 2
        # beside it, what the grid ran: seeds, episodes, sampler (--eval-arg overrides the checkpoint's), step
        provenance = json.loads((cell.eval_dir(split, STEPS) / "provenance.json").read_text())
        first = 100000 if split == "test" else 0
        assert provenance["seeds"] == {"first": first, "last": first + 1} and provenance["n_episodes"] == 2
        assert provenance["checkpoint_step"] == STEPS and provenance["sampler"]["num_inference_steps"] == 4
        assert isinstance(provenance["sampler"]["noise_scheduler_type"], str) and provenance["device"] == "cpu"
        assert provenance["initial_states"]["kind"] == ("seeds" if split == "test" else "dataset initial states")
        log = (cell.logs_dir / f"eval_{split}_step_{STEPS:06d}.log").read_text()
        assert ("--seed=100000" in log) == (split == "test")
        assert ("--env.init_states_path=" in log) == (split == "train")
    for text in [p.read_text() for p in cell.logs_dir.glob("*.log")] + [logs["run1"], logs["run2"][1]]:
        assert TOKEN not in text


@pytest.mark.slow
def test_second_run_skips_the_finished_cell(grid_runs):
    runs, cell, logs = grid_runs
    code, output = logs["run3"]
    assert code == 0, output[-3000:]
    assert "lift/resnet18/scratch: skipped" in output and "1 skipped" in output
    train_runs = (cell.logs_dir / "train.log").read_text().count("===== 20")
    eval_runs = (cell.logs_dir / f"eval_test_step_{STEPS:06d}.log").read_text().count("===== 20")
    # Kill 3 always interrupts an evaluation. Kill 2 lands in the resumed training (then the finishing run
    # trains again if it landed before the last checkpoint) or, on a fast machine, in the evaluation after
    # it (one evaluation more). The skipped run started nothing.
    assert (train_runs, eval_runs) in {(2, 2), (3, 2), (2, 3)}, (train_runs, eval_runs)


@pytest.mark.slow
def test_report_of_the_grid(grid_runs):
    runs, cell, logs = grid_runs
    code, output = logs["report"]
    assert code == 0, output[-3000:]
    md = (runs / "report" / "report.md").read_text()
    test_row = next(line for line in md.splitlines() if line.startswith("| Lift | ResNet18 | Test |"))
    assert re.search(r"\| 0\.\d\d \[0\.\d\d, \d\.\d\d\] \(\d/2\) · paper 1\.00 \| Imagenet-1k \| 11\.7M \|", test_row)
    assert "not run · paper 1.00" in test_row  # frozen and finetune were not part of this grid
    assert f"- Lift: {STEPS} steps, rollouts per checkpoint: test 2, train 2" in md
    # what the saved policy departs from the paper's literal settings in, read from its config
    assert "- state/action normalization `diffusion_policy` (ResNet18 scratch)" in md
    assert re.findall(r"\]\(([^)]+\.mp4)\)", md)
    for name in ("lift_resnet18_scratch.png", "overview.png"):
        assert (runs / "report" / "plots" / name).read_bytes()[:4] == b"\x89PNG"
    rows = (runs / "report" / "table_i.csv").read_text().splitlines()
    assert rows[0].startswith("Task,Architecture,Split,No Pretrained,Dataset,Parameters,Frozen,Finetuning")
    assert len(rows) == 3


def fake_checkpoint(cell: Cell, step: int) -> Path:
    path = cell.train_dir / "checkpoints" / f"{step:06d}"
    for name in ("config.json", "model.safetensors", "train_config.json"):
        (path / "pretrained_model").mkdir(parents=True, exist_ok=True)
        (path / "pretrained_model" / name).write_text("{}")
    (path / "training_state").mkdir(exist_ok=True)
    (path / "training_state" / "training_step.json").write_text(json.dumps({"step": step}))
    last = path.parent / "last"
    if last.is_symlink():
        last.unlink()
    last.symlink_to(path.name)
    return path


def test_checkpoints_newer_than_last_are_partial(tmp_path):
    cell = Cell(tmp_path, "lift", "resnet18", "scratch")
    fake_checkpoint(cell, 2)
    fake_checkpoint(cell, 4)
    (cell.train_dir / "checkpoints" / "last").unlink()
    (cell.train_dir / "checkpoints" / "last").symlink_to("000002")  # 4 was being written when killed
    assert sorted(cell.checkpoints()) == [2]
    assert [p.name for p in cell.partial_checkpoints()] == ["000004"]


def test_finished_evals_are_not_redone(tmp_path, lift_dataset):
    """An interrupted evaluation is redone from scratch; one with eval_info.json is kept."""
    plan = plan_for(tmp_path, lift_dataset, "--encoders", "resnet18", "--regimes", "scratch", "--steps", "4",
                    "--save-every", "2", "--eval-episodes", "2")  # fmt: skip
    calls = tmp_path / "calls.txt"
    fake_eval = tmp_path / "fake-lerobot-eval"
    fake_eval.write_text(
        f"#!{sys.executable}\nimport json, pathlib, sys\n"
        f"open({str(calls)!r}, 'a').write(' '.join(sys.argv[1:]) + '\\n')\n"
        "out = pathlib.Path(next(a.split('=', 1)[1] for a in sys.argv if a.startswith('--output_dir=')))\n"
        "out.mkdir(parents=True, exist_ok=True)\n"
        "info = {'overall': {'n_episodes': 2, 'pc_success': 50.0, 'avg_max_reward': 0.5}}\n"
        "(out / 'eval_info.json').write_text(json.dumps(info))\n"
    )
    fake_eval.chmod(0o755)
    plan.scripts["lerobot-eval"] = str(fake_eval)
    cell = plan.cells[0]
    for step in (2, 4):
        fake_checkpoint(cell, step)
    done = cell.eval_dir("test", 2)
    done.mkdir(parents=True)
    (done / "eval_info.json").write_text("{}")
    interrupted = cell.eval_dir("train", 2)
    (interrupted / "videos").mkdir(parents=True)
    status, message = grid_runner.eval_cell(plan, cell, grid_runner.Progress(1, enabled=False), dict(os.environ))
    assert (status, message) == ("", "")
    runs = calls.read_text().splitlines()
    assert len(runs) == 3 and not any("test_step_000002" in r for r in runs)  # (test, 2) was finished
    assert (done / "eval_info.json").read_text() == "{}"
    assert not (interrupted / "videos").exists() and (interrupted / "eval_info.json").is_file()
    assert sorted(cell.evals()) == [("test", 2), ("test", 4), ("train", 2), ("train", 4)]
    grid_runner.eval_cell(plan, cell, grid_runner.Progress(1, enabled=False), dict(os.environ))
    assert len(calls.read_text().splitlines()) == 3  # all finished: nothing is run again


FAKE_TRAIN = """
import json, os, pathlib, sys
args = dict(a[2:].split("=", 1) for a in sys.argv[1:] if a.startswith("--") and "=" in a)
open(os.environ["FAKE_CALLS"], "a").write(" ".join(sys.argv[1:]) + "\\n")
root = pathlib.Path(args["output_dir"]) / "checkpoints"
steps, every = int(args["steps"]), int(args["save_freq"])
for step in sorted({*range(every, steps + 1, every), steps}):
    print(f"step:{step} loss:0.1", flush=True)
    ckpt = root / f"{step:06d}"
    (ckpt / "pretrained_model").mkdir(parents=True)
    (ckpt / "training_state").mkdir()
    policy = {"type": "diffusion_dinov3", "noise_scheduler_type": "DDIM", "num_inference_steps": 10, "device": "cpu"}
    (ckpt / "pretrained_model" / "config.json").write_text(json.dumps(policy))
    (ckpt / "pretrained_model" / "model.safetensors").write_text("")
    train = {"seed": int(args.get("seed", 42)), "policy": policy, "wandb": {"enable": False}}
    (ckpt / "pretrained_model" / "train_config.json").write_text(json.dumps(train))
    (ckpt / "training_state" / "training_step.json").write_text(json.dumps({"step": step}))
    if (root / "last").is_symlink():
        (root / "last").unlink()
    (root / "last").symlink_to(ckpt.name)
print("End of training", flush=True)
"""
# Successes per checkpoint: step // 2 + 2 x the training seed, at most the episodes (seed 0: 1, 2; seed 1: 3, 4).
FAKE_EVAL = """
import json, os, pathlib, sys
args = dict(a[2:].split("=", 1) for a in sys.argv[1:] if a.startswith("--") and "=" in a)
open(os.environ["FAKE_CALLS"], "a").write(" ".join(sys.argv[1:]) + "\\n")
model = pathlib.Path(args["policy.path"])
step = json.loads((model.parent / "training_state" / "training_step.json").read_text())["step"]
seed = json.loads((model / "train_config.json").read_text())["seed"]
n = int(args["eval.n_episodes"])
successes = min(n, step // 2 + 2 * seed)
out = pathlib.Path(args["output_dir"])
out.mkdir(parents=True, exist_ok=True)
overall = {"n_episodes": n, "pc_success": 100.0 * successes / n, "avg_max_reward": successes / n}
(out / "eval_info.json").write_text(json.dumps({"overall": overall}))
"""


def fake_scripts(tmp_path: Path) -> dict[str, str]:
    """Stand-ins for lerobot-train (checkpoints as LeRobot lays them out) and lerobot-eval (an eval_info.json)."""
    scripts = {}
    for name, body in (("lerobot-train", FAKE_TRAIN), ("lerobot-eval", FAKE_EVAL)):
        path = tmp_path / f"fake-{name}"
        path.write_text(f"#!{sys.executable}{body}")
        path.chmod(0o755)
        scripts[name] = str(path)
    return scripts


def test_a_seeded_grid_reports_each_seed_and_their_aggregate(tmp_path, lift_dataset, monkeypatch):
    """`grid --seeds 0,1` trains the cell once per seed (lerobot-train --seed=K, in seed<K>/), records each
    evaluation's provenance, and the report shows every seed's final / max / mean-of-last-k and their aggregate."""
    from lerobot_dinov3.stats import t_interval, wilson_interval

    monkeypatch.setattr(grid_cli, "find_scripts", lambda args: fake_scripts(tmp_path))
    calls = tmp_path / "calls.txt"
    monkeypatch.setenv("FAKE_CALLS", str(calls))
    runs = tmp_path / "runs"
    argv = ["grid", "--tasks", "lift", "--encoders", "resnet18", "--regimes", "scratch", "--dataset",
            f"lift={lift_dataset}", "--out", str(runs), "--steps", "4", "--save-every", "2", "--eval-episodes", "4",
            "--seeds", "0,1", "--no-progress", "--eval-arg=--policy.num_inference_steps=5"]  # fmt: skip
    code, output = main_captured(argv)
    assert code == 0, output
    assert "2 done" in output
    trains = [line for line in calls.read_text().splitlines() if "--config_path=" in line]
    assert len(trains) == 2 and all(f"--seed={k}" in t and f"scratch/seed{k}/train" in t for k, t in enumerate(trains))
    cells = [Cell(runs.resolve(), "lift", "resnet18", "scratch", seed) for seed in (0, 1)]
    assert all(cell.is_done() for cell in cells)
    assert json.loads((runs / "grid.json").read_text())["cells"] == [["lift", "resnet18", "scratch", 0],
                                                                     ["lift", "resnet18", "scratch", 1]]  # fmt: skip
    code, status = main_captured(["grid", "--status", str(runs)])
    assert code == 0 and re.search(r"lift/resnet18/scratch/seed1 +done +4 steps; test success 4/4", status), status

    # provenance.json beside every eval_info.json: what ran, read from the command and the checkpoint
    test = json.loads((cells[1].eval_dir("test", 4) / "provenance.json").read_text())
    assert test["seeds"] == {"first": 100000, "last": 100003} and test["n_episodes"] == 4
    assert test["initial_states"] == {"kind": "seeds"} and test["checkpoint_step"] == 4 and test["training_seed"] == 1
    assert test["sampler"] == {"noise_scheduler_type": "DDIM", "num_inference_steps": 5}  # --eval-arg overrides
    assert test["code_revision"] and test["machine"]["cpu"] and test["device"] == "cpu"
    train = json.loads((cells[0].eval_dir("train", 2) / "provenance.json").read_text())
    assert train["seeds"] == {"first": 0, "last": 1} and train["n_episodes"] == 2
    assert train["initial_states"]["kind"] == "dataset initial states" and train["initial_states"]["stored"] == 2

    code, output = main_captured(["report", str(runs), "--no-plots", "--last-k", "10"])
    assert code == 0, output
    md = (runs / "report" / "report.md").read_text()
    # Table I: the final checkpoints' test episodes of both seeds pooled (2/4 and 4/4)
    low, high = wilson_interval(6, 8)
    assert f"0.75 [{low:.2f}, {high:.2f}] (6/8, 2 seeds) · paper 1.00" in md
    assert "- Lift test rows: 4 episodes from seeds 100000-100003; sampler DDIM, 5 steps" in md
    rows = {(r["split"], r["seed"]): r for r in csv.DictReader((runs / "report" / "seeds.csv").open())}
    assert sorted(rows) == [("test", "0"), ("test", "1"), ("test", "all"), ("train", "0"), ("train", "1"),
                            ("train", "all")]  # fmt: skip
    seed0, seed1, both = rows[("test", "0")], rows[("test", "1")], rows[("test", "all")]
    assert (float(seed0["final"]), float(seed0["max"]), float(seed0["mean_last_k"])) == (0.5, 0.5, 0.375)
    assert (float(seed1["final"]), float(seed1["max"]), float(seed1["mean_last_k"])) == (1.0, 1.0, 0.875)
    assert float(both["final"]) == 0.75 and both["final_interval"] == "Wilson, 6/8 pooled"
    assert (float(both["final_ci_low"]), float(both["final_ci_high"])) == pytest.approx((low, high), abs=1e-4)
    assert float(both["mean_last_k"]) == 0.625 and float(both["mean_last_k_sd"]) == pytest.approx(0.3536, abs=1e-4)
    t_low, _ = t_interval([0.375, 0.875])
    assert float(both["mean_last_k_ci_low"]) == pytest.approx(max(0.0, t_low), abs=1e-4)
    assert both["last_k_checkpoints"] == "2" and both["paper"] == "1.00"
    # the Markdown: one row per seed, then the aggregate over both
    seed_lines = [line for line in md.splitlines() if line.startswith("| Lift | ResNet18 | No Pretrained | test |")]
    assert [line.split(" | ")[5] for line in seed_lines] == ["0", "1", "**all 2**"]
    assert "0.75 ± 0.35 [" in seed_lines[2] and "(Wilson, 6/8 pooled)" in seed_lines[2] and "t over seeds" in md
    cells_csv = list(csv.DictReader((runs / "report" / "cells.csv").open()))
    assert {(r["seed"], r["eval_seeds"]) for r in cells_csv if r["split"] == "test"} == {("0", "100000-100003"),
                                                                                          ("1", "100000-100003")}  # fmt: skip
    # k is the report's: with the last 1 checkpoint, the mean of the last k is the final checkpoint
    main_captured(["report", str(runs), "--no-plots", "--last-k", "1"])
    rows = {(r["split"], r["seed"]): r for r in csv.DictReader((runs / "report" / "seeds.csv").open())}
    assert float(rows[("test", "all")]["mean_last_k"]) == 0.75


def test_a_finished_cell_asked_for_more_steps_trains_on(tmp_path, lift_dataset, monkeypatch):
    """A run grows across sessions: more steps on a finished cell resume it from its last checkpoint (and
    keep its evaluations); the same or fewer steps leave it finished."""
    ran = []

    def fake_train(plan, cell, progress, env):
        ran.append(("train", cell.status()["status"]))
        fake_checkpoint(cell, plan.steps[cell.task])
        return "", ""

    monkeypatch.setattr(grid_runner, "train_cell", fake_train)
    monkeypatch.setattr(grid_runner, "eval_cell", lambda plan, cell, progress, env: ran.append(("eval",)) or ("", ""))
    said = []
    progress = grid_runner.Progress(1, enabled=False)
    monkeypatch.setattr(progress, "write", said.append)

    def plan_of(steps: int):
        return plan_for(tmp_path, lift_dataset, "--encoders", "resnet18", "--regimes", "scratch", "--steps",
                        str(steps), "--save-every", "4", "--eval-every", "4")  # fmt: skip

    plan = plan_of(8)
    cell = plan.cells[0]
    last = fake_checkpoint(cell, 4)
    saved = {"scheduler": {"type": "diffuser", "name": "cosine", "num_warmup_steps": 500}}
    (last / "pretrained_model" / "train_config.json").write_text(json.dumps(saved))
    cell.mark_done(steps=4, eval_steps=[4])

    assert grid_runner.run_cell(plan, cell, progress, {}) == DONE
    assert ran == [("train", PENDING), ("eval",)]  # reopened before training: a kill now leaves it resumable
    assert cell.status()["steps"] == 8 and cell.status()["eval_steps"] == [4, 8]
    assert any("finished earlier with 4 steps; training on to 8" in s for s in said)
    assert any("(cosine)" in s and "jumps" in s for s in said)  # a step-dependent schedule is called out
    resume = grid_plan.train_command(plan, cell, cell.checkpoints()[4])
    assert "--resume=true" in resume and "--steps=8" in resume

    assert grid_runner.run_cell(plan, cell, progress, {}) == "skipped" and len(ran) == 2
    fewer = plan_of(4)
    assert grid_runner.run_cell(fewer, fewer.cells[0], progress, {}) == "skipped" and len(ran) == 2
    assert "finished earlier with 8 steps (asked: 4)" in said[-1] and "delete" in said[-1]
    assert grid_runner.wants_more_steps(plan_of(12), cell) and not grid_runner.wants_more_steps(plan, cell)

    # Refused before any training: evaluations planned at steps it has no checkpoint of, or no final checkpoint.
    odd = plan_for(tmp_path, lift_dataset, "--encoders", "resnet18", "--regimes", "scratch", "--steps", "12",
                   "--save-every", "3", "--eval-every", "3")  # fmt: skip
    assert grid_runner.run_cell(odd, cell, progress, {}) == "skipped" and len(ran) == 2 and cell.is_done()
    assert "evaluations are planned at steps [3, 6]" in said[-1] and "[4, 8]" in said[-1]
    shutil.rmtree(cell.train_dir / "checkpoints" / "000008")
    (cell.train_dir / "checkpoints" / "last").unlink()
    (cell.train_dir / "checkpoints" / "last").symlink_to("000004")
    assert grid_runner.run_cell(plan_of(12), cell, progress, {}) == "skipped" and len(ran) == 2
    assert "step-8 checkpoint is gone" in said[-1]


def test_train_only_trains_and_leaves_the_cell_to_a_later_call(tmp_path, lift_dataset, monkeypatch, capsys):
    """--train-only (a recipe timing its first steps): trained, not evaluated, not finished; the next call
    without it trains on to its steps and evaluates."""
    ran = []

    def fake_train(plan, cell, progress, env):
        ran.append(("train", plan.steps[cell.task]))
        fake_checkpoint(cell, plan.steps[cell.task])
        return "", ""

    monkeypatch.setattr(grid_runner, "train_cell", fake_train)
    monkeypatch.setattr(grid_runner, "eval_cell", lambda plan, cell, progress, env: ran.append(("eval",)) or ("", ""))
    monkeypatch.setattr(grid_plan, "find_scripts", lambda args: {})
    argv = ["grid", "--tasks", "lift", "--encoders", "resnet18", "--regimes", "scratch", "--dataset",
            f"lift={lift_dataset}", "--out", str(tmp_path / "runs"), "--no-progress", "--splits", "test"]  # fmt: skip
    assert main([*argv, "--steps", "4", "--save-every", "2", "--train-only"]) == 0
    cell = Cell(tmp_path / "runs", "lift", "resnet18", "scratch")
    assert ran == [("train", 4)] and not cell.is_done()
    assert cell.status()["status"] == PENDING and "not evaluated (--train-only)" in cell.status()["message"]
    assert "1 trained" in capsys.readouterr().out
    assert main([*argv, "--dry-run", "--steps", "4", "--train-only"]) == 0
    assert "not evaluated (--train-only)" in capsys.readouterr().out
    assert main([*argv, "--steps", "8", "--save-every", "4"]) == 0
    assert ran == [("train", 4), ("train", 8), ("eval",)] and cell.is_done() and cell.status()["steps"] == 8


def test_prune_training_state_keeps_policies_and_the_last_resume_point(tmp_path):
    cell = Cell(tmp_path, "lift", "resnet18", "scratch")
    for step in (2, 4):
        path = fake_checkpoint(cell, step)
        (path / "training_state" / "optimizer_state.safetensors").write_text("x")
    grid_runner.prune_training_state(cell)
    first, last = cell.train_dir / "checkpoints" / "000002", cell.train_dir / "checkpoints" / "000004"
    assert sorted(p.name for p in (first / "training_state").iterdir()) == ["training_step.json"]
    assert (last / "training_state" / "optimizer_state.safetensors").is_file()
    assert (first / "pretrained_model" / "model.safetensors").is_file() and sorted(cell.checkpoints()) == [2, 4]


@pytest.mark.slow
@pytest.mark.parametrize(
    "damaged", ["pretrained_model/model.safetensors", "training_state/optimizer_state.safetensors"]
)
def test_a_torn_checkpoint_is_not_resumed_from(grid_runs, tmp_path, damaged):
    """A checkpoint whose files do not all load (a kill mid-save, a damaged copy) is moved aside, never
    deleted, and the run resumes from the one before; with none left the cell fails instead of starting over."""
    from lerobot_dinov3.grid.runner import resume_point, train_cell

    _, finished, _ = grid_runs
    cell = Cell(tmp_path / "runs", "lift", "resnet18", "scratch")
    shutil.copytree(finished.train_dir, cell.train_dir, symlinks=True)
    shutil.copytree(finished.eval_dir("test", STEPS), cell.eval_dir("test", STEPS))
    torn = cell.train_dir / "checkpoints" / f"{STEPS:06d}" / damaged
    torn.write_bytes(torn.read_bytes()[: torn.stat().st_size // 3])
    said = []
    assert resume_point(cell, said.append) == cell.train_dir / "checkpoints" / f"{SAVE_EVERY:06d}"
    assert sorted(cell.checkpoints()) == [SAVE_EVERY]  # `last` now names the previous checkpoint
    assert not torn.parent.parent.exists() and len(said) == 1 and damaged.split("/")[-1] in said[0]
    aside = cell.train_dir / "damaged_checkpoints" / f"{STEPS:06d}"
    assert (aside / damaged).is_file() and str(aside) in said[0]  # kept, for a look or a rescue
    # its evaluation went with it: the weights it measured are no longer the cell's
    assert not cell.eval_dir("test", STEPS).exists()
    assert (cell.train_dir / "damaged_checkpoints" / f"test_step_{STEPS:06d}" / "eval_info.json").is_file()

    first = cell.train_dir / "checkpoints" / f"{SAVE_EVERY:06d}" / damaged
    first.write_bytes(b"")
    assert resume_point(cell, said.append) is None and cell.checkpoints() == {}
    assert (cell.train_dir / "damaged_checkpoints" / f"{SAVE_EVERY:06d}" / damaged).is_file()
    # and training does not start over from scratch on its own: the cell fails, saying where they are
    from types import SimpleNamespace

    status, message = train_cell(SimpleNamespace(steps={"lift": STEPS}), cell, grid_runner.Progress(1, False), {})
    assert status == FAILED and "damaged_checkpoints" in message and "delete" in message
    assert (cell.train_dir / "damaged_checkpoints").is_dir()


@pytest.mark.slow
def test_a_training_run_is_ended_only_once_nothing_is_left_but_exiting(grid_runs, tmp_path):
    """What `--train-exit-grace` waits for: the final checkpoint published and whole, and no push to the Hub or
    Weights & Biases upload still to come after the end-of-training line."""
    from lerobot_dinov3.grid.runner import _nothing_left_but_exit

    _, finished, _ = grid_runs
    cell = Cell(tmp_path / "runs", "lift", "resnet18", "scratch")
    shutil.copytree(finished.train_dir, cell.train_dir, symlinks=True)
    assert _nothing_left_but_exit(cell, STEPS)
    assert not _nothing_left_but_exit(cell, 2 * STEPS)  # not its final checkpoint yet
    config_path = cell.train_dir / "checkpoints" / "last" / "pretrained_model" / "train_config.json"
    original = json.loads(config_path.read_text())
    for section, key in (("policy", "push_to_hub"), ("wandb", "enable")):
        config = json.loads(json.dumps(original))
        config[section][key] = True
        config_path.write_text(json.dumps(config))
        assert not _nothing_left_but_exit(cell, STEPS), (section, key)
    config_path.write_text(json.dumps(original))
    last = cell.train_dir / "checkpoints" / "last"
    last.unlink()
    last.symlink_to(f"{SAVE_EVERY:06d}")  # the final checkpoint is there but not yet published
    assert not _nothing_left_but_exit(cell, STEPS)
