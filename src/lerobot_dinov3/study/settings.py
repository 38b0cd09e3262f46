"""The DINOv3-Diffusion-Policy study's grid and settings, in one place.

The grid is task x vision encoder x encoder regime (4 x 2 x 3 = 24 cells). The training settings are the
appendix configuration of the paper (../shared/seed/: Diffusion Policy's CNN recipe with the small U-Net),
translated to `lerobot-train` fields; the evaluation protocol is Diffusion Policy's (test rollouts from
seeds 100000..; train rollouts from the dataset's own initial states on robomimic, from seeds 0..5 on
Push-T). `write_configs` turns this module into the `configs/*.json` files and the grid reads the same
values, so the two cannot drift apart.

Kept free of heavy imports: `lerobot-dinov3 --help` imports it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from lerobot_dinov3.policy.encoder_choices import ENCODER_REGIMES, default_pretrained_encoder

ENCODERS = ("resnet18", "dinov3_vits16")  # the two the study compares
REGIMES = ENCODER_REGIMES
SPLITS = ("train", "test")

# Diffusion Policy's test rollouts start at seed 100000 (`test_start_seed`). Its train rollouts differ per
# runner: robomimic's replay the initial states of the first dataset episodes (`train_start_idx: 0`), i.e.
# lerobot-eval's --seed=0 with --env.init_states_path (episode seeded s starts from stored state s % n_states);
# Push-T's (`PushTImageRunner`) seed the env with 0, 1, ... (`train_start_seed: 0`, `env.seed(seed)`), n_train 6.
TEST_START_SEED = 100_000
TRAIN_START_SEED = 0
PUSHT_TRAIN_EPISODES = 6


@dataclass(frozen=True)
class TaskSpec:
    name: str  # grid name: pusht | lift | can | square
    env_type: str  # --env.type
    env_task: str | None  # --env.task (None: the env's only task)
    image_size: int  # dataset/env image side in pixels
    crop: int  # random crop at train time, centre crop at eval (Diffusion Policy)
    action_mode: str | None  # robomimic: abs (the appendix's 10-d action); None: the env has one
    reference_episodes: int  # size of the study's dataset, to turn epochs into steps in the configs
    reference_frames: int


TASKS: dict[str, TaskSpec] = {
    # Push-T: 96 px images cropped to 84 (DP's pusht_image config); 206 episodes / 25,650 frames.
    "pusht": TaskSpec("pusht", "pusht_dp", None, 96, 84, None, 206, 25_650),
    # robomimic ph: 84 px images cropped to 76, 200 demos each. Frame totals for Lift and Can are
    # approximate (200 x robomimic's mean demo lengths 48 / 116); Square's is 30,154. The grid recomputes
    # the steps from the actual dataset when run with --epochs.
    "lift": TaskSpec("lift", "robomimic", "lift", 84, 76, "abs", 200, 9_666),
    "can": TaskSpec("can", "robomimic", "can", 84, 76, "abs", 200, 23_207),
    "square": TaskSpec("square", "robomimic", "square", 84, 76, "abs", 200, 30_154),
}

# ---- the appendix's optimisation settings ---------------------------------------------------------------

# The appendix trains with dataloader batch 16 and gradient_accumulate_every 2, i.e. one AdamW step per 32
# samples on the mean loss. lerobot-train has no gradient accumulation; one batch of 32 gives the same
# update (the encoders use GroupNorm, or a frozen BatchNorm in eval mode, so no statistic depends on the
# micro-batch split).
BATCH_SIZE = 32
EPOCHS = 100  # num_epochs
CHECKPOINT_EVERY_EPOCHS = 20  # checkpoint_every / rollout_every
SEED = 42
NUM_WORKERS = 4
# Diffusion Policy's sampler yields len - (horizon - n_action_steps - n_obs_steps + 1) = len - 7 windows
# per episode; LeRobot's `drop_n_last_frames=7` does the same.
DROPPED_FRAMES_PER_EPISODE = 7

# The policy fields every study config pins, at the values of the appendix. The policy's defaults are those
# values (tests/test_experiments_configs.py pins each against the appendix), so they are read from it rather than
# restated; the configs write them out so that a config file says the whole recipe. Notes: `use_separate_
# rgb_encoder_per_camera` is the appendix's share_rgb_model: False; `encoder_lr_scale` 1.0 because it
# finetunes with the policy's learning rate (one optimizer group).
POLICY_FIELDS = tuple(
    """
    n_obs_steps horizon n_action_steps
    down_dims diffusion_step_embed_dim kernel_size n_groups use_film_scale_modulation
    noise_scheduler_type num_train_timesteps num_inference_steps beta_schedule beta_start beta_end
    prediction_type clip_sample crop_is_random use_separate_rgb_encoder_per_camera
    use_ema ema_power ema_inv_gamma ema_min_decay ema_max_decay ema_update_after_step
    optimizer_lr optimizer_betas optimizer_eps optimizer_weight_decay
    scheduler_name scheduler_warmup_steps encoder_lr_scale push_to_hub pipeline
    """.split()
)
# Where the configs depart from the policy's defaults: the appendix's pipeline as a whole (`pipeline=paper`:
# ResNet-18's 512-d average pool, images in [-1, 1] before the ImageNet normalization, the ViT fed the 76 px
# crop truncated to 64 px, fp32, the RoPE rescale stated; the policy resolves each field it leaves unset, and
# docs/training.md lists them); inference with all 100 DDPM steps, as the appendix evaluates (the policy's
# default, None, means the same); pushing is `lerobot-dinov3 push`'s job (or --policy.push_to_hub=true).
POLICY_OVERRIDES = {"pipeline": "paper", "num_inference_steps": 100, "push_to_hub": False}


def policy_settings() -> dict:
    """The `policy` section of every study config, before the cell's encoder, regime and crop."""
    import dataclasses

    from lerobot_dinov3.policy.configuration_diffusion_dinov3 import DiffusionDinov3Config

    defaults = {f.name: f for f in dataclasses.fields(DiffusionDinov3Config)}

    def default(name: str):
        field = defaults[name]
        value = field.default if field.default is not dataclasses.MISSING else field.default_factory()
        return list(value) if isinstance(value, tuple) else value

    return {"type": "diffusion_dinov3", **{name: POLICY_OVERRIDES.get(name, default(name)) for name in POLICY_FIELDS}}


