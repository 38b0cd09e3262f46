"""The grid on a cluster: the cell lock, `--status`, the sbatch script submitit submits, and (slow) a 2-cell
grid as concurrent submitit jobs with 2 DDP processes each, one preempted and requeued mid-training.

SLURM itself is not here: the sbatch test puts stand-in `srun`/`sbatch` executables on PATH (submitit's
only contact with SLURM when submitting) that keep the script they are given; the jobs test runs the real
jobs through submitit's local executor, which requeues on the same signal and exit protocol.
"""

from __future__ import annotations

import contextlib
import csv
import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import psutil
import pytest
import torch

from conftest import subprocess_env, train_hooks_env
from lerobot_dinov3.grid.cell_lock import CellBusy, CellLock, holder
from lerobot_dinov3.grid.cells import FAILED, GRID_MANIFEST, PENDING, RUNNING, Cell, write_json_atomic
from test_experiments_grid import SAVE_EVERY, STEPS, grid_argv, main_captured


def test_a_cell_has_one_runner_and_a_dead_runner_leaves_no_lock(tmp_path):
    cell_dir = tmp_path / "cell"
    with CellLock(cell_dir, launcher="local"):
        info = holder(cell_dir)
        assert info["pid"] == os.getpid() and info["launcher"] == "local"
        with pytest.raises(CellBusy, match=r"local \(pid \d+ on "):
            with CellLock(cell_dir, launcher="slurm", job_id="7"):
                pytest.fail("a second runner got the lock")
    assert holder(cell_dir) is None

    # A runner that dies without cleaning up (SIGKILL, OOM, lost node): the kernel drops its lock.
    code = ("import sys, time; from lerobot_dinov3.grid.cell_lock import CellLock; "
            "CellLock(sys.argv[1], launcher='slurm', job_id='9').__enter__(); print('held', flush=True); time.sleep(120)")  # fmt: skip
    proc = subprocess.Popen([sys.executable, "-c", code, str(cell_dir)], stdout=subprocess.PIPE, text=True)
    try:
        assert proc.stdout.readline().strip() == "held"
        assert holder(cell_dir)["job_id"] == "9"
        with pytest.raises(CellBusy, match="slurm job 9"):
            CellLock(cell_dir, launcher="local").__enter__()
    finally:
        proc.kill()
        proc.wait()
    assert holder(cell_dir) is None
    with CellLock(cell_dir, launcher="local"):
        assert holder(cell_dir)["launcher"] == "local"


def test_a_cell_being_run_elsewhere_is_skipped_untouched(tmp_path, real_lift_dataset):
    runs = tmp_path / "runs"
    cell = Cell(runs, "lift", "resnet18", "scratch")
    with CellLock(cell.dir, launcher="slurm", job_id="31"):
        code, output = main_captured(grid_argv(real_lift_dataset, runs) + ["--no-progress"])
    assert code == 1, output
    assert "lift/resnet18/scratch: skipped: " in output and "slurm job 31" in output and "1 busy" in output
    assert not cell.train_dir.exists() and not cell.status_file.exists()


def test_status_reads_the_run_directory(tmp_path, capsys):
    from lerobot_dinov3.cli import main

    runs = tmp_path / "runs"
    done, failed, running, pending, interrupted, not_run = (
        Cell(runs, "lift", encoder, regime) for encoder in ("resnet18", "dinov3_vits16")
        for regime in ("scratch", "frozen", "finetune"))  # fmt: skip
    done.mark_done(steps=8)
    failed.set_status(FAILED, f"lerobot-train exited with 1 (CUDA out of memory); see {failed.logs_dir / 'train.log'}")
    running.set_status(RUNNING, "training to step 8")
    pending.set_status(PENDING, "submitted as job 77", job_id="77", launcher="slurm")
    write_json_atomic(runs / "jobs.json", {pending.name: {"job_id": "77", "launcher": "slurm"}})
    interrupted.set_status(RUNNING, "evaluating test rows at step 8")
    write_json_atomic(runs / GRID_MANIFEST, {"cells": [[c.task, c.encoder, c.regime] for c in (
        done, failed, running, pending, interrupted, not_run)]})  # fmt: skip
    with CellLock(running.dir, launcher="slurm", job_id="78"):
        assert main(["grid", "--status", str(runs)]) == 0
    lines = {line.split()[0]: line for line in capsys.readouterr().out.splitlines() if line.startswith("lift/")}
    assert re.search(r"done\s+8 steps", lines[done.name])
    assert "failed" in lines[failed.name] and "CUDA out of memory" in lines[failed.name]
    assert str(failed.logs_dir / "train.log") in lines[failed.name]
    assert re.search(
        r"running\s+slurm job 78 \(pid \d+ on .*training to step 8; no checkpoint yet", lines[running.name]
    )
    # sacct is not installed here: the directory's answer, and the cluster's state said to be unknown.
    assert (
        "pending" in lines[pending.name]
        and "job 77" in lines[pending.name]
        and "SLURM state: UNKNOWN" in lines[pending.name]
    )
    assert "interrupted" in lines[interrupted.name] and "run the grid command again" in lines[interrupted.name]
    assert "not run" in lines[not_run.name]


