"""What the policy really receives: Diffusion Policy's normalization of state and action, and crops that
reach the ViT whole."""

from __future__ import annotations

import json

import pytest
import torch

from policy_helpers import make_config

QUAT, POS = slice(3, 7), slice(0, 3)  # observation.state = eef_pos(3) + eef_quat(4) + gripper_qpos(2)
ROT6D_GRIPPER = slice(3, 10)  # abs action = pos(3) + rotation_6d(6) + gripper command(1)


def _lerobot_train_processors(dataset_root, **policy_overrides):
    """The policy and processors exactly as lerobot-train builds them for a dataset on disk."""
    from lerobot.datasets.lerobot_dataset import LeRobotDataset
    from lerobot.policies.factory import make_policy, make_pre_post_processors

    from lerobot_dinov3.policy.configuration_diffusion_dinov3 import DiffusionDinov3Config

    dataset = LeRobotDataset("test/tiny_robomimic", root=dataset_root)
    config = DiffusionDinov3Config(vision_encoder="resnet18", encoder_regime="scratch", device="cpu",
                                   down_dims=(32, 64, 128), **policy_overrides)  # fmt: skip
    policy = make_policy(config, ds_meta=dataset.meta)
    preprocessor, postprocessor = make_pre_post_processors(config, dataset_stats=dataset.meta.stats)
    return dataset, policy, preprocessor, postprocessor


def _sample(dataset) -> dict:
    item = dataset[5]
    return {key: value.unsqueeze(0) for key, value in item.items() if isinstance(value, torch.Tensor)}


def test_diffusion_policy_normalization_leaves_rotations_and_gripper_command_unscaled(tiny_dataset, tmp_path):
    from lerobot.policies.factory import make_pre_post_processors

    dataset, policy, preprocessor, postprocessor = _lerobot_train_processors(tiny_dataset)
    assert policy.config.identity_normalized_dims == {"observation.state": [3, 4, 5, 6], "action": list(range(3, 10))}
    raw = _sample(dataset)
    seen = preprocessor(dict(raw))
    state, action = raw["observation.state"], raw["action"]
    # The quaternion and the action's rotation_6d + gripper command reach the policy as they are...
    torch.testing.assert_close(seen["observation.state"][..., QUAT], state[..., QUAT])
    torch.testing.assert_close(seen["action"][..., ROT6D_GRIPPER], action[..., ROT6D_GRIPPER])
    # ...positions are min-max scaled to [-1, 1] with the dataset's own range.
    stats = dataset.meta.stats["observation.state"]
    low, high = (torch.as_tensor(stats[k], dtype=torch.float32)[POS] for k in ("min", "max"))
    torch.testing.assert_close(seen["observation.state"][..., POS], (state[..., POS] - low) / (high - low) * 2 - 1)
    # The postprocessor maps predicted actions back the same way.
    torch.testing.assert_close(postprocessor(seen["action"]), action, rtol=1e-5, atol=1e-5)

    # Saved with the policy, the processors normalize the same way when loaded back (lerobot-eval's path).
    for saved in (preprocessor, postprocessor, policy.config):
        saved.save_pretrained(tmp_path / "policy")
    loaded, _ = make_pre_post_processors(policy.config, pretrained_path=str(tmp_path / "policy"))
    torch.testing.assert_close(loaded(dict(raw))["observation.state"], seen["observation.state"])


@pytest.mark.slow
def test_training_on_from_a_saved_policy_keeps_its_normalization(tiny_dataset, tmp_path):
    """`lerobot-train --policy.path=SAVED` (warm start, not resume) rebuilds the normalizer from the dataset's
    raw stats; rotations and the gripper command must still reach the policy unscaled."""
    import subprocess

    from lerobot.policies.factory import make_pre_post_processors

    from conftest import lerobot_script, subprocess_env

    dataset, policy, preprocessor, postprocessor = _lerobot_train_processors(tiny_dataset)
    for saved in (preprocessor, postprocessor, policy.config):
        saved.save_pretrained(tmp_path / "saved")
    policy.save_pretrained(tmp_path / "saved")
    output = tmp_path / "trained_on"
    result = subprocess.run(
        [lerobot_script("lerobot-train"), f"--policy.path={tmp_path / 'saved'}", "--policy.push_to_hub=false",
         "--dataset.repo_id=test/tiny_robomimic", f"--dataset.root={tiny_dataset}", "--steps=1",
         "--batch_size=2", "--num_workers=0", "--save_freq=1", "--wandb.enable=false", f"--output_dir={output}"],
        capture_output=True, text=True, env=subprocess_env(), timeout=300,
    )  # fmt: skip
    assert result.returncode == 0, result.stderr[-4000:]
    trained = output / "checkpoints" / "000001" / "pretrained_model"
    loaded_pre, loaded_post = make_pre_post_processors(policy.config, pretrained_path=str(trained))
    raw = _sample(dataset)
    seen = loaded_pre(dict(raw))
    torch.testing.assert_close(seen["observation.state"][..., QUAT], raw["observation.state"][..., QUAT])
    torch.testing.assert_close(seen["action"][..., ROT6D_GRIPPER], raw["action"][..., ROT6D_GRIPPER])
    fresh = preprocessor(dict(raw))  # (its cameras have the dataset's stats, lerobot-train's ImageNet's)
    for key in ("observation.state", "action"):
        torch.testing.assert_close(seen[key], fresh[key])
    torch.testing.assert_close(loaded_post(seen["action"]), raw["action"], rtol=1e-5, atol=1e-5)


