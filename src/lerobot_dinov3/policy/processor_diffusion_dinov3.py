"""Pre/post-processing for `diffusion_dinov3`: LeRobot's diffusion pipelines, built from stats that carry
Diffusion Policy's normalization (`normalization=diffusion_policy`, see policy/normalization.py).

Images arrive ImageNet-normalised from LeRobot's normalizer (dataset.use_imagenet_stats defaults to true),
so the encoders never normalise again.
"""

from __future__ import annotations

from typing import Any

import torch
from lerobot.policies.diffusion.processor_diffusion import make_diffusion_pre_post_processors
from lerobot.processor import PolicyAction, PolicyProcessorPipeline

from lerobot_dinov3.policy.configuration_diffusion_dinov3 import DiffusionDinov3Config
from lerobot_dinov3.policy.normalization import diffusion_policy_stats


def make_diffusion_dinov3_pre_post_processors(
    config: DiffusionDinov3Config,
    dataset_stats: dict[str, dict[str, torch.Tensor]] | None = None,
) -> tuple[
    PolicyProcessorPipeline[dict[str, Any], dict[str, Any]],
    PolicyProcessorPipeline[PolicyAction, PolicyAction],
]:
    if dataset_stats is not None and config.normalization == "diffusion_policy" and config.identity_normalized_dims:
        dataset_stats = diffusion_policy_stats(dataset_stats, config.identity_normalized_dims)
    return make_diffusion_pre_post_processors(config, dataset_stats=dataset_stats)