def _fake_slurm(bin_dir: Path, capture: Path) -> None:
    bin_dir.mkdir()
    (bin_dir / "srun").write_text("#!/bin/sh\nexit 0\n")
    (bin_dir / "sbatch").write_text(f'#!/bin/sh\ncp "$1" "{capture}"\necho "Submitted batch job 4242"\n')
    for name in ("srun", "sbatch"):
        (bin_dir / name).chmod(0o755)


def test_slurm_submission_is_the_sbatch_script_submitit_writes(tmp_path, real_lift_dataset, monkeypatch):
    runs, capture = tmp_path / "runs", tmp_path / "submitted.sh"
    _fake_slurm(tmp_path / "bin", capture)
    monkeypatch.setenv("PATH", f"{tmp_path / 'bin'}{os.pathsep}{os.environ['PATH']}")
    argv = grid_argv(real_lift_dataset, runs) + [
        "--launcher", "slurm", "--partition", "gpu", "--processes", "2", "--gpus-per-cell", "2", "--cpus-per-cell", "12",
        "--mem-gb", "48",
        "--time-min", "120", "--signal-delay-s", "300", "--sbatch", "account=robots", "--sbatch", "constraint=a100",
        "--job-setup", "module load cuda/12.4", "--no-progress"]  # fmt: skip

    code, dry = main_captured(argv + ["--dry-run"])
    assert code == 0, dry
    assert not capture.exists()  # a dry run submits nothing
    code, output = main_captured(argv)
    assert code == 0, output
    assert "lift/resnet18/scratch: submitted as job 4242" in output and "grid --status" in output

    script = capture.read_text()
    assert script.strip() in dry  # what --dry-run shows is what was submitted
    for line in ("#SBATCH --partition=gpu", "#SBATCH --gpus-per-node=2", "#SBATCH --cpus-per-task=12",
                 "#SBATCH --mem=48GB", "#SBATCH --time=120", "#SBATCH --signal=USR2@300", "#SBATCH --account=robots",
                 "#SBATCH --constraint=a100", "#SBATCH --job-name=lerobot-dinov3:lift/resnet18/scratch",
                 "#SBATCH --nodes=1", "#SBATCH --ntasks-per-node=1", "module load cuda/12.4"):  # fmt: skip
        assert line in script.splitlines(), (line, script)
    assert re.search(r"srun .* -u -m submitit\.core\._submit .*\.submitit/%j", script)
    assert (runs / ".submitit" / "4242" / "4242_submitted.pkl").is_file()
    cell = Cell(runs, "lift", "resnet18", "scratch")
    assert cell.status()["status"] == PENDING and cell.status()["job_id"] == "4242"
    assert json.loads((runs / "jobs.json").read_text())[cell.name]["job_id"] == "4242"


@pytest.mark.parametrize("extra, message", [
    (["--launcher", "local", "--partition", "gpu"], "apply to --launcher slurm"),
    (["--launcher", "slurm", "--sbatch", "account"], "--sbatch expects KEY=VALUE"),
    (["--launcher", "slurm", "--time-min", "2", "--signal-delay-s", "300"], "must be shorter than --time-min"),
    (["--processes", "0"], "--processes must be positive"),
])  # fmt: skip
def test_bad_cluster_flags(tmp_path, real_lift_dataset, extra, message):
    code, output = main_captured(grid_argv(real_lift_dataset, tmp_path / "runs") + extra)
    assert code == 2 and message in output, output


