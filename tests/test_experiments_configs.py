"""The 24 `lerobot-train --config_path` files: generated (never hand-edited), and loadable by lerobot-train."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from lerobot_dinov3.study import settings, write_configs

ALL_CELLS = [(t, e, r) for t in settings.TASKS for e in settings.ENCODERS for r in settings.REGIMES]


def test_committed_configs_equal_the_generated_ones(tmp_path):
    assert len(ALL_CELLS) == 24
    assert len(write_configs.expected_files()) == 24 + 8  # and the CPU recipe's, one per task and encoder
    assert write_configs.main(["--check"]) == 0, "run: python -m lerobot_dinov3.study.write_configs"
    # --check notices a hand edit and a stray file
    (tmp_path / settings.CPU_RECIPE_DIR).mkdir()
    for name, text in write_configs.expected_files().items():
        (tmp_path / name).write_text(text)
    assert write_configs.main(["--check", "--out", str(tmp_path)]) == 0
    first = tmp_path / settings.config_name(*ALL_CELLS[0])
    first.write_text(first.read_text().replace('"batch_size": 32', '"batch_size": 64'))
    (tmp_path / "extra.json").write_text("{}")
    assert write_configs.main(["--check", "--out", str(tmp_path)]) == 1
    first.write_text(write_configs.expected_files()[first.name])
    (tmp_path / "extra.json").unlink()
    cpu = tmp_path / settings.CPU_RECIPE_DIR / settings.cpu_config_name("can", "resnet18")
    cpu.write_text(cpu.read_text().replace('"steps": ', '"steps": 1'))
    assert write_configs.main(["--check", "--out", str(tmp_path)]) == 1


@pytest.mark.parametrize("task, encoder, regime", ALL_CELLS, ids=["_".join(c) for c in ALL_CELLS])
def test_config_loads_through_lerobot_train_parser(task, encoder, regime, tmp_path):
    """The same entry point lerobot-train uses for --config_path, with the overrides the grid passes."""
    from lerobot.configs.train import TrainPipelineConfig

    import lerobot_policy_dinov3  # noqa: F401  (registers diffusion_dinov3, robomimic, pusht_dp)

    path = write_configs.config_path(task, encoder, regime)
    overrides = [f"--dataset.root={tmp_path}", f"--output_dir={tmp_path / 'out'}", "--steps=10"]
    if settings.TASKS[task].env_type == "robomimic":
        overrides.append("--env.action_space=delta")
    cfg = TrainPipelineConfig.from_pretrained(path, cli_args=overrides)
    spec = settings.TASKS[task]
    policy = cfg.policy
    assert policy.type == "diffusion_dinov3"
    assert (policy.vision_encoder, policy.encoder_regime) == (encoder, regime)
    assert tuple(policy.crop_shape) == (spec.crop, spec.crop)  # Push-T 96 -> 84, robomimic 84 -> 76
    assert tuple(policy.down_dims) == (128, 256, 512) and policy.diffusion_step_embed_dim == 64
    assert (policy.n_obs_steps, policy.horizon, policy.n_action_steps) == (2, 16, 8)
    assert policy.use_ema and not policy.push_to_hub
    # A frozen ResNet-18 keeps its pretrained BatchNorm; GroupNorm (the appendix's) wherever the encoder trains.
    assert policy.use_group_norm == (regime != "frozen")
    assert policy.normalization == "diffusion_policy"
    # The appendix's pipeline as a whole (docs/training.md, "The appendix's pipeline and ours").
    assert policy.pipeline == "paper" and policy.image_range == "symmetric"
    assert policy.precision == "fp32" and not policy.use_amp
    if encoder == "resnet18":
        assert (policy.resnet_pooling, policy.dinov3_crop_fit, policy.dinov3_rope_rescale) == ("avg", None, None)
    else:
        assert (policy.resnet_pooling, policy.dinov3_crop_fit, policy.dinov3_rope_rescale) == (None, "truncate", 2.0)
    assert policy.optimizer_lr == 1e-4 and tuple(policy.optimizer_betas) == (0.95, 0.999)
    assert policy.optimizer_weight_decay == 1e-6 and policy.scheduler_warmup_steps == 500
    if regime != "scratch":
        assert policy.pretrained_encoder == settings.PRETRAINED_SOURCES[encoder]
    assert cfg.batch_size == 32 and cfg.seed == 42 and cfg.env_eval_freq == 0
    assert cfg.steps == 10 and Path(cfg.dataset.root) == tmp_path  # CLI flags override the file
    assert cfg.env.type == spec.env_type
    if spec.env_type == "robomimic":
        assert cfg.env.task == task and cfg.env.action_space == "delta"
    # without overrides: 100 epochs of the study's dataset, a checkpoint every 20 epochs
    raw = json.loads(path.read_text())
    assert raw["steps"] == settings.reference_steps(task) and raw["save_freq"] == raw["steps"] // 5
    assert raw["dataset"]["root"] is None


def test_steps_for_epochs_counts_diffusion_policy_windows():
    # Square ph: 200 demos, 30,154 frames -> 30,154 - 7 * 200 windows; 100 epochs at batch 32
    assert settings.steps_for_epochs(100, 200, 30_154) == -(-100 * (30_154 - 1_400) // 32)
    assert settings.steps_for_epochs(1, 2, 10) == 1  # never zero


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
        "pipeline": "paper",
    }  # fmt: skip
    assert settings.policy_settings() == appendix


# ---- the CPU recipe (configs/cpu/<task>_<encoder>.json) --------------------------------------------------

CPU_CELLS = [(t, e) for t in settings.TASKS for e in settings.ENCODERS]

# The flags examples/reproduce.sh put on the study's scratch config to train (and evaluate) the Lift recipe
# whose results the README reports, before the recipe became a config of its own; with the one that selects the
# package's pipeline, which those runs used and the study config no longer does.
REPRODUCE_SH_FLAGS = [
    "--num_workers=2", "--policy.pipeline=package",
    "--policy.optimizer_lr=5e-4", "--policy.scheduler_warmup_steps=100",
    "--policy.scheduler_name=constant_with_warmup", "--policy.noise_draws_per_observation=2",
    "--policy.encoder_gradient_frames=last",
    "--policy.noise_scheduler_type=DDIM", "--policy.num_inference_steps=10",  # its lerobot-eval flags
]  # fmt: skip


def _resolved(config_path: Path, cli_args: list[str]) -> dict:
    """The whole train config lerobot-train would run, as the JSON it saves with every checkpoint."""
    import draccus
    from lerobot.configs.train import TrainPipelineConfig

    import lerobot_policy_dinov3  # noqa: F401

    return draccus.encode(TrainPipelineConfig.from_pretrained(config_path, cli_args=cli_args))


@pytest.mark.parametrize("task, encoder", CPU_CELLS, ids=["_".join(c) for c in CPU_CELLS])
def test_cpu_recipe_is_the_study_scratch_config_with_the_reproduce_flags(task, encoder, tmp_path):
    """Every departure of the CPU recipe from the study's is one of the flags the measured runs used, and the
    file holds nothing else new (the steps and the checkpoint interval aside)."""
    paths = [f"--dataset.root={tmp_path}", f"--output_dir={tmp_path / 'out'}", "--job_name=x", "--steps=1200"]
    flags = REPRODUCE_SH_FLAGS + (["--policy.encoder_input_size=64"] if encoder == "dinov3_vits16" else [])
    study_run = _resolved(write_configs.config_path(task, encoder, "scratch"), paths + flags + ["--save_freq=300"])
    recipe = _resolved(write_configs.cpu_config_path(task, encoder), paths + ["--save_freq=300"])
    assert recipe == study_run
    raw = json.loads(write_configs.cpu_config_path(task, encoder).read_text())
    assert raw["steps"] == settings.CPU_STEPS[(task, encoder)] and raw["dataset"]["root"] is None


@pytest.mark.parametrize("task, encoder", CPU_CELLS, ids=["_".join(c) for c in CPU_CELLS])
def test_cpu_recipe_keeps_the_package_pipeline(task, encoder, tmp_path):
    """What the recipe's runs measured: SpatialSoftmax head, [0, 1] images, the ViT crop resized, precision auto."""
    from lerobot.configs.train import TrainPipelineConfig

    import lerobot_policy_dinov3  # noqa: F401

    cli = [f"--dataset.root={tmp_path}", f"--output_dir={tmp_path / 'out'}"]
    policy = TrainPipelineConfig.from_pretrained(write_configs.cpu_config_path(task, encoder), cli_args=cli).policy
    assert (policy.pipeline, policy.image_range, policy.precision) == ("package", "unit", "auto")
    if encoder == "resnet18":
        assert (policy.resnet_pooling, policy.dinov3_rope_rescale) == ("spatial_softmax", None)
    else:
        assert (policy.resnet_pooling, policy.dinov3_crop_fit, policy.dinov3_rope_rescale) == (None, "resize", None)
        assert policy.encoder_input_size == 64


