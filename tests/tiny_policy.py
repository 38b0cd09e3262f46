"""A small random-weight `diffusion_dinov3` policy directory that `lerobot-eval --policy.path=...` can load.

No dataset needed: the features come from an env config (through LeRobot's own env -> policy feature
mapping, so the keys are exactly what the env produces), and the normalisation stats are made up
(state/action min-max ranges, ImageNet mean/std for the cameras). Kept small so a 2-episode eval on the
CPU takes seconds: ResNet-18 from scratch, a 2-level U-Net, 2 DDIM denoising steps.
"""

from __future__ import annotations

from pathlib import Path

IMAGENET_MEAN = (0.485, 0.456, 0.406)
IMAGENET_STD = (0.229, 0.224, 0.225)


def tiny_policy_config(env_cfg, **overrides):
    from lerobot.configs.types import FeatureType
    from lerobot.envs.utils import env_to_policy_features

    from lerobot_dinov3.policy.configuration_diffusion_dinov3 import DiffusionDinov3Config

    features = env_to_policy_features(env_cfg)
    settings = dict(
        input_features={k: f for k, f in features.items() if f.type is not FeatureType.ACTION},
        output_features={k: f for k, f in features.items() if f.type is FeatureType.ACTION},
        device="cpu",
        push_to_hub=False,
        vision_encoder="resnet18",
        encoder_regime="scratch",
        down_dims=(16, 32),
        diffusion_step_embed_dim=16,
        horizon=8,
        n_obs_steps=2,
        n_action_steps=4,
        noise_scheduler_type="DDIM",
        num_train_timesteps=20,
        num_inference_steps=2,
        use_ema=False,
    )
    settings.update(overrides)
    return DiffusionDinov3Config(**settings)


def made_up_stats(config, state_range=(-1.0, 1.0), action_range=(-1.0, 1.0)) -> dict:
    import torch
    from lerobot.configs.types import FeatureType

    stats = {}
    for key, feature in {**config.input_features, **config.output_features}.items():
        if feature.type is FeatureType.VISUAL:
            stats[key] = {
                "mean": torch.tensor(IMAGENET_MEAN).view(3, 1, 1),
                "std": torch.tensor(IMAGENET_STD).view(3, 1, 1),
            }
        else:
            low, high = action_range if feature.type is FeatureType.ACTION else state_range
            stats[key] = {
                "min": torch.full(feature.shape, float(low)),
                "max": torch.full(feature.shape, float(high)),
                "mean": torch.full(feature.shape, (low + high) / 2),
                "std": torch.full(feature.shape, (high - low) / 4),
            }
    return stats


def save_tiny_policy(path: Path, env_cfg, state_range=(-1.0, 1.0), action_range=(-1.0, 1.0), **overrides) -> Path:
    """Write config.json, model.safetensors and both processor pipelines to `path`; returns `path`."""
    import torch
    from lerobot.policies.factory import make_pre_post_processors

    from lerobot_dinov3.policy.modeling_diffusion_dinov3 import DiffusionDinov3Policy

    torch.manual_seed(0)
    config = tiny_policy_config(env_cfg, **overrides)
    policy = DiffusionDinov3Policy(config)
    path = Path(path)
    policy.save_pretrained(path)
    pre, post = make_pre_post_processors(config, dataset_stats=made_up_stats(config, state_range, action_range))
    pre.save_pretrained(path)
    post.save_pretrained(path)
    return path
