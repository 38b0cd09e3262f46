"""The 24 `lerobot-train --config_path` files: generated (never hand-edited), and loadable by lerobot-train."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from lerobot_dinov3.experiments import study, write_configs

ALL_CELLS = [(t, e, r) for t in study.TASKS for e in study.ENCODERS for r in study.REGIMES]


def test_committed_configs_equal_the_generated_ones(tmp_path):
    assert len(ALL_CELLS) == 24
    assert write_configs.main(["--check"]) == 0, "run: python -m lerobot_dinov3.experiments.write_configs"
    # --check notices a hand edit and a stray file
    for name, text in write_configs.expected_files().items():
        (tmp_path / name).write_text(text)
    assert write_configs.main(["--check", "--out", str(tmp_path)]) == 0
    first = tmp_path / study.config_name(*ALL_CELLS[0])
    first.write_text(first.read_text().replace('"batch_size": 32', '"batch_size": 64'))
    (tmp_path / "extra.json").write_text("{}")
    assert write_configs.main(["--check", "--out", str(tmp_path)]) == 1


@pytest.mark.parametrize("task, encoder, regime", ALL_CELLS, ids=["_".join(c) for c in ALL_CELLS])
def test_config_loads_through_lerobot_train_parser(task, encoder, regime, tmp_path):
    """The same entry point lerobot-train uses for --config_path, with the overrides the grid passes."""
    from lerobot.configs.train import TrainPipelineConfig

    import lerobot_policy_dinov3  # noqa: F401  (registers diffusion_dinov3, robomimic, pusht_dp)

    path = write_configs.config_path(task, encoder, regime)
    overrides = [f"--dataset.root={tmp_path}", f"--output_dir={tmp_path / 'out'}", "--steps=10"]
    if study.TASKS[task].env_type == "robomimic":
        overrides.append("--env.action_space=delta")
    cfg = TrainPipelineConfig.from_pretrained(path, cli_args=overrides)
    spec = study.TASKS[task]
    policy = cfg.policy
    assert policy.type == "diffusion_dinov3"
    assert (policy.vision_encoder, policy.encoder_regime) == (encoder, regime)
    assert tuple(policy.crop_shape) == (spec.crop, spec.crop)  # Push-T 96 -> 84, robomimic 84 -> 76
    assert tuple(policy.down_dims) == (128, 256, 512) and policy.diffusion_step_embed_dim == 64
    assert (policy.n_obs_steps, policy.horizon, policy.n_action_steps) == (2, 16, 8)
    assert policy.use_ema and not policy.push_to_hub
    # A frozen ResNet-18 keeps its pretrained BatchNorm; GroupNorm (the appendix's) wherever the encoder trains.
    assert policy.use_group_norm == (regime != "frozen")
    assert policy.precision == "auto" and policy.normalization == "diffusion_policy"
    assert policy.optimizer_lr == 1e-4 and tuple(policy.optimizer_betas) == (0.95, 0.999)
    assert policy.optimizer_weight_decay == 1e-6 and policy.scheduler_warmup_steps == 500
    if regime != "scratch":
        assert policy.pretrained_encoder == study.PRETRAINED_SOURCES[encoder]
    assert cfg.batch_size == 32 and cfg.seed == 42 and cfg.env_eval_freq == 0
    assert cfg.steps == 10 and Path(cfg.dataset.root) == tmp_path  # CLI flags override the file
    assert cfg.env.type == spec.env_type
    if spec.env_type == "robomimic":
        assert cfg.env.task == task and cfg.env.action_space == "delta"
    # without overrides: 100 epochs of the study's dataset, a checkpoint every 20 epochs
    raw = json.loads(path.read_text())
    assert raw["steps"] == study.reference_steps(task) and raw["save_freq"] == raw["steps"] // 5
    assert raw["dataset"]["root"] is None


def test_steps_for_epochs_counts_diffusion_policy_windows():
    # Square ph: 200 demos, 30,154 frames -> 30,154 - 7 * 200 windows; 100 epochs at batch 32
    assert study.steps_for_epochs(100, 200, 30_154) == -(-100 * (30_154 - 1_400) // 32)
    assert study.steps_for_epochs(1, 2, 10) == 1  # never zero


def test_the_study_policy_settings_are_the_appendix():
    """The configs read these from the policy's defaults; pinned here, value by value, against the paper's
    appendix, so a changed default cannot silently change every study config."""
    appendix = {
        "type": "diffusion_dinov3", "n_obs_steps": 2, "horizon": 16, "n_action_steps": 8,
        "down_dims": [128, 256, 512], "diffusion_step_embed_dim": 64, "kernel_size": 5, "n_groups": 8,
        "use_film_scale_modulation": True, "noise_scheduler_type": "DDPM", "num_train_timesteps": 100,
        "num_inference_steps": 100, "beta_schedule": "squaredcos_cap_v2", "beta_start": 0.0001, "beta_end": 0.02,
        "prediction_type": "epsilon", "clip_sample": True, "crop_is_random": True,
        "use_separate_rgb_encoder_per_camera": True, "use_ema": True, "ema_power": 0.75, "ema_inv_gamma": 1.0,
        "ema_min_decay": 0.0, "ema_max_decay": 0.9999, "ema_update_after_step": 0, "optimizer_lr": 1.0e-4,
        "optimizer_betas": [0.95, 0.999], "optimizer_eps": 1.0e-8, "optimizer_weight_decay": 1.0e-6,
        "scheduler_name": "cosine", "scheduler_warmup_steps": 500, "encoder_lr_scale": 1.0, "push_to_hub": False,
    }  # fmt: skip
    assert study.policy_settings() == appendix