def test_lerobot_train_on_the_cpu_config_trains_what_the_grid_trains(tmp_path):
    """The README's `lerobot-train --config_path=configs/cpu/lift_resnet18.json` with the dataset's paths
    resolves to the same train config as the command `lerobot-dinov3 grid --recipe cpu` runs for that cell."""
    from conftest import make_robomimic_like_dataset
    from lerobot_dinov3.grid import cli as grid_cli
    from lerobot_dinov3.grid import plan as grid_plan
    from lerobot_dinov3.grid.config import GridConfig

    dataset = make_robomimic_like_dataset(tmp_path / "lift", episodes=2, frames=24)
    parser = __import__("argparse").ArgumentParser()
    grid_cli.add_arguments(parser)
    args = parser.parse_args(
        ["--out", str(tmp_path / "runs"), "--recipe", "cpu", "--tasks", "lift", "--encoders", "resnet18",
         "--dataset", f"lift={dataset}", "--splits", "test"]
    )  # fmt: skip
    plan = grid_plan.make_plan(GridConfig.from_args(args))
    plan.scripts = {"lerobot-train": "lerobot-train", "lerobot-eval": "lerobot-eval"}
    (cell,) = plan.cells
    command = grid_plan.train_command(plan, cell, None)
    config_flag = next(a for a in command if a.startswith("--config_path="))
    grid_config = Path(config_flag.split("=", 1)[1])
    assert grid_config == write_configs.cpu_config_path("lift", "resnet18")
    by_grid = _resolved(grid_config, [a for a in command[1:] if a != config_flag])
    by_user = _resolved(
        write_configs.cpu_config_path("lift", "resnet18"),
        [f"--dataset.root={dataset}", f"--dataset.repo_id=local/{dataset.name}", f"--output_dir={cell.train_dir}"],
    )
    assert by_grid == by_user
    assert by_user["steps"] == 1200 and by_user["policy"]["optimizer_lr"] == 5e-4
    # the grid's evaluation needs no sampler flags: the saved policy infers with the recipe's DDIM-10
    assert not any("noise_scheduler_type" in a for a in grid_plan.eval_command(plan, cell, tmp_path, "test", tmp_path))


