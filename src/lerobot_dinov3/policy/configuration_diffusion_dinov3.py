"""Configuration of the `diffusion_dinov3` policy: LeRobot's Diffusion Policy with a swappable vision encoder.

Defaults are the DINOv3-Diffusion-Policy study's appendix configuration (Diffusion Policy's CNN recipe with
the small U-Net), not LeRobot's diffusion defaults, with the package's own pipeline of image range, encoder
input and head, and precision (`pipeline=paper` selects the appendix's). Every parent field keeps its meaning
and CLI flag; the new fields are `vision_encoder`, `encoder_regime`, `pretrained_encoder`, `encoder_lr_scale`,
`finetune_last_n_blocks`, `encoder_input_size`, `dinov3_pooling`, `encoder_gradient_frames`, `scheduler_decay_steps`,
the EMA settings, and `pipeline` with the fields it presets (`resnet_pooling`, `image_range`, `dinov3_crop_fit`,
`dinov3_rope_rescale`, `precision`); `compile_model` also compiles the camera backbones.

This module is imported at the start of every LeRobot script, so it must stay free of torch-heavy imports.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

from lerobot.configs import PreTrainedConfig
from lerobot.optim import AdamWConfig, OptimizerConfig
from lerobot.policies.diffusion.configuration_diffusion import DiffusionConfig

from lerobot_dinov3.policy.dinov3_architectures import DINOV3_ARCHITECTURES
from lerobot_dinov3.policy.encoder_choices import (
    ENCODER_REGIMES,
    VISION_ENCODERS,
    default_pretrained_encoder,
)
from lerobot_dinov3.policy.lr_schedule import WarmupStableDecaySchedulerConfig
from lerobot_dinov3.policy.normalization import identity_dims_from_names
from lerobot_dinov3.policy.precision import PRECISIONS, choose_precision

DINOV3_POOLINGS = ("cls", "spatial_softmax")
DINOV3_ATTENTIONS = ("auto", "sdpa", "eager")
DINOV3_CROP_FITS = ("resize", "pad", "truncate")
NORMALIZATIONS = ("diffusion_policy", "min_max")
ENCODER_GRADIENT_FRAMES = ("all", "last")
PIPELINES = ("package", "paper")
RESNET_POOLINGS = ("spatial_softmax", "avg")
IMAGE_RANGES = ("unit", "symmetric")

# What `pipeline` sets the fields left unset (None) to. `package` is this package's pipeline, the one every policy
# saved before the field existed was trained with; `paper` is the appendix's: Diffusion Policy's
# DiffusionUnetImagePolicy with its MultiImageObsEncoder (get_resnet's 512-d average pool, images mapped to
# [-1, 1] by the dataset's range normalizer before `imagenet_norm`), the 76 px crop fed to the ViT as it is, fp32,
# and the checkpoint's RoPE rescale (2.0, on in training) stated rather than inherited.
PIPELINE_PRESETS = {
    "package": {
        "resnet_pooling": "spatial_softmax",
        "image_range": "unit",
        "dinov3_crop_fit": "resize",
        "dinov3_rope_rescale": None,
        "precision": "auto",
    },
    "paper": {
        "resnet_pooling": "avg",
        "image_range": "symmetric",
        "dinov3_crop_fit": "truncate",
        "dinov3_rope_rescale": 2.0,
        "precision": "fp32",
    },
}
_VIT_ONLY = ("dinov3_crop_fit", "dinov3_rope_rescale")
_RESNET_ONLY = ("resnet_pooling",)


def _check_choice(field: str, value: str, choices: tuple[str, ...], example: str | None = None) -> None:
    if value not in choices:
        hint = f" (e.g. --policy.{field}={example})" if example else ""
        raise _invalid(f"Unknown {field} {value!r}. Choose one of: {', '.join(choices)}{hint}.")


def _invalid(message: str) -> ValueError:
    """A config error. LeRobot's CLI parser (draccus) replaces a ValueError raised while building the config
    with "Couldn't instantiate class ...", so the actionable message is also logged where the user sees it."""
    logging.getLogger("lerobot_dinov3").error(message)
    return ValueError(message)


@OptimizerConfig.register_subclass("adamw_fused")
@dataclass
class FusedAdamWConfig(AdamWConfig):
    """AdamW through PyTorch's fused kernel: one pass over all parameters instead of a Python loop per tensor
    (much faster than the per-tensor loop on CPU; benchmarks/train_step.py times it). Same update rule and
    hyper-parameters as `adamw`."""

    fused: bool = True


@PreTrainedConfig.register_subclass("diffusion_dinov3")
@dataclass
class DiffusionDinov3Config(DiffusionConfig):
    """Diffusion Policy (FiLM U-Net, DDPM/DDIM) conditioned on DINOv3 or ResNet-18 image features.

    Args (beyond `DiffusionConfig`):
        pipeline: `package` (default) or `paper`: presets the fields below that are left unset (None),
            `resnet_pooling`, `image_range`, `dinov3_crop_fit`, `dinov3_rope_rescale` and `precision`, to this
            package's pipeline or to the appendix's (`PIPELINE_PRESETS`). A field set explicitly wins over the
            preset, and two explicit settings that contradict each other are an error. With
            `encoder_input_size` set, the preset's crop fit gives way to `resize` (the ViT input is then the
            user's). Resolved once, so a saved policy records every resolved value.
        vision_encoder: `dinov3_vits16` (ViT-S/16), `dinov3_vits16plus`, `dinov3_vitb16`, `dinov3_vitl16`,
            or `resnet18` (GroupNorm trunk with the head `resnet_pooling` picks).
        encoder_regime: `scratch` (random init, all trained), `frozen` (pretrained, never updated, always in
            eval mode, no gradient), or `finetune` (pretrained, trained end to end).
        pretrained_encoder: where `frozen`/`finetune` read weights: a Hub id or a local directory
            (a transformers DINOv3 checkpoint; for ResNet-18 a directory or Hub repo holding a torchvision-layout
            `model.safetensors`), or `torchvision:IMAGENET1K_V1` for torchvision's own ImageNet weights.
            None picks the default for `vision_encoder`. Ignored by `scratch`.
        encoder_lr_scale: learning-rate multiplier for the pretrained backbone in `finetune` (Diffusion Policy's
            encoder ablation used 0.1). The new heads and the U-Net always use `optimizer_lr`.
        finetune_last_n_blocks: ViT only; with `finetune`, train only the last N transformer blocks (and the
            final norm). 0 trains all blocks.
        encoder_input_size: ViT only; None feeds the crop at its own size (fitted to the patch grid by
            `dinov3_crop_fit`), otherwise the crop is resized to this many pixels (a multiple of 16, e.g. 224).
        dinov3_crop_fit: ViT only, with `encoder_input_size=None`: how a crop whose side is not a multiple of
            the 16 px patch is fed (None: the pipeline's). `resize` (`package`) scales it bilinearly to the next
            multiple (76 -> 80 px, a 5x5 grid), `pad` pads its bottom/right edges with zeros (the ImageNet mean)
            to that size, and `truncate` (`paper`) is the paper-literal native input, where the patch convolution
            silently drops the last `side % 16` rows and columns (a 76 px crop is seen as 64 px: 29% of its
            pixels never reach the ViT).
        dinov3_rope_rescale: ViT only; transformers' `pos_embed_rescale`: in training mode the RoPE patch
            coordinates are multiplied by one factor drawn log-uniformly from [1/r, r] per forward (DINOv3's own
            pretraining augmentation); never in eval mode, so never at inference and never in `frozen`, whose
            backbone is held in eval mode (as Diffusion Policy's `freeze_encoder` holds its obs encoder). None
            keeps the checkpoint's value (2.0 in Meta's LVD-1689M checkpoints, transformers' default and the
            architectures we ship: `package`); `paper` states that 2.0; 1.0 turns it off.
        resnet_pooling: ResNet-18 only; the head on the trunk's last feature map (None: the pipeline's).
            `spatial_softmax` (`package`) is LeRobot's and robomimic's SpatialSoftmax (32 keypoints) -> Linear
            to 64 -> ReLU; `avg` (`paper`) is Diffusion Policy's `get_resnet` (torchvision's ResNet-18 with
            `fc = Identity`): the 512-d global average pool, no trained head.
        image_range: the pixel range the ImageNet normalization is applied to (None: the pipeline's). `unit`
            (`package`): LeRobot's [0, 1] images, so the encoders see (x - mean) / std. `symmetric` (`paper`):
            Diffusion Policy's image datasets first map [0, 1] to [-1, 1] (its range normalizer) and its obs
            encoder then applies `imagenet_norm`, so the encoders see (2x - 1 - mean) / std. A processor step
            before the normalizer does it, saved with the processors, so lerobot-eval applies it too.
        dinov3_pooling: `cls` (the normalised CLS token, as Diffusion Policy uses ViT features) or
            `spatial_softmax` (patch-token grid -> SpatialSoftmax -> Linear, mirroring the ResNet head).
        dinov3_attention: ViT only; the attention kernel. `sdpa` is PyTorch's fused scaled_dot_product_attention,
            `eager` transformers' matmul + softmax. `auto` picks `eager` when the ViT is trained on a CPU under bf16,
            where SDPA's CPU backward is slow on the ~21-token sequences of 76 px crops (benchmarks/train_step.py
            times the finetune step with both), and `sdpa` otherwise. Same attention either way.
        frozen_feature_cache: with `frozen`, compute the backbone once per dataset frame and crop position and
            reuse it on later steps (see policy/feature_cache.py: a bank of `frozen_cache_crops` crops per frame
            replaces a fresh random crop every step). Evaluation always runs the encoder live.
        frozen_cache_crops: crop positions cached per frame (centre + random ones; 1 = centre only).
        encoder_channels_last: ResNet only; under bf16 autocast feed the convolutions NHWC (channels_last)
            tensors, oneDNN's fast layout for native bf16 on CPU. No effect in fp32 or on the ViT.
        use_group_norm (LeRobot's field, with an automatic default here): ResNet-18 only. None picks GroupNorm
            (channels/16 groups, robomimic's and the paper's `use_group_norm: True`) for `scratch` and
            `finetune`, and keeps torchvision's pretrained BatchNorm for `frozen`, held in eval mode (fresh
            GroupNorm layers would never be trained there). true/false force either; `frozen` with true is
            the paper-literal variant.
        precision: `auto` (`package`), `fp32` (`paper`: Diffusion Policy trains in fp32) or `bf16`; None: the
            pipeline's. Sets LeRobot's `use_amp` (bf16 autocast in
            lerobot-train and lerobot-eval) from the hardware: bf16 only where it is native (CUDA with bf16, a
            CPU with AMX or AVX512-BF16) and measured faster; fp32 elsewhere. See policy/precision.py.
            `use_amp` itself is derived and should not be passed.
        normalization: how `observation.state` and `action` are scaled. `diffusion_policy` (default) follows
            Diffusion Policy on robomimic data: positions and gripper qpos min-max to [-1, 1], the eef
            quaternion, the action's rotation_6d and gripper command (and every delta action dimension) left
            as they are. Which dimensions those are is read from the dataset's feature names
            (`identity_normalized_dims`). `min_max` is LeRobot's default, min-max on every dimension.
        identity_normalized_dims: filled in from the dataset's feature names when the policy is made for a
            dataset: per feature, the dimensions `diffusion_policy` normalization leaves unscaled.
        encoder_architecture: filled in automatically with the pretrained checkpoint's architecture (JSON), so a
            saved policy is rebuilt without contacting the Hub.
        compile_model (LeRobot's field, wider here): torch.compile the camera backbones as well as the U-Net, in
            `compile_mode` (see policy/compiled_modules.py). It pays in long runs: the first step pays for
            compiling, later DINOv3-S finetune steps under bf16 are faster (benchmarks/train_step.py times both).
        optimizer_fused: use PyTorch's fused AdamW kernel (`--optimizer.type=adamw_fused`); false gives
            LeRobot's plain `adamw`.
        noise_draws_per_observation: training only; how many (noise, timestep) pairs the diffusion loss draws
            for each encoded observation (each window's action chunk is noised that many times, and all of
            them are denoised against the same conditioning). The camera encoders run once per window, so the
            extra draws cost only the U-Net: for ResNet-18 scratch at batch 32 the U-Net's forward+backward is
            a small share of the step (benchmarks/noise_draws.py times both). 1 is Diffusion Policy's estimator;
            more draws estimate the same loss with less variance. Inference is unchanged.
        encoder_gradient_frames: training only; which observation steps the trained camera encoders learn
            from. `all` (default, Diffusion Policy's) back-propagates through the images of every step. `last`
            back-propagates through the newest step's images only and encodes the earlier steps without
            autograd: no stored activations and no backward pass for them, so with 2 observation steps the
            encoders' backward work halves. Every frame still trains the encoders, as the newest frame of the
            windows that end on it; the U-Net still sees and learns from all steps' features. One difference
            in augmentation: LeRobot draws one random crop offset per camera and batch, and the two parts draw
            one each. Inference is unchanged. Not for `frozen`, which has no encoder gradients.
        scheduler_decay_steps: with `scheduler_name=constant_with_warmup`, the last this many steps of the run
            bring the rate down to zero along a cosine (warmup-stable-decay, policy/lr_schedule.py); 0 (default)
            keeps it constant to the end. The decay is placed by the run's `--steps`, so extending a finished
            run restarts at the peak rate.
        use_ema: keep an exponential moving average of the weights (Diffusion Policy's schedule); the EMA weights
            are the ones used for inference in eval mode, evaluated by lerobot-eval and saved with the policy.
    """

    # Diffusion Policy's windows: 2 observations, 16 predicted actions, 8 executed.
    horizon: int = 16
    n_action_steps: int = 8

    # robomimic's 84 px images, random 76 px crop at train time, centre crop at eval.
    crop_shape: tuple[int, int] | None = (76, 76)
    crop_is_random: bool = True
    # LeRobot's own torchvision download is never used; pretrained weights go through `pretrained_encoder`.
    pretrained_backbone_weights: str | None = None
    use_group_norm: bool | None = None

    # The study's small U-Net (Diffusion Policy's default is [512, 1024, 2048] / 128).
    down_dims: tuple[int, ...] = (128, 256, 512)
    diffusion_step_embed_dim: int = 64

    pipeline: str = "package"
    vision_encoder: str = "dinov3_vits16"
    encoder_regime: str = "finetune"
    pretrained_encoder: str | None = None
    encoder_lr_scale: float = 1.0
    finetune_last_n_blocks: int = 0
    encoder_input_size: int | None = None
    dinov3_pooling: str = "cls"
    dinov3_attention: str = "auto"
    dinov3_crop_fit: str | None = None
    dinov3_rope_rescale: float | None = None
    resnet_pooling: str | None = None
    image_range: str | None = None
    encoder_architecture: str | None = None
    frozen_feature_cache: bool = True
    frozen_cache_crops: int = 4
    encoder_channels_last: bool = True

    optimizer_fused: bool = True

    precision: str | None = None
    normalization: str = "diffusion_policy"
    identity_normalized_dims: dict[str, list[int]] | None = None

    noise_draws_per_observation: int = 1
    encoder_gradient_frames: str = "all"

    scheduler_decay_steps: int = 0

    use_ema: bool = True
    ema_power: float = 0.75
    ema_inv_gamma: float = 1.0
    ema_min_decay: float = 0.0
    ema_max_decay: float = 0.9999
    ema_update_after_step: int = 0

    def __post_init__(self):
        if self.use_group_norm is None:
            self.use_group_norm = self.encoder_regime != "frozen"
        super().__post_init__()
        _check_choice("vision_encoder", self.vision_encoder, VISION_ENCODERS, example="dinov3_vits16")
        _check_choice("encoder_regime", self.encoder_regime, ENCODER_REGIMES, example="frozen")
        self._resolve_pipeline()
        _check_choice("dinov3_pooling", self.dinov3_pooling, DINOV3_POOLINGS)
        _check_choice("dinov3_attention", self.dinov3_attention, DINOV3_ATTENTIONS)
        if self.dinov3_crop_fit is not None:  # a ResNet-18 config may carry it (saved ones say `resize`), unused
            _check_choice("dinov3_crop_fit", self.dinov3_crop_fit, DINOV3_CROP_FITS)
        if self.resnet_pooling is not None:
            _check_choice("resnet_pooling", self.resnet_pooling, RESNET_POOLINGS)
        _check_choice("image_range", self.image_range, IMAGE_RANGES)
        _check_choice("precision", self.precision, PRECISIONS)
        _check_choice("normalization", self.normalization, NORMALIZATIONS)
        _check_choice("encoder_gradient_frames", self.encoder_gradient_frames, ENCODER_GRADIENT_FRAMES)
        # LeRobot's scripts read `use_amp`; it is decided again on every load, for the machine it runs on.
        self.use_amp = choose_precision(self.precision, self.device).use_amp
        if self.pretrained_backbone_weights is not None:
            raise _invalid(
                "pretrained_backbone_weights is LeRobot's torchvision download and is not used by diffusion_dinov3; "
                "pass --policy.encoder_regime=frozen|finetune with --policy.pretrained_encoder=... instead."
            )
        if self.pretrained_encoder is None:
            self.pretrained_encoder = default_pretrained_encoder(self.vision_encoder)
        if self.encoder_lr_scale <= 0:
            raise _invalid(f"encoder_lr_scale must be > 0, got {self.encoder_lr_scale}.")
        if self.finetune_last_n_blocks < 0:
            raise _invalid(f"finetune_last_n_blocks must be >= 0, got {self.finetune_last_n_blocks}.")
        if self.finetune_last_n_blocks and not self.is_vit:
            raise _invalid(
                "finetune_last_n_blocks applies to the DINOv3 ViT encoders only; "
                f"vision_encoder={self.vision_encoder!r} has no transformer blocks. Leave it at 0."
            )
        if self.encoder_input_size is not None and (self.encoder_input_size <= 0 or self.encoder_input_size % 16 != 0):
            raise _invalid(
                f"encoder_input_size must be a positive multiple of the 16 px patch size (e.g. 224), "
                f"got {self.encoder_input_size}; use null to feed the crop at its native size."
            )
        if self.encoder_input_size is not None and self.dinov3_crop_fit not in (None, "resize"):
            # A resized crop has no edge to pad or cut: the two settings would silently disagree.
            raise _invalid(
                f"dinov3_crop_fit={self.dinov3_crop_fit!r} applies to the crop at its native size, but "
                f"encoder_input_size={self.encoder_input_size} resizes it; set --policy.encoder_input_size=null "
                f"to use dinov3_crop_fit, or leave dinov3_crop_fit at 'resize'."
            )
        if self.dinov3_rope_rescale is not None and self.dinov3_rope_rescale < 1.0:
            raise _invalid(
                f"dinov3_rope_rescale must be >= 1 (the RoPE coordinates are rescaled by a factor in [1/r, r]; "
                f"1 turns it off), got {self.dinov3_rope_rescale}."
            )
        if self.noise_draws_per_observation < 1:
            raise _invalid(f"noise_draws_per_observation must be >= 1, got {self.noise_draws_per_observation}.")
        if self.encoder_gradient_frames != "all" and self.encoder_regime == "frozen":
            raise _invalid(
                f"encoder_gradient_frames={self.encoder_gradient_frames!r} limits which frames train the encoders, "
                "but encoder_regime='frozen' trains none; leave encoder_gradient_frames at 'all'."
            )
        if self.scheduler_decay_steps < 0:
            raise _invalid(f"scheduler_decay_steps must be >= 0, got {self.scheduler_decay_steps}.")
        if self.scheduler_decay_steps and self.scheduler_name != "constant_with_warmup":
            raise _invalid(
                f"scheduler_decay_steps adds a decaying tail to the constant_with_warmup schedule, but "
                f"scheduler_name={self.scheduler_name!r} has its own shape; pass "
                "--policy.scheduler_name=constant_with_warmup or leave scheduler_decay_steps at 0."
            )
        if self.frozen_cache_crops < 1:
            raise _invalid(f"frozen_cache_crops must be >= 1, got {self.frozen_cache_crops}.")
        if not 0.0 <= self.ema_min_decay <= self.ema_max_decay <= 1.0:
            raise _invalid("EMA decays must satisfy 0 <= ema_min_decay <= ema_max_decay <= 1.")

    def _resolve_pipeline(self) -> None:
        """Fill the fields left unset from `PIPELINE_PRESETS[pipeline]`, those of this encoder's family only."""
        _check_choice("pipeline", self.pipeline, PIPELINES, example="paper")
        # `dinov3_crop_fit` is let through on ResNet-18: the configs saved before `pipeline` carry it there.
        other_family = _RESNET_ONLY if self.is_vit else ("dinov3_rope_rescale",)
        for field in other_family:
            if getattr(self, field) is not None:
                family = "ResNet-18" if field in _RESNET_ONLY else "DINOv3 ViT"
                raise _invalid(
                    f"{field} applies to the {family} encoder only, but vision_encoder={self.vision_encoder!r}; "
                    f"leave {field} unset (null)."
                )
        not_this_family = _RESNET_ONLY if self.is_vit else _VIT_ONLY
        for field, value in PIPELINE_PRESETS[self.pipeline].items():
            if getattr(self, field) is not None or field in not_this_family:
                continue
            if field == "dinov3_crop_fit" and self.encoder_input_size is not None:
                value = "resize"  # an explicit input size is the ViT's input; the preset's fit gives way
            setattr(self, field, value)

    def set_dataset_feature_metadata(self, features: dict[str, dict]) -> None:
        """Called by LeRobot's `make_policy` with the dataset's features: remember which state and action
        dimensions Diffusion Policy's normalization leaves unscaled (saved with the policy's config)."""
        self.identity_normalized_dims = identity_dims_from_names(features)

    @property
    def is_vit(self) -> bool:
        return self.vision_encoder in DINOV3_ARCHITECTURES

    @property
    def uses_pretrained_encoder(self) -> bool:
        return self.encoder_regime != "scratch"

    def get_optimizer_preset(self) -> AdamWConfig:
        # Diffusion Policy trains with AdamW (LeRobot's diffusion preset is plain Adam).
        return (FusedAdamWConfig if self.optimizer_fused else AdamWConfig)(
            lr=self.optimizer_lr,
            betas=self.optimizer_betas,
            eps=self.optimizer_eps,
            weight_decay=self.optimizer_weight_decay,
        )

    def get_scheduler_preset(self):
        if self.scheduler_decay_steps:
            return WarmupStableDecaySchedulerConfig(
                num_warmup_steps=self.scheduler_warmup_steps, num_decay_steps=self.scheduler_decay_steps
            )
        return super().get_scheduler_preset()

    def validate_features(self) -> None:
        if self.crop_shape is not None and self.resize_shape is None:
            for key, feature in self.image_features.items():
                _, height, width = feature.shape
                if self.crop_shape[0] > height or self.crop_shape[1] > width:
                    raise _invalid(
                        f"crop_shape {list(self.crop_shape)} is larger than the images of {key!r} "
                        f"({height}x{width}). Pass --policy.crop_shape='[h,w]' with h <= {height} and "
                        f"w <= {width} (Diffusion Policy crops 84 px robomimic images to 76 and 96 px Push-T "
                        "images to 84), or --policy.crop_shape=null to disable cropping."
                    )
        super().validate_features()
