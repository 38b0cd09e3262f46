"""The warmup-stable-decay learning-rate schedule (`--policy.scheduler_decay_steps`): its shape, the policy's
preset, and the resume that branches a decaying tail off a checkpoint of a constant run."""

from __future__ import annotations

import json
from dataclasses import dataclass

import draccus
import pytest
import torch
from lerobot.optim.schedulers import (
    DiffuserSchedulerConfig,
    LRSchedulerConfig,
    load_scheduler_state,
    save_scheduler_state,
)
from transformers.optimization import get_wsd_schedule

from lerobot_dinov3.policy.configuration_diffusion_dinov3 import DiffusionDinov3Config
from lerobot_dinov3.policy.lr_schedule import WarmupStableDecaySchedulerConfig


def _optimizer(lr: float = 1e-3) -> torch.optim.Optimizer:
    return torch.optim.AdamW([torch.nn.Parameter(torch.zeros(2))], lr=lr)


def _rates(scheduler, optimizer, steps: int) -> list[float]:
    rates = []
    for _ in range(steps):
        optimizer.step()
        scheduler.step()
        rates.append(scheduler.get_last_lr()[0])
    return rates


def test_the_schedule_is_transformers_wsd_step_by_step():
    total, warmup, decay = 60, 10, 20
    ours_opt, ref_opt = _optimizer(), _optimizer()
    ours = WarmupStableDecaySchedulerConfig(num_warmup_steps=warmup, num_decay_steps=decay).build(ours_opt, total)
    ref = get_wsd_schedule(ref_opt, num_warmup_steps=warmup, num_decay_steps=decay, num_training_steps=total)
    got, want = _rates(ours, ours_opt, total + 3), _rates(ref, ref_opt, total + 3)
    assert got == pytest.approx(want, abs=1e-12)
    assert got[warmup : total - decay] == [1e-3] * (total - decay - warmup)  # held at the peak
    assert got[total - 1] == pytest.approx(0.0, abs=1e-12) and got[-1] == pytest.approx(0.0, abs=1e-12)


def test_the_policy_preset_adds_the_tail_only_when_asked():
    plain = DiffusionDinov3Config(scheduler_name="constant_with_warmup", scheduler_warmup_steps=7)
    assert isinstance(plain.get_scheduler_preset(), DiffuserSchedulerConfig)
    tail = DiffusionDinov3Config(
        scheduler_name="constant_with_warmup", scheduler_warmup_steps=7, scheduler_decay_steps=30
    )
    preset = tail.get_scheduler_preset()
    assert isinstance(preset, WarmupStableDecaySchedulerConfig)
    assert (preset.num_warmup_steps, preset.num_decay_steps) == (7, 30)


@pytest.mark.parametrize(
    "kwargs, words",
    [
        (
            {"scheduler_name": "cosine", "scheduler_decay_steps": 10},
            ["scheduler_decay_steps", "constant_with_warmup", "cosine"],
        ),
        ({"scheduler_name": "constant_with_warmup", "scheduler_decay_steps": -1}, ["scheduler_decay_steps", ">= 0"]),
    ],
)
def test_a_tail_on_the_wrong_schedule_is_refused(kwargs, words):
    with pytest.raises(ValueError) as err:
        DiffusionDinov3Config(**kwargs)
    assert all(w in str(err.value) for w in words), str(err.value)


def test_a_tail_longer_than_the_run_is_refused_with_the_flags_to_change():
    with pytest.raises(ValueError) as err:
        WarmupStableDecaySchedulerConfig(num_warmup_steps=10, num_decay_steps=50).build(_optimizer(), 40)
    assert (
        "40 steps" in str(err.value)
        and "--policy.scheduler_decay_steps" in str(err.value)
        and "--steps" in str(err.value)
    )


@dataclass
class _TrainLike:
    scheduler: LRSchedulerConfig | None = None


def test_a_constant_run_checkpoint_resumes_into_the_decaying_tail(tmp_path):
    """What the grid does to a finished constant cell asked for more steps with a tail: the saved train config
    says `type: diffuser, name: constant_with_warmup`; `--scheduler.type=warmup_stable_decay` switches it (the
    saved `name` is carried over by draccus), and the saved scheduler state loads into the new schedule, whose
    rate then follows the tail from the checkpoint's step."""
    warmup, done, total, decay = 5, 40, 60, 20
    constant = DiffuserSchedulerConfig(name="constant_with_warmup", num_warmup_steps=warmup)
    opt = _optimizer()
    before = constant.build(opt, done)
    _rates(before, opt, done)
    save_scheduler_state(before, tmp_path)
    config = tmp_path / "train_config.json"
    config.write_text(json.dumps({"scheduler": {"type": "diffuser", **vars(constant)}}))

    cfg = draccus.parse(
        _TrainLike,
        config_path=str(config),
        args=["--scheduler.type=warmup_stable_decay", f"--scheduler.num_decay_steps={decay}"],
    )
    assert isinstance(cfg.scheduler, WarmupStableDecaySchedulerConfig)
    assert (cfg.scheduler.num_warmup_steps, cfg.scheduler.num_decay_steps) == (warmup, decay)
    assert cfg.scheduler.name == "warmup_stable_decay"

    resumed_opt = _optimizer()
    resumed = load_scheduler_state(cfg.scheduler.build(resumed_opt, total), tmp_path)
    assert resumed.last_epoch == done
    fresh_opt = _optimizer()
    fresh = cfg.scheduler.build(fresh_opt, total)
    want = _rates(fresh, fresh_opt, total)[done:]
    assert _rates(resumed, resumed_opt, total - done) == pytest.approx(want, abs=1e-12)
    assert 0.99e-3 < want[0] < 1e-3 and want[-1] == pytest.approx(0.0, abs=1e-12)
