"""The checks LeRobot's own policy tests (tests/policies/test_policies.py, 0.6.1) make of its built-in policies,
applied to `diffusion_dinov3`: registry lookup and the constructor's annotation, construction with the
defaults, save -> load, multi-key features, and inputs left unchanged by `forward` and `select_action`."""

from __future__ import annotations

import inspect
from copy import deepcopy

import pytest
import torch

POLICY = "diffusion_dinov3"

# LeRobot's `dummy_dataset_metadata`: one square camera, 6 motors.
MOTORS = ["shoulder_pan", "shoulder_lift", "elbow_flex", "wrist_flex", "wrist_roll", "gripper"]
DATASET_FEATURES = {
    "observation.images.laptop": {"dtype": "video", "shape": (84, 84, 3), "names": ["height", "width", "channels"]},
    "action": {"dtype": "float32", "shape": (6,), "names": MOTORS},
    "observation.state": {"dtype": "float32", "shape": (6,), "names": MOTORS},
}


def _with_dataset_features(config):
    from lerobot.configs.types import FeatureType
    from lerobot.utils.feature_utils import dataset_to_policy_features

    features = dataset_to_policy_features(DATASET_FEATURES)
    config.output_features = {key: ft for key, ft in features.items() if ft.type is FeatureType.ACTION}
    config.input_features = {key: ft for key, ft in features.items() if key not in config.output_features}
    return config


def _default_config(pretrained_dirs):
    """The policy's default config with the one setting a user without access to the gated default weights
    passes: a local copy of them."""
    from lerobot.policies.factory import make_policy_config

    return _with_dataset_features(make_policy_config(POLICY, pretrained_encoder=str(pretrained_dirs["dinov3_vits16"])))


def test_get_policy_and_config_classes():
    from lerobot.policies.factory import get_policy_class, make_policy_config

    from lerobot_dinov3.policy.modeling_diffusion_dinov3 import DiffusionDinov3Policy

    policy_cls = get_policy_class(POLICY)
    policy_cfg = make_policy_config(POLICY)
    assert policy_cls is DiffusionDinov3Policy and policy_cls.name == POLICY
    assert issubclass(policy_cfg.__class__, inspect.signature(policy_cls.__init__).parameters["config"].annotation)


def test_policy_defaults(pretrained_dirs, monkeypatch):
    from lerobot.policies.factory import get_policy_class, make_policy_config

    from lerobot_dinov3.policy.pretrained_encoders import PretrainedEncoderError

    policy_cls = get_policy_class(POLICY)
    monkeypatch.setenv("HF_HUB_OFFLINE", "1")  # the gated default id without a login: one clear message
    with pytest.raises(PretrainedEncoderError, match="facebook/dinov3-vits16-pretrain-lvd1689m"):
        policy_cls(_with_dataset_features(make_policy_config(POLICY)))
    policy_cls(_default_config(pretrained_dirs))


def test_save_and_load_pretrained(pretrained_dirs, tmp_path):
    from lerobot.policies.factory import get_policy_class

    policy_cls = get_policy_class(POLICY)
    policy_cfg = _default_config(pretrained_dirs)
    policy = policy_cls(policy_cfg)
    policy.to(policy_cfg.device)
    save_dir = tmp_path / f"test_save_and_load_pretrained_{policy_cls.__name__}"
    policy.save_pretrained(save_dir)
    loaded_policy = policy_cls.from_pretrained(save_dir, config=policy_cfg)
    torch.testing.assert_close(list(policy.parameters()), list(loaded_policy.parameters()), rtol=0, atol=0)


@pytest.mark.parametrize("multikey", [True, False])
def test_multikey_construction(multikey: bool):
    from lerobot.configs.types import FeatureType, PolicyFeature

    from lerobot_dinov3.policy.configuration_diffusion_dinov3 import DiffusionDinov3Config

    state, action = PolicyFeature(FeatureType.STATE, (10,)), PolicyFeature(FeatureType.ACTION, (5,))
    inputs, outputs = {"observation.state": state}, {"action": action}
    if multikey:  # the whole state and action beside more granular keys of the same types
        inputs = {"observation.state.subset1": PolicyFeature(FeatureType.STATE, (5,)),
                  "observation.state.subset2": PolicyFeature(FeatureType.STATE, (5,)), "observation.state": state}  # fmt: skip
        outputs = {"action.first_three_motors": PolicyFeature(FeatureType.ACTION, (3,)),
                   "action.last_two_motors": PolicyFeature(FeatureType.ACTION, (2,)), "action": action}  # fmt: skip
    config = DiffusionDinov3Config(input_features=inputs, output_features=outputs)
    assert config.robot_state_feature == state and config.action_feature == action


def test_policy_leaves_its_inputs_unchanged(tiny_dataset, pretrained_dirs):
    """LeRobot's `test_policy` without its simulator: made by `make_policy` from a dataset's metadata, the
    policy neither changes a training batch in `forward` nor an observation in `select_action`."""
    from lerobot.datasets.lerobot_dataset import LeRobotDatasetMetadata
    from lerobot.policies.factory import make_policy, make_policy_config
    from lerobot.policies.pretrained import PreTrainedPolicy

    from policy_helpers import observation, training_batch

    config = make_policy_config(POLICY, pretrained_encoder=str(pretrained_dirs["dinov3_vits16"]), push_to_hub=False,
                                device="cpu", down_dims=(32, 64, 128), num_inference_steps=2)  # fmt: skip
    policy = make_policy(config, ds_meta=LeRobotDatasetMetadata("test/tiny_robomimic", root=tiny_dataset))
    assert isinstance(policy, PreTrainedPolicy)

    batch = training_batch(batch_size=2)
    batch_ = deepcopy(batch)
    policy.forward(batch)
    assert set(batch) == set(batch_), "Batch keys are not the same after a forward pass."
    assert all(torch.equal(batch[k], batch_[k]) for k in batch), "Batch values are not the same after a forward pass."

    policy.reset()
    obs = observation(batch_size=2)
    obs_ = deepcopy(obs)
    with torch.inference_mode():
        action = policy.select_action(obs)
    assert set(obs) == set(obs_) and all(torch.equal(obs[k], obs_[k]) for k in obs)
    assert action.shape == (2, 10) and torch.isfinite(action).all()
