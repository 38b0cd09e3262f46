"""Pre/post-processing for `diffusion_dinov3`: LeRobot's diffusion pipelines (rename -> batch -> device ->
normalize; unnormalize -> cpu), with Diffusion Policy's normalization (`normalization=diffusion_policy`) as
a pair of steps around the (un)normalizer that leave rotations and the gripper command unscaled, and with
`image_range=symmetric` a step before the normalizer that maps images to [-1, 1] (policy/normalization.py).

Images arrive ImageNet-normalised from LeRobot's normalizer (dataset.use_imagenet_stats defaults to true),
so the encoders never normalise again.
"""

from __future__ import annotations

import logging
from typing import Any

import torch
from lerobot.policies.diffusion.processor_diffusion import make_diffusion_pre_post_processors
from lerobot.processor import PolicyAction, PolicyProcessorPipeline
from lerobot.processor.factory import make_default_policy_processor_steps, make_policy_processor_pipelines
from lerobot.utils.constants import IMAGENET_STATS

from lerobot_dinov3.features import ACTION_KEY
from lerobot_dinov3.policy.configuration_diffusion_dinov3 import DiffusionDinov3Config
from lerobot_dinov3.policy.normalization import KeepUnscaledDims, RestoreUnscaledDims, SymmetricImageRange

logger = logging.getLogger("lerobot_dinov3")


def make_diffusion_dinov3_pre_post_processors(
    config: DiffusionDinov3Config,
    dataset_stats: dict[str, dict[str, torch.Tensor]] | None = None,
) -> tuple[
    PolicyProcessorPipeline[dict[str, Any], dict[str, Any]],
    PolicyProcessorPipeline[PolicyAction, PolicyAction],
]:
    unscaled = config.identity_normalized_dims if config.normalization == "diffusion_policy" else None
    symmetric = config.image_range == "symmetric"
    if not unscaled and not symmetric:
        return make_diffusion_pre_post_processors(config, dataset_stats=dataset_stats)
    s = make_default_policy_processor_steps(config, dataset_stats)
    input_steps = [s.rename_observations, s.add_batch_dim, s.to_device]
    if symmetric:
        _warn_unless_imagenet_stats(config, dataset_stats)
        input_steps.append(SymmetricImageRange(list(config.image_features)))
    if not unscaled:
        return make_policy_processor_pipelines(
            input_steps=[*input_steps, s.normalize], output_steps=[s.unnormalize, s.to_cpu]
        )
    unscaled_actions = {key: dims for key, dims in unscaled.items() if key == ACTION_KEY}
    return make_policy_processor_pipelines(
        input_steps=[*input_steps, KeepUnscaledDims(unscaled), s.normalize, RestoreUnscaledDims()],
        output_steps=[KeepUnscaledDims(unscaled_actions), s.unnormalize, RestoreUnscaledDims(), s.to_cpu],
    )


def _warn_unless_imagenet_stats(config: DiffusionDinov3Config, dataset_stats: dict | None) -> None:
    """[-1, 1] then the normalizer is Diffusion Policy's (2x - 1 - mean) / std only with ImageNet's mean and std,
    which lerobot-train puts in the cameras' stats with `dataset.use_imagenet_stats=true` (its default)."""
    mean = torch.tensor(IMAGENET_STATS["mean"]).flatten()
    for key in config.image_features:
        stats = (dataset_stats or {}).get(key) or {}
        if "mean" in stats and not torch.allclose(torch.as_tensor(stats["mean"]).flatten().float(), mean):
            logger.warning(
                "image_range=symmetric maps %r to [-1, 1] before a normalizer whose mean is not ImageNet's, so its "
                "images are not normalized as Diffusion Policy's; train with --dataset.use_imagenet_stats=true.",
                key,
            )
