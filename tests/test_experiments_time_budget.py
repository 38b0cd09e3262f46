"""A recipe with a wall-clock budget: the step timed from lerobot-train's checkpoint lines, and the most steps
that leave room for the training runs still to come and the evaluation. (That these lines are read from a real lerobot-train log is checked in
test_experiments_grid.py's end-to-end grid.)"""

from __future__ import annotations

import json

import pytest

from lerobot_dinov3.errors import UserError
from lerobot_dinov3.experiments import time_budget
from lerobot_dinov3.experiments.time_budget import Timing, newest_timing, steps_within_budget


def checkpoint_line(clock: str, step: int) -> str:
    return f"INFO 2026-12-23 {clock} ot_train.py:687 Checkpoint policy after step {step}\n"


def write_log(path, *runs: list[tuple[str, int]]):
    """One `=====` header per command, as run_logged writes them, then its checkpoint lines."""
    text = ""
    for n, run in enumerate(runs):
        text += f"\n===== 2026-12-23 10:0{n}:00 $ lerobot-train --steps=40\n"
        text += "INFO 2026-12-23 10:00:01 ot_train.py:641 step:10 smpl:320 loss:0.9 updt_s:2.9 data_s:0.1\n"
        text += "".join(checkpoint_line(clock, step) for clock, step in run)
    path.write_text(text)
    return path


def test_the_step_is_timed_over_the_newest_run(tmp_path):
    log = write_log(tmp_path / "train.log", [("10:01:00", 20), ("10:02:10", 40)])
    assert newest_timing(log) == Timing(20, 40, pytest.approx(70 / 20))
    # A later segment (resumed at 40, checkpoints every 100 and at its end): its first and last checkpoints.
    log = write_log(
        tmp_path / "segments.log",
        [("10:01:00", 20), ("10:02:10", 40)],
        [("10:10:00", 100), ("10:15:00", 200), ("10:17:00", 240)],
    )
    assert newest_timing(log) == Timing(100, 240, pytest.approx(420 / 140))


@pytest.mark.parametrize(
    "runs, message",
    [
        ([[("10:01:00", 20), ("10:02:00", 40)], [("10:30:00", 60)]], "logged 1 checkpoint(s) [60]"),  # resumed
        ([[]], "logged 0 checkpoint(s)"),
    ],
)
def test_a_step_that_cannot_be_timed_is_said_so(tmp_path, runs, message):
    log = write_log(tmp_path / "train.log", *runs)
    with pytest.raises(UserError, match=r"train\.log") as err:
        newest_timing(log)
    assert message in str(err.value) and "two or more" in str(err.value)
    with pytest.raises(UserError, match="cannot read"):
        newest_timing(tmp_path / "missing.log")


def test_the_budget_cuts_the_steps_and_keeps_room_to_evaluate():
    # 2 s/step, 100 minutes left: 180 s for what follows, 60 s for the one training run left, 150 x 2 s of
    # evaluation; 90% of the rest trains.
    chosen = steps_within_budget(6000, 2.0, done_steps=40, max_steps=5000, encoder="resnet18")
    assert chosen.reserved_s == pytest.approx(180 + 60 + 300) and (chosen.evaluations, chosen.segments) == (1, 1)
    most = 40 + int((6000 - 540) * 0.9 / 2.0)  # 2497, rounded down to a multiple of 20
    assert chosen.steps == 2480 and most - 20 < chosen.steps <= most
    # Enough time: the recipe's own steps, not rounded.
    assert steps_within_budget(6000, 2.0, 40, 1210, "resnet18").steps == 1210
    # DINOv3's evaluation costs more steps; twice the episodes twice that; half the batch twice that.
    dino = steps_within_budget(6000, 2.0, 40, 5000, "dinov3_vits16")
    assert dino.reserved_s == pytest.approx(240 + 360) and dino.steps < chosen.steps
    assert steps_within_budget(6000, 2.0, 40, 5000, "resnet18", episodes=100).reserved_s == pytest.approx(240 + 600)
    assert steps_within_budget(6000, 2.0, 40, 5000, "resnet18", batch_size=16).reserved_s == pytest.approx(240 + 600)
    # Nothing left: the steps already trained, never fewer, and no training run to come.
    assert steps_within_budget(100, 2.0, 40, 5000, "resnet18").steps == 40
    nothing = steps_within_budget(-50, 2.0, 40, 5000, "resnet18")
    assert (nothing.steps, nothing.segments) == (40, 0)