def test_min_max_normalization_stays_available(tiny_dataset):
    dataset, _, preprocessor, _ = _lerobot_train_processors(tiny_dataset, normalization="min_max")
    raw = _sample(dataset)
    state = raw["observation.state"]
    stats = dataset.meta.stats["observation.state"]
    low, high = (torch.as_tensor(stats[k], dtype=torch.float32) for k in ("min", "max"))
    seen = preprocessor(dict(raw))["observation.state"]
    torch.testing.assert_close(seen, (state - low) / (high - low) * 2 - 1, rtol=1e-5, atol=1e-5)
    assert not torch.allclose(seen[..., QUAT], state[..., QUAT])


def _pixel_influence(crop_fit: str, **config) -> torch.Tensor:
    """|d features / d image| summed over channels, for one 84 px image through a tiny DINOv3 camera encoder
    in eval mode (centre 76 px crop), as a (84, 84) map."""
    from lerobot_dinov3.policy.modeling_diffusion_dinov3 import DiffusionDinov3Policy

    torch.manual_seed(0)
    policy = DiffusionDinov3Policy(make_config(vision_encoder="dinov3_vits16", encoder_regime="scratch",
                                               dinov3_crop_fit=crop_fit, dinov3_pooling="spatial_softmax",
                                               **config))  # fmt: skip
    encoder = policy.diffusion.camera_encoders()[0].eval()
    image = torch.rand(1, 3, 84, 84, requires_grad=True)
    encoder(image).square().sum().backward()
    return image.grad.abs().sum(dim=(0, 1))


@pytest.mark.parametrize("crop_fit, config", [
    ("resize", {}),  # to 80 px: 5x5 patches
    ("pad", {}),
    ("resize", {"encoder_input_size": 64}),  # down to 4x4 patches (examples/reproduce.sh's DINOv3 input)
])  # fmt: skip
def test_every_pixel_of_the_crop_influences_the_vit(crop_fit, config):
    influence = _pixel_influence(crop_fit, **config)
    inside = influence[4:80, 4:80]  # the centre crop
    assert (inside > 0).all(), f"{(inside == 0).sum()} crop pixels never reach the ViT"
    assert (influence[:4] == 0).all() and (influence[80:] == 0).all()  # outside the crop: nothing


def test_truncate_is_the_paper_literal_input_that_drops_the_crop_edge():
    influence = _pixel_influence("truncate")
    assert (influence[4:68, 4:68] > 0).all()
    assert (influence[68:80, 4:80] == 0).all() and (influence[4:80, 68:80] == 0).all()  # 12 rows/cols unseen


def test_a_policy_saved_before_the_crop_fit_loads_with_truncated_crops(tmp_path):
    from lerobot_dinov3.policy.modeling_diffusion_dinov3 import DiffusionDinov3Policy

    policy = DiffusionDinov3Policy(make_config(vision_encoder="dinov3_vits16", encoder_regime="scratch"))
    policy.save_pretrained(tmp_path)
    assert DiffusionDinov3Policy.from_pretrained(tmp_path).config.dinov3_crop_fit == "resize"
    saved = json.loads((tmp_path / "config.json").read_text())
    del saved["dinov3_crop_fit"]  # what a policy written before the option looks like
    (tmp_path / "config.json").write_text(json.dumps(saved))
    loaded = DiffusionDinov3Policy.from_pretrained(tmp_path)
    assert loaded.config.dinov3_crop_fit == "truncate"
    assert loaded.diffusion.camera_encoders()[0].features.grid == (4, 4)

    # One that resized its crops then (encoder_input_size) resized them as now, and saves and loads again.
    saved["encoder_input_size"] = 64
    (tmp_path / "config.json").write_text(json.dumps(saved))
    loaded = DiffusionDinov3Policy.from_pretrained(tmp_path)
    assert loaded.config.dinov3_crop_fit == "resize" and loaded.diffusion.camera_encoders()[0].features.grid == (4, 4)
    loaded.save_pretrained(tmp_path / "again")
    assert DiffusionDinov3Policy.from_pretrained(tmp_path / "again").config.encoder_input_size == 64
