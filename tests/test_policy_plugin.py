"""Plugin discovery, import weight, and the config's public interface."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from conftest import subprocess_env


def test_lerobot_discovers_the_plugin_by_distribution_name():
    from lerobot.configs import PreTrainedConfig
    from lerobot.utils.import_utils import register_third_party_plugins

    register_third_party_plugins()
    assert "diffusion_dinov3" in PreTrainedConfig.get_known_choices()


def test_import_is_light():
    """LeRobot imports the plugin in every script: the policy's modeling code, simulators, pygame and the
    dataset readers stay out until used, also once the env configs are built."""
    code = (
        "import sys, json; import lerobot_policy_dinov3; from lerobot_dinov3.envs import configs; "
        "configs.RobomimicEnvConfig(task='square', action_space='abs'); configs.PushtDPEnvConfig(); "
        "print(json.dumps(sorted(m for m in sys.modules if m.split('.')[0] in "
        "('robosuite', 'mujoco', 'gym_pusht', 'pygame', 'pymunk', 'h5py', 'zarr') or 'modeling_diffusion_dinov3' in m)))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=subprocess_env())
    assert out.returncode == 0, out.stderr
    assert json.loads(out.stdout.strip().splitlines()[-1]) == []


def test_the_package_itself_registers_nothing_and_imports_neither_torch_nor_lerobot():
    code = (
        "import sys, json; import lerobot_dinov3, lerobot_dinov3.hub.server, lerobot_dinov3.experts.parallel; "
        "print(json.dumps(sorted({m.split('.')[0] for m in sys.modules} & {'torch', 'lerobot', 'transformers', 'robosuite'})))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=subprocess_env())
    assert out.returncode == 0, out.stderr
    assert json.loads(out.stdout.strip().splitlines()[-1]) == []


def test_defaults_are_the_study_configuration():
    from policy_helpers import make_config

    cfg = make_config(down_dims=(128, 256, 512))
    assert (cfg.n_obs_steps, cfg.horizon, cfg.n_action_steps) == (2, 16, 8)
    assert tuple(cfg.crop_shape) == (76, 76) and cfg.crop_is_random
    assert (cfg.noise_scheduler_type, cfg.num_train_timesteps, cfg.beta_schedule) == ("DDPM", 100, "squaredcos_cap_v2")
    assert cfg.prediction_type == "epsilon" and cfg.clip_sample
    assert tuple(cfg.down_dims) == (128, 256, 512) and cfg.diffusion_step_embed_dim == 64
    assert (cfg.kernel_size, cfg.n_groups, cfg.use_film_scale_modulation) == (5, 8, True)
    assert cfg.use_separate_rgb_encoder_per_camera
    assert cfg.normalization_mapping["VISUAL"].value == "MEAN_STD"
    assert cfg.vision_encoder == "dinov3_vits16"
    assert cfg.pretrained_encoder == "facebook/dinov3-vits16-pretrain-lvd1689m"
    assert make_config(vision_encoder="dinov3_vitb16").pretrained_encoder == "facebook/dinov3-vitb16-pretrain-lvd1689m"
    assert make_config(vision_encoder="resnet18").pretrained_encoder == "torchvision:IMAGENET1K_V1"
    assert (cfg.use_ema, cfg.ema_power, cfg.ema_inv_gamma, cfg.ema_max_decay) == (True, 0.75, 1.0, 0.9999)
    opt = cfg.get_optimizer_preset()
    assert type(opt).__name__ == "FusedAdamWConfig" and opt.type == "adamw_fused" and opt.fused
    assert (opt.lr, tuple(opt.betas), opt.weight_decay) == (1e-4, (0.95, 0.999), 1e-6)
    assert type(make_config(optimizer_fused=False).get_optimizer_preset()).__name__ == "AdamWConfig"
    sched = cfg.get_scheduler_preset()
    assert (sched.name, sched.num_warmup_steps) == ("cosine", 500)


@pytest.mark.parametrize(
    ("overrides", "expected"),
    [
        ({"vision_encoder": "vit_giant"}, "Choose one of: dinov3_vits16, dinov3_vits16plus, dinov3_vitb16"),
        ({"encoder_regime": "partial"}, "Choose one of: scratch, frozen, finetune"),
        ({"vision_encoder": "resnet18", "finetune_last_n_blocks": 2}, "applies to the DINOv3 ViT encoders only"),
        ({"encoder_input_size": 100}, "multiple of the 16 px patch size"),
        ({"encoder_input_size": 64, "dinov3_crop_fit": "truncate"}, "set --policy.encoder_input_size=null"),
        ({"encoder_lr_scale": 0}, "encoder_lr_scale must be > 0"),
        ({"pretrained_backbone_weights": "ResNet18_Weights.IMAGENET1K_V1"}, "--policy.pretrained_encoder"),
    ],
)
def test_invalid_config_names_the_fix(overrides, expected):
    from policy_helpers import make_config

    with pytest.raises(ValueError, match=expected.replace("(", r"\(").replace(".", r"\.")):
        make_config(**overrides)


def test_crop_larger_than_image_says_what_to_pass():
    from policy_helpers import make_config

    with pytest.raises(ValueError, match=r"crop_shape \[96, 96\] is larger than the images .*--policy.crop_shape"):
        make_config(crop_shape=(96, 96)).validate_features()