def test_each_training_segment_to_come_is_kept_room_for():
    # In segments of 500 steps: 2480 steps would be 5 more runs (60 s each), so fewer steps fit.
    chosen = steps_within_budget(6000, 2.0, 40, 5000, "resnet18", segment_steps=500)
    assert chosen.segments == -(-(chosen.steps - 40) // 500) == 5
    assert chosen.reserved_s == pytest.approx(180 + 5 * 60 + 300) and chosen.steps == 2380
    assert steps_within_budget(6000, 2.0, 40, 1210, "resnet18", segment_steps=500).segments == 3


def test_evaluations_along_the_run_are_kept_room_for():
    """Every evaluation the run will make is reserved: 2020 steps would need a fifth (at 2020), so 2000 it is."""
    chosen = steps_within_budget(6000, 2.0, 40, 5000, "resnet18", eval_every=500)
    assert (chosen.steps, chosen.evaluations) == (2000, 4) and chosen.reserved_s == pytest.approx(240 + 4 * 300)
    assert time_budget.evaluated_steps(2020, 500) == [500, 1000, 1500, 2000, 2020]
    assert time_budget.evaluated_steps(2020, None) == [2020]
    single = steps_within_budget(6000, 2.0, 40, 5000, "resnet18")
    assert single.steps > chosen.steps


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"encoder": "vit_b"}, "unknown encoder 'vit_b'"),
        ({"step_s": 0.0}, "a step of 0.0 s"),
        ({"max_steps": 30}, "40 steps done of at most 30"),
        ({"eval_every": 0}, "an evaluation every 0 steps"),
        ({"segment_steps": 0}, "segments of 0 steps"),
    ],
)
def test_bad_budget_input(kwargs, message):
    args = {"seconds_left": 6000, "step_s": 2.0, "done_steps": 40, "max_steps": 1200, "encoder": "resnet18"}
    with pytest.raises(UserError, match=message):
        steps_within_budget(**{**args, **kwargs})


def test_the_command_prints_the_steps_and_records_the_choice(tmp_path, capsys):
    log = write_log(tmp_path / "train.log", [("10:01:00", 20), ("10:01:40", 40)])
    record = tmp_path / "budget.json"
    argv = [str(log), "--seconds-left", "2000", "--max-steps", "900", "--encoder", "dinov3_vits16",
            "--segment-steps", "300", "--record", str(record)]  # fmt: skip
    assert time_budget.main(argv) == 0
    out, err = capsys.readouterr()
    saved = json.loads(record.read_text())
    assert out == f"{saved['steps']}\n" and saved["max_steps"] == 900 and saved["seconds_per_step"] == 2.0
    assert saved["timed_steps"] == [20, 40] and saved["done_steps"] == 40 and saved["machine"]  # which CPU
    # 2000 s: 180 + 360 of evaluation + 60 per run of 300 steps; 90% of the rest at 2 s a step.
    assert saved["steps"] == 640 and saved["segments"] == 2 and saved["reserved_s"] == pytest.approx(660)
    assert "2.00 s/step over steps 20-40" in err and "640 of at most 900 steps fit" in err and "2 more" in err
    # A log whose newest run cannot be timed: one line on stderr, exit 2, no record.
    record.unlink()
    write_log(log, [("10:01:00", 20), ("10:01:40", 40)], [("10:05:00", 60)])
    assert time_budget.main(argv) == 2
    out, err = capsys.readouterr()
    assert out == "" and err.startswith("error: ") and err.count("\n") == 1 and not record.exists()
