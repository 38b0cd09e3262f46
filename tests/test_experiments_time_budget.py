"""`grid --budget-min`: the step timed from the trainer's own checkpoints, and the most steps that leave room
for the training runs still to come and the evaluations. (That a real lerobot-train run's checkpoints time it is
checked in test_experiments_grid.py's end-to-end grid.)"""

from __future__ import annotations

import argparse
import json
import os
from pathlib import Path

import pytest

from lerobot_dinov3.errors import UserError
from lerobot_dinov3.grid import budget as grid_budget
from lerobot_dinov3.grid import time_budget
from lerobot_dinov3.grid.cells import Cell
from lerobot_dinov3.grid.config import GridConfig
from lerobot_dinov3.grid.plan import Plan
from lerobot_dinov3.grid.time_budget import steps_within_budget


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


# ---- grid --budget-min: segments timed from the checkpoints a (fake) trainer writes -----------------------


class FakeTrainer:
    """Writes the checkpoints lerobot-train would, each stamped at the time a machine of `step_s(step)` seconds
    per step would finish it, on a fake clock the budget reads; every run also costs a start-up."""

    def __init__(self, cell: Cell, step_s, startup_s: float = 40.0):
        self.cell, self.step_s, self.startup_s = cell, step_s, startup_s
        self.now, self.runs = 1_000_000.0, []

    def clock(self) -> float:
        return self.now

    def __call__(self, plan: Plan):
        task = self.cell.task
        steps, save = plan.steps[task], plan.save_every[task]
        self.runs.append((steps, save, list(plan.config.train_arg)))
        done = max(self.cell.checkpoints(), default=0)
        self.now += self.startup_s
        root = self.cell.train_dir / "checkpoints"
        for step in range(done + 1, steps + 1):
            self.now += self.step_s(step)
            if step % save and step != steps:
                continue
            path = root / f"{step:06d}"
            for name in ("config.json", "model.safetensors", "train_config.json"):
                (path / "pretrained_model").mkdir(parents=True, exist_ok=True)
                (path / "pretrained_model" / name).write_text("{}")
            (path / "training_state").mkdir(exist_ok=True)
            (path / "training_state" / "training_step.json").write_text(json.dumps({"step": step}))
            os.utime(path / "training_state" / "training_step.json", (self.now, self.now))
            last = root / "last"
            if last.is_symlink():
                last.unlink()
            last.symlink_to(path.name)
        return "", ""


