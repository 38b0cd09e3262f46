"""The encoder seam: one module per camera that maps ImageNet-normalised images to a feature vector.

`CameraEncoder` = crop (random per sample at train time, centre at eval, as robomimic's CropRandomizer)
-> backbone features. The backbone is either a DINOv3 ViT (`Dinov3Features`) or LeRobot's own ResNet-18
encoder (`DiffusionRgbEncoder`: trunk -> SpatialSoftmax -> Linear, or with `resnet_pooling=avg` Diffusion
Policy's trunk -> global average pool). The regime decides what trains:
`frozen` keeps the pretrained part in eval mode under no_grad, whatever `policy.train()` says.
"""

from __future__ import annotations

import contextlib
import copy
import json

import torch
import torch.nn.functional as F
from lerobot.policies.diffusion import modeling_diffusion as md
from torch import Tensor, nn

from lerobot_dinov3.policy.compiled_modules import frozen_weights_compilation
from lerobot_dinov3.policy.configuration_diffusion_dinov3 import DiffusionDinov3Config
from lerobot_dinov3.policy.dinov3_architectures import DINOV3_ARCHITECTURES
from lerobot_dinov3.policy.feature_cache import FrozenFeatureCache
from lerobot_dinov3.policy.pretrained_encoders import (
    architecture_to_json,
    dinov3_config,
    load_dinov3,
    load_resnet18_trunk,
)


class RandomOrCenterCrop(nn.Module):
    """Crop (N, C, H, W) to `size`: an independent random offset per image in train mode, centre in eval."""

    def __init__(self, size: tuple[int, int], random: bool):
        super().__init__()
        self.size = tuple(size)
        self.random = random

    def forward(self, x: Tensor) -> Tensor:
        (h, w), (height, width) = self.size, x.shape[-2:]
        if (h, w) == (height, width):
            return x
        if not (self.training and self.random):
            top, left = (height - h) // 2, (width - w) // 2
            return x[..., top : top + h, left : left + w]
        n = x.shape[0]
        top = torch.randint(0, height - h + 1, (n, 1), device=x.device)
        left = torch.randint(0, width - w + 1, (n, 1), device=x.device)
        rows = (top + torch.arange(h, device=x.device))[:, None, :, None]
        cols = (left + torch.arange(w, device=x.device))[:, None, None, :]
        batch = torch.arange(n, device=x.device)[:, None, None, None]
        channels = torch.arange(x.shape[1], device=x.device)[None, :, None, None]
        return x[batch, channels, rows, cols]