# ---- slow: real jobs -----------------------------------------------------------------------------------


def _two_cells(dataset: Path, runs: Path, pretrained: Path) -> list[str]:
    """lift/resnet18/scratch and lift/resnet18/frozen (the tiny saved ResNet), test rows only."""
    argv = grid_argv(dataset, runs)
    argv[argv.index("--regimes") + 1] = "scratch,frozen"
    return argv + [f"--pretrained=resnet18={pretrained}", "--splits", "test", "--no-progress"]


CELLS = (("resnet18", "scratch"), ("resnet18", "frozen"))
EXIT_GRACE_S = 3


def _report_rows(runs: Path) -> list[dict]:
    code, output = main_captured(["report", str(runs), "--no-plots"])
    assert code == 0, output
    return list(csv.DictReader((runs / "report" / "cells.csv").open()))


def _preempt(job_pid: int, cell: Cell) -> None:
    """Preempt a running cell's job as SLURM does: SIGUSR2 to the job, and its processes killed once it has
    requeued itself. The training processes, held after their first checkpoint, are also stopped (SIGSTOP) so
    that nothing of theirs runs while the signal is being handled."""
    training = [p for child in psutil.Process(job_pid).children() for p in child.children(recursive=True)]
    for proc in training:
        proc.send_signal(signal.SIGSTOP)
    os.kill(job_pid, signal.SIGUSR2)
    deadline = time.monotonic() + 120
    while cell.status().get("status") != PENDING and time.monotonic() < deadline:
        time.sleep(0.05)
    for proc in training:
        with contextlib.suppress(psutil.NoSuchProcess):
            proc.kill()


@pytest.fixture(scope="module")
def cluster_runs(tmp_path_factory, real_lift_dataset, pretrained_dirs):
    """The 2 cells as submitit-local jobs with --processes 2, the ResNet scratch cell preempted (SIGUSR2, as
    SLURM signals a job) once its first checkpoint exists, the frozen cell's DDP run hanging at its exit (as
    a gloo teardown now and then does) until the grid ends it."""
    root = tmp_path_factory.mktemp("grid_jobs")
    jobs_runs = root / "jobs"
    scratch, frozen = (Cell(jobs_runs, "lift", encoder, regime) for encoder, regime in CELLS)
    argv = _two_cells(real_lift_dataset, jobs_runs, pretrained_dirs["resnet18"])
    seen = {"both_running": False, "preempted_at": None}
    held = root / "held_at"  # the scratch cell's training stops at its first checkpoint until preempted
    hold = train_hooks_env(hold=held, hold_under=scratch.dir, hang_at_exit_under=frozen.dir)
    with (root / "jobs.log").open("w") as log:
        proc = subprocess.Popen([sys.executable, "-m", "lerobot_dinov3.cli", *argv, "--launcher", "submitit-local",
                                 "--processes", "2", "--batch-size", "4", "--train-exit-grace", str(EXIT_GRACE_S)],
                                env=subprocess_env(**hold),
                                stdout=log, stderr=subprocess.STDOUT, start_new_session=True)  # fmt: skip
        try:
            deadline = time.monotonic() + 600
            while proc.poll() is None and time.monotonic() < deadline:
                runners = holder(scratch.dir), holder(frozen.dir)
                seen["both_running"] |= all(r is not None for r in runners)
                if seen["preempted_at"] is None and runners[0] and held.is_file():
                    seen["preempted_at"] = sorted(scratch.checkpoints())
                    _preempt(runners[0]["pid"], scratch)
                time.sleep(0.1)
            proc.wait(timeout=max(1.0, deadline - time.monotonic()))
        finally:
            if proc.poll() is None:
                os.killpg(proc.pid, signal.SIGKILL)
                proc.wait()
    seen["code"], seen["log"] = proc.returncode, (root / "jobs.log").read_text()
    seen["held_at"] = held.read_text() if held.is_file() else None
    seen["left_running"] = [p.info["cmdline"] for p in psutil.process_iter(["cmdline"])
                            if any(str(frozen.dir) in arg for arg in p.info["cmdline"] or ())]  # fmt: skip
    return jobs_runs, seen


