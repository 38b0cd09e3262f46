"""Small builders for in-process policy tests."""

from __future__ import annotations

import pytest
import torch
from lerobot.configs.types import FeatureType, PolicyFeature

CAMERAS = ("observation.images.agentview", "observation.images.robot0_eye_in_hand")


def robomimic_features(action_dim: int = 10):
    inputs = {key: PolicyFeature(FeatureType.VISUAL, (3, 84, 84)) for key in CAMERAS}
    inputs["observation.state"] = PolicyFeature(FeatureType.STATE, (9,))
    return inputs, {"action": PolicyFeature(FeatureType.ACTION, (action_dim,))}


def make_config(**overrides):
    from lerobot_dinov3.policy.configuration_diffusion_dinov3 import DiffusionDinov3Config

    inputs, outputs = robomimic_features()
    settings = {"input_features": inputs, "output_features": outputs, "device": "cpu", "down_dims": (32, 64, 128)}
    settings.update(overrides)
    return DiffusionDinov3Config(**settings)


def pretrained_policy(encoder: str, regime: str, pretrained_dirs, **overrides):
    """A `diffusion_dinov3` policy whose frozen/finetune encoder loads the conftest's saved tiny weights."""
    from lerobot_dinov3.policy.modeling_diffusion_dinov3 import DiffusionDinov3Policy

    config = make_config(vision_encoder=encoder, encoder_regime=regime,
                         pretrained_encoder=str(pretrained_dirs[encoder]), **overrides)  # fmt: skip
    return DiffusionDinov3Policy(config)


def training_batch(batch_size: int = 3, seed: int = 0) -> dict[str, torch.Tensor]:
    g = torch.Generator().manual_seed(seed)
    batch = {key: torch.randn(batch_size, 2, 3, 84, 84, generator=g) for key in CAMERAS}
    batch["observation.state"] = torch.randn(batch_size, 2, 9, generator=g)
    batch["action"] = torch.randn(batch_size, 16, 10, generator=g).clamp(-1, 1)
    batch["action_is_pad"] = torch.zeros(batch_size, 16, dtype=torch.bool)
    return batch


def observation(batch_size: int = 1, seed: int = 1) -> dict[str, torch.Tensor]:
    g = torch.Generator().manual_seed(seed)
    obs = {key: torch.randn(batch_size, 3, 84, 84, generator=g) for key in CAMERAS}
    obs["observation.state"] = torch.randn(batch_size, 9, generator=g)
    return obs


def train_steps(policy, steps: int = 2, seed: int = 0) -> None:
    from lerobot.optim import AdamWConfig

    optimizer = AdamWConfig(lr=1e-2, weight_decay=0.0).build(policy.get_optim_params())
    policy.train()
    for step in range(steps):
        loss, _ = policy.forward(training_batch(seed=seed + step))
        loss.backward()
        optimizer.step()
        optimizer.zero_grad()
        policy.update()


def _native_bf16_cpu() -> bool:
    from lerobot_dinov3.policy.precision import cpu_bf16

    return cpu_bf16().native


needs_native_bf16 = pytest.mark.skipif(
    not _native_bf16_cpu(), reason="this CPU has no native bf16 (AMX / AVX512-BF16): bf16 is emulated here"
)
