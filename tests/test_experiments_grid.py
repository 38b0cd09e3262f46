"""`lerobot-dinov3 grid`: planning and commands (fast), and a real 1-cell grid end to end (slow).

The slow test runs the grid as a user would, in its own process group, on a tiny converted Lift dataset
whose initial states are real robosuite Lift states: it kills the whole group with SIGKILL once the first
checkpoint exists, re-runs (training resumes from that checkpoint, then lerobot-eval runs the test and
train rows), runs a third time (the finished cell is skipped), and checks the report's table and plots.
"""

from __future__ import annotations

import argparse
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
from lerobot_dinov3.experiments import grid_cli, grid_plan, grid_runner, time_budget
from lerobot_dinov3.experiments.cells import DONE, FAILED, PENDING, WEIGHTS_UNAVAILABLE, Cell

TOKEN = "hf_gridsecret_0123456789abcdef"


@pytest.fixture(scope="module")
def lift_dataset(tmp_path_factory) -> Path:
    """Tiny Lift-shaped dataset (10-d abs actions) with 2 stored initial states of Lift's 32-value size."""
    root = make_robomimic_like_dataset(tmp_path_factory.mktemp("grid_data") / "lift_tiny", episodes=2, frames=24)
    save_init_states(root, {0: np.zeros(32), 1: np.zeros(32)})
    return root


def grid_args(out: Path, *extra: str) -> argparse.Namespace:
    parser = argparse.ArgumentParser()
    grid_cli.add_arguments(parser)
    return parser.parse_args(["--out", str(out), *extra])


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
    save_init_states(root, {i: np.zeros(5) for i in range(3)})
    plan = grid_plan.make_plan(grid_args(tmp_path / "runs", "--tasks", "pusht", "--datasets-dir", str(tmp_path),
                                        "--encoders", "dinov3_vits16", "--regimes", "finetune", "--steps", "5"))  # fmt: skip
    plan.scripts = {"lerobot-train": "lerobot-train", "lerobot-eval": "lerobot-eval"}
    cell = plan.cells[0]
    assert plan.datasets["pusht"].root == root.resolve() and plan.episodes[("pusht", "train")] == 3
    train = grid_plan.train_command(plan, cell, None)
    assert train[1].endswith("configs/pusht_dinov3_vits16_finetune.json")
    assert "--policy.pretrained_encoder=facebook/dinov3-vits16-pretrain-lvd1689m" in train
    assert not any(a.startswith("--env.") for a in train)
    ev = grid_plan.eval_command(
        plan, cell, cell.train_dir / "checkpoints" / "000005", "train", cell.eval_dir("train", 5)
    )
    assert "--env.type=pusht_dp" in ev and f"--env.init_states_path={root.resolve()}" in ev
    assert not any(a.startswith(("--env.task", "--env.action_space")) for a in ev)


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
    assert code == 0
    out = capsys.readouterr().out
    assert "lift/resnet18/frozen: weights_unavailable" in out and "1 weights unavailable" in out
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
    from lerobot_dinov3.experiments.logged_run import run_logged

    env = {**os.environ, "HF_TOKEN": TOKEN}
    code = run_logged([sys.executable, "-c", f"print('token is {TOKEN}'); import sys; sys.exit(3)"],
                      tmp_path / "x.log", env)  # fmt: skip
    text = (tmp_path / "x.log").read_text()
    assert code == 3 and TOKEN not in text and "token is ***" in text and "exit code 3" in text


def test_a_command_is_not_waited_for_past_its_exit_or_its_work(tmp_path, monkeypatch):
    """A grandchild that keeps the output open after the command exits does not block the caller, and a
    command that has done its work but does not exit is ended, with what it started, after the grace."""
    import psutil

    from lerobot_dinov3.experiments import logged_run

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
    # A budgeted recipe times its steps from these lines, per lerobot-train run: here one checkpoint each.
    log = cell.logs_dir / "train.log"
    assert [sorted(run) for run in time_budget.checkpoint_times(log)] == [[SAVE_EVERY], [STEPS]]
    with pytest.raises(UserError, match=rf"logged 1 checkpoint\(s\) \[{STEPS}\]"):
        time_budget.newest_timing(log)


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
    from lerobot_dinov3.experiments.grid_runner import resume_point, train_cell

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
    from lerobot_dinov3.experiments.grid_runner import _nothing_left_but_exit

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