@pytest.mark.slow
def test_cells_run_as_concurrent_jobs_and_a_preempted_one_resumes(cluster_runs, pretrained_dirs):
    from lerobot_dinov3.policy.modeling_diffusion_dinov3 import DiffusionDinov3Policy
    from test_policy_train_cli import backbone_weights, pretrained_reference

    runs, seen = cluster_runs
    assert seen["code"] == 0, seen["log"][-4000:]
    assert seen["both_running"], "the two cells never ran at the same time"
    assert seen["held_at"] and seen["held_at"].endswith(f"checkpoints/{SAVE_EVERY:06d}"), seen["held_at"]
    assert seen["preempted_at"] == [SAVE_EVERY], seen
    jobs = json.loads((runs / "jobs.json").read_text())
    assert len({entry["job_id"] for entry in jobs.values()}) == 2
    scratch = Cell(runs, "lift", "resnet18", "scratch")
    train_log = (scratch.logs_dir / "train.log").read_text()
    assert "===== interrupted; the command was terminated" in train_log
    assert f"===== grid: resuming from checkpoint {SAVE_EVERY:06d}" in train_log
    submitit_log = "".join(p.read_text() for p in (runs / ".submitit").rglob("*_log.*"))
    assert "Requeued job" in submitit_log
    for encoder, regime in CELLS:
        cell = Cell(runs, "lift", encoder, regime)
        assert cell.is_done(), cell.status()
        assert sorted(cell.evals()) == [("test", STEPS)]
        state = json.loads((cell.checkpoints()[STEPS] / "training_state" / "training_step.json").read_text())
        assert state["num_processes"] == 2 and state["step"] == STEPS
        assert holder(cell.dir) is None
    # --batch-size 4 over 2 processes: lerobot-train's 2 per process, the effective batch the grid planned for
    assert "Effective batch size: 2 x 2 = 4" in (scratch.logs_dir / "train.log").read_text()
    frozen = Cell(runs, "lift", "resnet18", "frozen")
    # The frozen cell's run did all its work and never exited: the grid ended it, and every process of it, and
    # went on to evaluate.
    frozen_log = (frozen.logs_dir / "train.log").read_text()
    assert f"===== the command had done its work but was still running {EXIT_GRACE_S} s later: ended it" in frozen_log
    assert "===== exit code 0" in frozen_log
    assert seen["left_running"] == [], seen["left_running"]
    # Two DDP processes train the frozen cell as one would: the backbone is untouched, the EMA has moved.
    policy = DiffusionDinov3Policy.from_pretrained(frozen.checkpoints()[STEPS] / "pretrained_model")
    assert int(policy.ema.step) == STEPS
    reference = pretrained_reference("resnet18", "frozen", pretrained_dirs)
    trained = backbone_weights(policy)  # one encoder for both cameras here (use_separate_rgb_encoder_per_camera=false)
    assert trained and all(torch.equal(reference[k], trained[k]) for k in trained)
    ema_unet = dict(policy.ema.model.named_parameters())["unet.final_conv.1.weight"]
    assert not torch.equal(ema_unet, dict(policy.diffusion.named_parameters())["unet.final_conv.1.weight"])


@pytest.mark.slow
def test_the_jobs_report_is_the_grid_report(cluster_runs):
    """Jobs leave what a local grid leaves (test_experiments_grid.py checks that report in detail): per cell,
    a test row for its final checkpoint, selected, beside the paper's figure, and the train row this test-only
    grid did not evaluate. 8 steps are far too few for any success to mean anything."""
    from lerobot_dinov3.report.tables import paper_text

    runs, _ = cluster_runs
    key = ["task", "encoder", "regime", "split", "status", "step", "selected", "n_episodes", "paper"]
    expected = [
        ["lift", "resnet18", regime, split, "done", *([str(STEPS), "yes", "2"] if split == "test" else ["", "", ""]),
         paper_text("lift", "resnet18", split, regime)]
        for regime in sorted(regime for _, regime in CELLS) for split in ("train", "test")
    ]  # fmt: skip
    rows = _report_rows(runs)
    assert [[r[k] for k in key] for r in rows] == expected
    assert all(0 <= int(r["successes"]) <= 2 for r in rows if r["split"] == "test")
    md = (runs / "report" / "report.md").read_text()
    assert "- ResNet18 frozen: torchvision's pretrained BatchNorm, held in eval mode (the paper: fresh GroupNorm)" in md
