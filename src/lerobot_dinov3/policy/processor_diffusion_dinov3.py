"""Pre/post-processing for `diffusion_dinov3`: exactly LeRobot's diffusion pipelines.

Images arrive ImageNet-normalised from LeRobot's normalizer (dataset.use_imagenet_stats defaults to true),
so the encoders never normalise again.
"""

from __future__ import annotations

from typing import Any

import torch
from lerobot.policies.diffusion.processor_diffusion import make_diffusion_pre_post_processors
from lerobot.processor import PolicyAction, PolicyProcessorPipeline

from lerobot_dinov3.policy.configuration_diffusion_dinov3 import DiffusionDinov3Config


def make_diffusion_dinov3_pre_post_processors(
    config: DiffusionDinov3Config,
    dataset_stats: dict[str, dict[str, torch.Tensor]] | None = None,
) -> tuple[
    PolicyProcessorPipeline[dict[str, Any], dict[str, Any]],
    PolicyProcessorPipeline[PolicyAction, PolicyAction],
]:
    return make_diffusion_pre_post_processors(config, dataset_stats=dataset_stats)