class Dinov3Features(nn.Module):
    """DINOv3 ViT -> one vector per image: the CLS token, or a SpatialSoftmax over the patch-token grid."""

    def __init__(self, vit: nn.Module, config: DiffusionDinov3Config, crop_hw: tuple[int, int]):
        super().__init__()
        self.vit = vit
        # The mask token is only used for masked-image pretraining; left trainable it would never get a
        # gradient, which DistributedDataParallel rejects.
        self.vit.embeddings.mask_token.requires_grad_(False)
        self.pooling = config.dinov3_pooling
        self.attention = config.dinov3_attention
        hidden, patch = vit.config.hidden_size, vit.config.patch_size
        self.crop_fit = "resize" if config.encoder_input_size else config.dinov3_crop_fit
        if config.encoder_input_size:
            self.input_hw = (config.encoder_input_size, config.encoder_input_size)
        elif self.crop_fit == "truncate":  # the patch convolution drops the rows and columns past the grid
            self.input_hw = tuple(crop_hw)
        else:  # the next multiple of the patch size, so that every pixel of the crop reaches a patch
            self.input_hw = tuple(-(-side // patch) * patch for side in crop_hw)
        self.grid = (self.input_hw[0] // patch, self.input_hw[1] // patch)
        self.prefix_tokens = 1 + vit.config.num_register_tokens
        if self.pooling == "cls":
            self.head = None
            self.feature_dim = hidden
        else:
            keypoints = config.spatial_softmax_num_keypoints
            self.head = nn.Sequential(
                md.SpatialSoftmax((hidden, *self.grid), num_kp=keypoints),
                nn.Flatten(),
                nn.Linear(2 * keypoints, 2 * keypoints),
                nn.ReLU(),
            )
            self.feature_dim = 2 * keypoints

    def fit_to_patches(self, x: Tensor) -> Tensor:
        """The crop as the ViT takes it: resized or zero-padded (the ImageNet mean) to `input_hw`."""
        if tuple(x.shape[-2:]) == self.input_hw:
            return x
        if self.crop_fit == "pad":
            return F.pad(x, (0, self.input_hw[1] - x.shape[-1], 0, self.input_hw[0] - x.shape[-2]))
        return F.interpolate(x, size=self.input_hw, mode="bilinear", align_corners=False)

    def backbone_features(self, x: Tensor) -> Tensor:
        x = self.fit_to_patches(x)
        attention = self.attention_kernel(x)
        if self.vit.config._attn_implementation != attention:
            # transformers looks the kernel up on every forward, so switching is just this assignment.
            self.vit.config._attn_implementation = attention
        tokens = self.vit(pixel_values=x).last_hidden_state
        if self.head is None:
            return tokens[:, 0]
        patches = tokens[:, self.prefix_tokens :]
        return patches.transpose(1, 2).reshape(x.shape[0], -1, *self.grid)

    def attention_kernel(self, x: Tensor) -> str:
        if self.attention != "auto":
            return self.attention
        # On a CPU under bf16, SDPA's fused backward is the slowest part of a ViT training step at the
        # study's sequence length (21 tokens; benchmarks/results/train_step.txt). Elsewhere SDPA stays.
        backward = torch.is_grad_enabled() and any(p.requires_grad for p in self.vit.parameters())
        return "eager" if backward and x.device.type == "cpu" and _bf16_active(x) else "sdpa"

    def head_features(self, features: Tensor) -> Tensor:
        return features if self.head is None else self.head(features)

    @property
    def pretrained_module(self) -> nn.Module:
        return self.vit

    def trainable_blocks(self, last_n: int) -> list[nn.Module]:
        """The modules that `finetune_last_n_blocks=last_n` trains: the last N blocks and the final norm."""
        return [*self.vit.model.layer[-last_n:], self.vit.norm]


class Resnet18Features(nn.Module):
    """LeRobot's ResNet-18 encoder, cropping done by us. `resnet_pooling=spatial_softmax`: its trunk ->
    SpatialSoftmax(32) -> Linear(64) -> ReLU. `avg`: Diffusion Policy's `get_resnet` (torchvision's ResNet-18
    with `fc = Identity`): the trunk's last feature map averaged to one 512-d vector, no trained head."""

    def __init__(self, config: DiffusionDinov3Config):
        super().__init__()
        # LeRobot's encoder crops itself; we build it with the crop geometry (for its dry run) and then turn
        # its crop off, so train/eval cropping has one implementation (per-sample, in CameraEncoder).
        self.encoder = md.DiffusionRgbEncoder(config)
        self.encoder.do_crop = False
        self.average = config.resnet_pooling == "avg"
        if self.average:
            # No SpatialSoftmax or Linear: parameters that never get a gradient would sit in the optimizer,
            # the EMA and the checkpoint, and DistributedDataParallel rejects them.
            self.encoder.pool = self.encoder.out = None
            self.feature_dim = self.encoder.backbone[-1][-1].conv2.out_channels  # layer4's last block: 512
        else:
            self.feature_dim = self.encoder.feature_dim
        self.channels_last = config.encoder_channels_last

    def backbone_features(self, x: Tensor) -> Tensor:
        if self.channels_last and _bf16_active(x):
            # oneDNN's bf16 (AMX) convolutions are fastest on NHWC inputs (benchmarks/encoder_flops.py). The
            # weights keep the default layout: safetensors saves only contiguous tensors, and oneDNN reorders
            # them internally either way. In fp32 the layout gains little (benchmarks/encoder_flops.py times
            # both), so it stays off there.
            x = x.contiguous(memory_format=torch.channels_last)
        features = self.encoder.backbone(x)
        if self.average:
            # torchvision's avgpool + flatten. It has no weights, so it belongs to the fixed function a frozen
            # backbone's feature cache stores: 512 values per crop instead of the 512 x 3 x 3 map.
            return torch.flatten(F.adaptive_avg_pool2d(features, 1), start_dim=1)
        return features

    def head_features(self, features: Tensor) -> Tensor:
        if self.average:
            return features
        pooled = torch.flatten(self.encoder.pool(features), start_dim=1)
        return self.encoder.relu(self.encoder.out(pooled))

    @property
    def pretrained_module(self) -> nn.Module:
        return self.encoder.backbone


def _bf16_active(x: Tensor) -> bool:
    if x.dtype == torch.bfloat16:
        return True
    device = x.device.type
    return torch.is_autocast_enabled(device) and torch.get_autocast_dtype(device) == torch.bfloat16


class CameraEncoder(nn.Module):
    """Crop -> backbone -> head for one camera, with the regime's rules on what trains."""

    def __init__(self, features: nn.Module, config: DiffusionDinov3Config, crop: nn.Module | None):
        super().__init__()
        self.crop = crop
        self.features = features
        self.feature_dim = features.feature_dim
        self.frozen = config.encoder_regime == "frozen"
        # Set by compile_diffusion_modules. Only then does a frozen backbone run under inductor's freezing
        # patch: importing inductor's config is slow, a cost an eager policy should not pay.
        self.compiled = False
        # A plain attribute, not a submodule: cached features are training-time state, never saved.
        self.feature_cache = (
            FrozenFeatureCache(_crop_hw(config), config.frozen_cache_crops, config.crop_is_random)
            if self.frozen and config.frozen_feature_cache and crop is not None
            else None
        )
        if self.frozen:
            features.pretrained_module.requires_grad_(False)
        elif config.encoder_regime == "finetune" and config.finetune_last_n_blocks:
            features.pretrained_module.requires_grad_(False)
            for block in features.trainable_blocks(config.finetune_last_n_blocks):
                block.requires_grad_(True)
            if hasattr(features.pretrained_module, "embeddings"):
                features.pretrained_module.embeddings.mask_token.requires_grad_(False)

    def train(self, mode: bool = True) -> CameraEncoder:
        super().train(mode)
        if self.frozen:
            # lerobot-train calls policy.train() before every step; a frozen encoder must stay a fixed
            # function (no BatchNorm statistic drift, no DINOv3 RoPE rescale augmentation).
            self.features.pretrained_module.eval()
        return self

    def pretrained_parameters(self) -> list[nn.Parameter]:
        return list(self.features.pretrained_module.parameters())

    def cached_forward(self, frame_keys: Tensor, images: Tensor) -> Tensor:
        """Training with a frozen backbone: (B, S) dataset frame keys and their (B, S, C, H, W) images ->
        (B, S, feature_dim), the backbone output read from the cache and only the head computed."""
        backbone = self.feature_cache.lookup(frame_keys, images, self._frozen_backbone)
        return self.features.head_features(backbone.flatten(0, 1)).reshape(*frame_keys.shape, -1)

    def forward(self, x: Tensor) -> Tensor:
        if self.crop is not None:
            x = self.crop(x)
        backbone = self._frozen_backbone(x) if self.frozen else self.features.backbone_features(x)
        return self.features.head_features(backbone)

    def _frozen_backbone(self, x: Tensor) -> Tensor:
        freezing = frozen_weights_compilation() if self.compiled else contextlib.nullcontext()
        with torch.no_grad(), freezing:
            return self.features.backbone_features(x)


def _crop_hw(config: DiffusionDinov3Config) -> tuple[int, int]:
    if config.crop_shape is not None:
        return tuple(config.crop_shape)
    shape = next(iter(config.image_features.values())).shape
    return tuple(config.resize_shape or shape[1:])


def _build_dinov3(config: DiffusionDinov3Config, load_weights: bool) -> nn.Module:
    vit = _dinov3_model(config, load_weights)
    if config.dinov3_rope_rescale is not None:
        # After the architecture is recorded, which stays the checkpoint's: the override is the policy's own.
        # transformers reads it on every training-mode forward; None is its "off", 1.0 would still draw.
        vit.config.pos_embed_rescale = config.dinov3_rope_rescale if config.dinov3_rope_rescale > 1 else None
    return vit


def _dinov3_model(config: DiffusionDinov3Config, load_weights: bool) -> nn.Module:
    from transformers import DINOv3ViTModel

    if config.uses_pretrained_encoder and load_weights:
        vit = load_dinov3(config.pretrained_encoder)
        config.encoder_architecture = architecture_to_json(vit.config)
        return vit
    if config.uses_pretrained_encoder and config.encoder_architecture:
        # A saved policy: its weights come from model.safetensors, the geometry from its own config.
        return DINOv3ViTModel(dinov3_config(json.loads(config.encoder_architecture)))
    return DINOv3ViTModel(dinov3_config(DINOV3_ARCHITECTURES[config.vision_encoder]["config"]))


def make_camera_encoders(config: DiffusionDinov3Config, n: int, load_weights: bool) -> list[CameraEncoder]:
    """`n` independent encoders (one per camera), reading pretrained weights once."""
    crop = RandomOrCenterCrop(config.crop_shape, config.crop_is_random) if config.crop_shape else None
    if config.is_vit:
        features = Dinov3Features(_build_dinov3(config, load_weights), config, _crop_hw(config))
    else:
        features = Resnet18Features(config)
        if config.uses_pretrained_encoder and load_weights:
            load_resnet18_trunk(
                features.pretrained_module, config.pretrained_encoder, keep_batchnorm=not config.use_group_norm
            )
    first = CameraEncoder(features, config, crop)
    return [first] + [copy.deepcopy(first) for _ in range(n - 1)]
