"""What the benchmarks share: the study's robomimic-shaped policies, ours and LeRobot's built-in `diffusion`,
built on any device from the same features and settings, and the inputs they are timed on.

Both policies get the same U-Net, crop and scheduler settings, so a ratio between them measures the plugin,
not a difference in what they compute. "Identical settings" also turns off what only ours has (EMA, NHWC
convolutions under bf16). Encoders are randomly initialised; "pretrained" ones are saved to a directory and
loaded back through the same `from_pretrained` path as real weights.
"""

from __future__ import annotations

from pathlib import Path

import torch

CAMERAS = ("observation.images.agentview", "observation.images.robot0_eye_in_hand")

# The study's settings, shared by both policies (Diffusion Policy's robomimic windows and small U-Net).
SHARED = {"horizon": 16, "n_action_steps": 8, "crop_shape": (76, 76), "down_dims": (128, 256, 512),
          "diffusion_step_embed_dim": 64, "use_group_norm": True, "pretrained_backbone_weights": None}  # fmt: skip

# What only our policy has, turned off for a like-for-like comparison with the built-in.
IDENTICAL = {"use_ema": False, "encoder_channels_last": False}


def features():
    from lerobot.configs.types import FeatureType, PolicyFeature

    inputs = {key: PolicyFeature(FeatureType.VISUAL, (3, 84, 84)) for key in CAMERAS}
    inputs["observation.state"] = PolicyFeature(FeatureType.STATE, (9,))
    return inputs, {"action": PolicyFeature(FeatureType.ACTION, (10,))}


def batch(size: int, seed: int = 0, device: str | torch.device = "cpu") -> dict[str, torch.Tensor]:
    """A training batch as LeRobot's dataloader hands it over: 2 observation steps of both cameras and the
    state, a 16-step action chunk, and the frame indices and padding flags the frozen feature cache keys on
    (distinct frames, so after the first step every frame is cached: the steady state after one epoch)."""
    g = torch.Generator().manual_seed(seed)
    data = {key: torch.randn(size, 2, 3, 84, 84, generator=g) for key in CAMERAS}
    data["observation.state"] = torch.randn(size, 2, 9, generator=g)
    data["action"] = torch.randn(size, 16, 10, generator=g).clamp(-1, 1)
    data["action_is_pad"] = torch.zeros(size, 16, dtype=torch.bool)
    data["index"] = torch.arange(size) * 10 + 1
    data["observation.state_is_pad"] = torch.zeros(size, 2, dtype=torch.bool)
    return {key: value.to(device) for key, value in data.items()}


def observation(device: str | torch.device = "cpu") -> dict[str, torch.Tensor]:
    """One batch-1 observation of both observation steps, what `predict_action_chunk` takes."""
    g = torch.Generator().manual_seed(0)
    obs = {key: torch.randn(1, 2, 3, 84, 84, generator=g) for key in CAMERAS}
    obs["observation.state"] = torch.randn(1, 2, 9, generator=g)
    return {key: value.to(device) for key, value in obs.items()}


def builtin_policy(device: str | torch.device = "cpu", **overrides):
    """LeRobot's `diffusion` with its ResNet-18 encoder, from scratch, at the shared settings."""
    from lerobot.policies.diffusion.configuration_diffusion import DiffusionConfig
    from lerobot.policies.diffusion.modeling_diffusion import DiffusionPolicy

    inputs, outputs = features()
    settings = {**SHARED, "device": str(device), **overrides}
    return DiffusionPolicy(DiffusionConfig(input_features=inputs, output_features=outputs, **settings)).to(device)


def our_policy(encoder: str, regime: str, pretrained: dict[str, Path] | None = None,
               device: str | torch.device = "cpu", **overrides):  # fmt: skip
    """`diffusion_dinov3` at the shared settings with what only ours has turned off (`IDENTICAL`);
    `pretrained` maps encoder names to the directories `frozen` and `finetune` load."""
    from lerobot_dinov3.policy.configuration_diffusion_dinov3 import DiffusionDinov3Config
    from lerobot_dinov3.policy.modeling_diffusion_dinov3 import DiffusionDinov3Policy

    inputs, outputs = features()
    settings = {**SHARED, **IDENTICAL, "device": str(device), "vision_encoder": encoder, "encoder_regime": regime}
    if regime != "scratch":
        settings["pretrained_encoder"] = str(pretrained[encoder])
    settings.update(overrides)
    config = DiffusionDinov3Config(input_features=inputs, output_features=outputs, **settings)
    return DiffusionDinov3Policy(config).to(device)


def save_random_pretrained(root: Path, encoders: tuple[str, ...] = ("dinov3_vits16", "resnet18")) -> dict[str, Path]:
    """Random "pretrained" encoders in the layouts `pretrained_encoder` reads: a transformers DINOv3 directory
    of the shipped ViT-S/16 geometry, and a torchvision-layout ResNet-18 `model.safetensors`."""
    paths = {}
    if "dinov3_vits16" in encoders:
        from transformers import DINOv3ViTModel

        from lerobot_dinov3.policy.dinov3_architectures import DINOV3_ARCHITECTURES
        from lerobot_dinov3.policy.pretrained_encoders import dinov3_config

        paths["dinov3_vits16"] = root / "vits16"
        DINOv3ViTModel(dinov3_config(DINOV3_ARCHITECTURES["dinov3_vits16"]["config"])).save_pretrained(
            paths["dinov3_vits16"]
        )
    if "resnet18" in encoders:
        import torchvision
        from safetensors.torch import save_file

        paths["resnet18"] = root / "resnet18"
        paths["resnet18"].mkdir(parents=True, exist_ok=True)
        save_file(torchvision.models.resnet18().state_dict(), paths["resnet18"] / "model.safetensors")
    return paths