# ResNet-18's normalization layers per regime. The appendix's `use_group_norm: True` replaces every BatchNorm
# by a fresh GroupNorm (channels/16 groups) and loads only the conv weights; that is right where the encoder
# trains, but in `frozen` those GroupNorms would never be trained, so the frozen cells keep torchvision's
# pretrained BatchNorm (held in eval mode), as Diffusion Policy's frozen ablation did. The paper-literal
# frozen variant: --train-arg=--policy.use_group_norm=true.
USE_GROUP_NORM = {"scratch": True, "frozen": False, "finetune": True}

# Weights the study's pretrained regimes start from: the policy's defaults (torchvision's ImageNet-1k
# ResNet-18; Meta's LVD-1689M ViT-S/16, gated on the Hub).
PRETRAINED_SOURCES = {encoder: default_pretrained_encoder(encoder) for encoder in ENCODERS}


def steps_for_epochs(epochs: float, episodes: int, frames: int, batch_size: int = BATCH_SIZE) -> int:
    """Optimizer steps for `epochs` passes over a dataset of `episodes` episodes and `frames` frames."""
    samples = max(1, frames - DROPPED_FRAMES_PER_EPISODE * episodes)
    return max(1, math.ceil(epochs * samples / batch_size))


def reference_steps(task: str) -> int:
    spec = TASKS[task]
    return steps_for_epochs(EPOCHS, spec.reference_episodes, spec.reference_frames)


def config_name(task: str, encoder: str, regime: str) -> str:
    return f"{task}_{encoder}_{regime}.json"


# ---- the CPU recipe ---------------------------------------------------------------------------------------
# The study's architecture trained from scratch in the hours a 2-core CPU affords: `configs/cpu/<task>_<encoder>
# .json`, generated beside the 24 study configs from these values. Each departure from the appendix and the
# measurement behind it is one row of docs/results/README.md's "What the CPU recipe changes" table.
RECIPES = ("study", "cpu")
CPU_RECIPE_DIR = "cpu"
CPU_POLICY_OVERRIDES = {
    # The package's pipeline, the one the recipe's runs measured: SpatialSoftmax head, [0, 1] images under the
    # ImageNet normalization, the ViT crop resized, `precision=auto` (the study's is the appendix's).
    "pipeline": "package",
    # A run 25x shorter than the study's: 5e-4 held constant after 100 warm-up steps (a cosine to zero over
    # 1200 steps cost Lift success), which also lets a finished run train on without a jump in the rate.
    "optimizer_lr": 5e-4,
    "scheduler_name": "constant_with_warmup",
    "scheduler_warmup_steps": 100,
    # Two (noise, timestep) draws per encoded window: more loss signal per step for ~5% of its time.
    "noise_draws_per_observation": 2,
    # The encoders back-propagate through the newest observation step only (the step 0.78-0.83x).
    "encoder_gradient_frames": "last",
    # Inference with DDIM in 10 steps. Training is unchanged: DDIM's forward noising is DDPM's, with the same
    # 100-step squaredcos_cap_v2 betas (tests/test_experiments_configs.py checks add_noise is identical).
    "noise_scheduler_type": "DDIM",
    "num_inference_steps": 10,
}
# DINOv3-S sees the whole 76 px crop resized to 64 px (4x4 patches): 16 tokens instead of 25.
CPU_ENCODER_OVERRIDES: dict[str, dict] = {"resnet18": {}, "dinov3_vits16": {"encoder_input_size": 64}}
CPU_NUM_WORKERS = 2  # the machine's two cores
# The recipe's training length per task and encoder, at batch 32: Lift's are measured (ResNet-18 reaches 0.90
# in 1200 steps; DINOv3-S's 2800 are the most its 2-hour budget lets it try); the others are the lengths their
# first runs train to, evaluated along the way (docs/results/README.md has what each reached).
CPU_STEPS: dict[tuple[str, str], int] = {
    ("lift", "resnet18"): 1200,
    ("lift", "dinov3_vits16"): 2800,
    ("can", "resnet18"): 3000,
    ("can", "dinov3_vits16"): 6000,
    ("square", "resnet18"): 4000,
    ("square", "dinov3_vits16"): 8000,
    ("pusht", "resnet18"): 8000,
    ("pusht", "dinov3_vits16"): 12000,
}
CPU_SAVE_EVERY_FRACTION = 4  # a checkpoint every quarter of the run, to resume from across sessions


def cpu_config_name(task: str, encoder: str) -> str:
    return f"{task}_{encoder}.json"
