"""Pre/post-processing for `diffusion_dinov3`: LeRobot's diffusion pipelines (rename -> batch -> device ->
normalize; unnormalize -> cpu), with Diffusion Policy's normalization (`normalization=diffusion_policy`) as
a pair of steps around the (un)normalizer that leave rotations and the gripper command unscaled
(policy/normalization.py).

Images arrive ImageNet-normalised from LeRobot's normalizer (dataset.use_imagenet_stats defaults to true),
so the encoders never normalise again.
"""

from __future__ import annotations

from typing import Any

import torch
from lerobot.policies.diffusion.processor_diffusion import make_diffusion_pre_post_processors
from lerobot.processor import PolicyAction, PolicyProcessorPipeline
from lerobot.processor.factory import make_default_policy_processor_steps, make_policy_processor_pipelines

from lerobot_dinov3.features import ACTION_KEY
from lerobot_dinov3.policy.configuration_diffusion_dinov3 import DiffusionDinov3Config
from lerobot_dinov3.policy.normalization import KeepUnscaledDims, RestoreUnscaledDims


def make_diffusion_dinov3_pre_post_processors(
    config: DiffusionDinov3Config,
    dataset_stats: dict[str, dict[str, torch.Tensor]] | None = None,
) -> tuple[
    PolicyProcessorPipeline[dict[str, Any], dict[str, Any]],
    PolicyProcessorPipeline[PolicyAction, PolicyAction],
]:
    unscaled = config.identity_normalized_dims if config.normalization == "diffusion_policy" else None
    if not unscaled:
        return make_diffusion_pre_post_processors(config, dataset_stats=dataset_stats)
    s = make_default_policy_processor_steps(config, dataset_stats)
    unscaled_actions = {key: dims for key, dims in unscaled.items() if key == ACTION_KEY}
    return make_policy_processor_pipelines(
        input_steps=[
            s.rename_observations,
            s.add_batch_dim,
            s.to_device,
            KeepUnscaledDims(unscaled),
            s.normalize,
            RestoreUnscaledDims(),
        ],
        output_steps=[KeepUnscaledDims(unscaled_actions), s.unnormalize, RestoreUnscaledDims(), s.to_cpu],
    )