def test_cpu_recipe_trains_with_ddpm_forward_noising():
    """The recipe's DDIM scheduler (for 10-step inference) noises training targets exactly as the study's DDPM."""
    import torch
    from diffusers import DDIMScheduler, DDPMScheduler

    policy = json.loads(write_configs.cpu_config_path("lift", "resnet18").read_text())["policy"]
    kwargs = {k: policy[k] for k in ("num_train_timesteps", "beta_start", "beta_end", "beta_schedule",
                                     "clip_sample", "prediction_type")}  # fmt: skip
    sample, noise = torch.randn(8, 16, 10), torch.randn(8, 16, 10)
    timesteps = torch.randint(0, policy["num_train_timesteps"], (8,))
    ddim, ddpm = DDIMScheduler(**kwargs), DDPMScheduler(**kwargs)
    assert torch.equal(ddim.add_noise(sample, noise, timesteps), ddpm.add_noise(sample, noise, timesteps))
    assert ddim.config.num_train_timesteps == ddpm.config.num_train_timesteps == 100


def test_grid_cpu_recipe_refuses_other_regimes(tmp_path):
    from conftest import make_robomimic_like_dataset
    from lerobot_dinov3.errors import UserError
    from lerobot_dinov3.grid import cli as grid_cli
    from lerobot_dinov3.grid import plan as grid_plan
    from lerobot_dinov3.grid.config import GridConfig

    dataset = make_robomimic_like_dataset(tmp_path / "lift", episodes=2, frames=24)
    parser = __import__("argparse").ArgumentParser()
    grid_cli.add_arguments(parser)
    args = parser.parse_args(["--out", str(tmp_path), "--recipe", "cpu", "--tasks", "lift", "--regimes", "frozen",
                              "--dataset", f"lift={dataset}", "--splits", "test"])  # fmt: skip
    with pytest.raises(UserError, match="scratch only"):
        grid_plan.make_plan(GridConfig.from_args(args))
    args.regimes, args.encoders = None, "resnet18,dinov3_vits16"
    with pytest.raises(UserError, match="different steps"):
        grid_plan.make_plan(GridConfig.from_args(args))