def budget_plan(tmp_path: Path, max_steps: int, budget_min: float, eval_every=None, train_arg=()):
    config = GridConfig(tmp_path / "runs", budget_min=budget_min, eval_every=eval_every, train_arg=tuple(train_arg),
                        batch_size=32)  # fmt: skip
    cell = Cell(tmp_path / "runs", "lift", "resnet18", "scratch")
    plan = Plan(tmp_path / "runs", [cell], {}, {"lift": max_steps}, {"lift": max_steps // 4}, {"lift": [max_steps]},
                ["test"], {("lift", "test"): 50}, {}, config, tmp_path)  # fmt: skip
    return plan, cell


def run_budget(monkeypatch, plan, cell, trainer):
    monkeypatch.setattr(grid_budget.time, "time", trainer.clock)
    said = []
    final, status, message = grid_budget.budgeted_plan(plan, cell, trainer, said.append)
    assert (status, message) == ("", "")
    return final, said


def test_a_fast_machine_gets_the_recipes_steps_in_timed_segments(tmp_path, monkeypatch):
    plan, cell = budget_plan(tmp_path, 1200, budget_min=120)
    trainer = FakeTrainer(cell, lambda step: 1.0)
    final, said = run_budget(monkeypatch, plan, cell, trainer)
    # the first 40 steps timed (checkpoints at 20 and 40), then segments of 300 with a checkpoint half way
    assert [run[:2] for run in trainer.runs] == [(40, 20), (340, 150), (640, 150), (940, 150)]
    assert final.steps["lift"] == 1200 and final.eval_steps["lift"] == [1200] and final.save_every["lift"] == 300
    assert plan.steps["lift"] == 1200 and plan is not final  # the caller's plan is not changed
    record = json.loads((cell.dir / grid_budget.BUDGET_FILE).read_text())
    assert record["steps"] == 1200 and record["timed_steps"] == [750, 940] and record["machine"]
    assert record["seconds_per_step"] == pytest.approx(1.0) and record["budget_min"] == 120
    assert any("1.00 s/step over steps 20-40" in line for line in said)


def test_a_slow_machine_trains_fewer_steps_and_fits_the_budget(tmp_path, monkeypatch):
    plan, cell = budget_plan(tmp_path, 1200, budget_min=60)
    trainer = FakeTrainer(cell, lambda step: 6.0)
    started = trainer.now
    final, _ = run_budget(monkeypatch, plan, cell, trainer)
    steps = final.steps["lift"]
    assert 300 < steps < 1200 and steps % 20 == 0
    trainer(final)  # the last run, then the evaluation the budget reserved for (150 steps' worth)
    assert trainer.now + 150 * 6.0 + time_budget.FIXED_OVERHEAD_S - started <= 60 * 60
    assert max(cell.checkpoints()) == steps and steps % final.save_every["lift"] == 0


def test_a_machine_that_slows_down_is_planned_again(tmp_path, monkeypatch):
    steady_plan, steady_cell = budget_plan(tmp_path / "steady", 2400, budget_min=90)
    steady = FakeTrainer(steady_cell, lambda step: 2.0)
    steady_steps = run_budget(monkeypatch, steady_plan, steady_cell, steady)[0].steps["lift"]
    plan, cell = budget_plan(tmp_path / "slowing", 2400, budget_min=90)
    slowing = FakeTrainer(cell, lambda step: 2.0 if step <= 640 else 3.0)
    final, said = run_budget(monkeypatch, plan, cell, slowing)
    assert final.steps["lift"] < steady_steps
    plans = [line for line in said if "steps fit" in line]
    assert len(plans) >= 3 and "3.00 s/step" in plans[-1]


def test_a_recorded_budget_is_kept_on_a_later_call(tmp_path, monkeypatch):
    plan, cell = budget_plan(tmp_path, 1200, budget_min=60)
    run_budget(monkeypatch, plan, cell, FakeTrainer(cell, lambda step: 6.0))
    chosen = json.loads((cell.dir / grid_budget.BUDGET_FILE).read_text())["steps"]
    again = FakeTrainer(cell, lambda step: 0.1)  # faster now: the recorded choice still stands, nothing retrained
    final, said = run_budget(monkeypatch, plan, cell, again)
    assert final.steps["lift"] == chosen and again.runs == [] and "as its budget chose before" in said[0]


def test_a_decaying_tail_is_left_whole_to_the_last_run(tmp_path, monkeypatch):
    tail = "--policy.scheduler_decay_steps=400"
    plan, cell = budget_plan(tmp_path, 1200, budget_min=120, train_arg=["--num_workers=2", tail])
    trainer = FakeTrainer(cell, lambda step: 1.0)
    final, _ = run_budget(monkeypatch, plan, cell, trainer)
    assert all(tail not in args and "--num_workers=2" in args for *_, args in trainer.runs)
    last_segment_end = trainer.runs[-1][0]
    assert final.steps["lift"] - last_segment_end >= 400  # the last run holds the whole tail
    assert tail in final.config.train_arg


def test_evaluated_checkpoints_exist_with_eval_every(tmp_path, monkeypatch):
    plan, cell = budget_plan(tmp_path, 1200, budget_min=120, eval_every=400)
    trainer = FakeTrainer(cell, lambda step: 1.0)
    final, _ = run_budget(monkeypatch, plan, cell, trainer)
    trainer(final)
    assert final.eval_steps["lift"] == [400, 800, 1200]
    assert set(final.eval_steps["lift"]) <= set(cell.checkpoints())


def test_a_run_that_cannot_be_timed_is_said_so(tmp_path):
    _, cell = budget_plan(tmp_path, 1200, budget_min=60)
    FakeTrainer(cell, lambda step: 1.0)(argparse.Namespace(steps={"lift": 40}, save_every={"lift": 40},
                                                          config=argparse.Namespace(train_arg=[])))  # fmt: skip
    with pytest.raises(UserError, match=r"after step 0 saved 1 checkpoint\(s\) \[40\].*two or more"):
        grid_budget.time_steps(cell, after=0)


def test_final_save_interval_divides_the_evaluations():
    assert grid_budget.final_save_every(1660, None) == 415
    assert grid_budget.final_save_every(1200, 400) == 200
    assert grid_budget.final_save_every(40, None) == 10
