"""Env configs without simulators: registration, validation, declared features, pickling, rotation_6d, and the
init-states file format. (That importing them pulls in no simulator is in test_policy_plugin.py.)"""

from __future__ import annotations

import pickle

import numpy as np
import pytest
from lerobot.configs import FeatureType
from lerobot.envs.configs import EnvConfig
from lerobot.envs.utils import env_to_policy_features
from scipy.spatial.transform import Rotation

from lerobot_dinov3 import features as layout
from lerobot_dinov3.envs.configs import PushtDPEnvConfig, RobomimicEnvConfig
from lerobot_dinov3.envs.init_states import load_init_states, pick_init_state, save_init_states
from lerobot_dinov3.sim.rotations import (
    axis_angle_to_rotation_6d,
    matrix_to_rotation_6d,
    rotation_6d_to_axis_angle,
    rotation_6d_to_matrix,
)


def test_env_types_registered():
    choices = EnvConfig.get_known_choices()
    assert choices["robomimic"] is RobomimicEnvConfig
    assert choices["pusht_dp"] is PushtDPEnvConfig


@pytest.mark.parametrize("action_space", ["delta", "abs"])
def test_robomimic_policy_features_match_dataset_layout(action_space):
    """What a policy trained on a converted dataset expects is exactly what the env declares."""
    cfg = RobomimicEnvConfig(task="can", action_space=action_space)
    policy_features = env_to_policy_features(cfg)
    dataset = layout.robomimic_features(action_space)
    assert set(policy_features) == set(dataset)
    for key, spec in dataset.items():
        shape = tuple(spec["shape"])
        if spec["dtype"] == "video":
            assert policy_features[key].type is FeatureType.VISUAL
            shape = (shape[2], shape[0], shape[1])  # the policy sees CHW
        assert policy_features[key].shape == shape, key
    assert policy_features["action"].shape == (layout.ROBOMIMIC_ACTION_DIMS[action_space],)
    assert cfg.fps == layout.ROBOMIMIC_FPS and cfg.episode_length == layout.ROBOMIMIC_MAX_STEPS


def test_pusht_policy_features_match_dataset_layout():
    cfg = PushtDPEnvConfig()
    policy_features = env_to_policy_features(cfg)
    assert set(policy_features) == set(layout.pusht_features())
    assert policy_features[layout.PUSHT_IMAGE_KEY].shape == (3, layout.PUSHT_IMAGE_SIZE, layout.PUSHT_IMAGE_SIZE)
    assert policy_features["observation.state"].shape == (layout.PUSHT_STATE_DIM,)
    assert policy_features["action"].shape == (layout.PUSHT_ACTION_DIM,)
    assert cfg.fps == layout.PUSHT_FPS and cfg.episode_length == layout.PUSHT_MAX_STEPS


@pytest.mark.parametrize(
    ("cls", "kwargs", "message"),
    [
        (RobomimicEnvConfig, {"task": "stack"}, "valid tasks: lift, can, square"),
        (RobomimicEnvConfig, {"task": "lift,bogus"}, "unknown robomimic task ['bogus']"),
        (RobomimicEnvConfig, {"action_space": "joint"}, "choose one of delta, abs"),
        (RobomimicEnvConfig, {"fps": 10}, "20 Hz only"),
        (RobomimicEnvConfig, {"episode_length": 0}, "--env.episode_length must be a positive integer"),
        (RobomimicEnvConfig, {"render": "pretty"}, "choose one of fast, default"),
        (RobomimicEnvConfig, {"task": "lift,can", "init_states_path": "."}, "needs a single --env.task"),
        (PushtDPEnvConfig, {"task": "PushT-v1"}, "valid tasks: PushT-v0"),
        (PushtDPEnvConfig, {"fps": 20}, "10 Hz only"),
    ],
)
def test_config_validation_messages(cls, kwargs, message):
    with pytest.raises(ValueError) as err:
        cls(**kwargs)
    assert message in str(err.value)


def test_missing_init_states_file_is_reported(tmp_path):
    with pytest.raises(FileNotFoundError, match="meta/init_states.npz"):
        RobomimicEnvConfig(init_states_path=str(tmp_path))


def test_multi_task_suites_and_picklable_factories():
    """One suite per task; the sub-env factories survive pickling (forkserver workers unpickle them)."""
    cfg = RobomimicEnvConfig(task="lift,can,square", episode_length=7)
    envs = cfg.create_envs(n_envs=2, use_async_envs=False)  # builds no simulator: sims are lazy
    try:
        assert list(envs) == ["robomimic_lift", "robomimic_can", "robomimic_square"]
        vec = envs["robomimic_can"][0]
        assert vec.num_envs == 2
        assert vec.get_attr("task") == ("can", "can")
        assert vec.call("_max_episode_steps") == (7, 7)
        assert vec.metadata["render_fps"] == layout.ROBOMIMIC_FPS
        assert all(env.unwrapped._env is None for env in vec.envs)
        for fn in vec.env_fns:
            pickle.loads(pickle.dumps(fn))
    finally:
        for suite in envs.values():
            suite[0].close()


def test_rotation_6d_round_trip_against_scipy():
    rng = np.random.default_rng(0)
    rotations = Rotation.random(1000, random_state=rng)
    rotvecs = rotations.as_rotvec()
    rot6d = axis_angle_to_rotation_6d(rotvecs)
    # The 6-d vector is the first two rows of scipy's matrix.
    np.testing.assert_allclose(rot6d, rotations.as_matrix()[:, :2, :].reshape(-1, 6), atol=1e-12)
    np.testing.assert_allclose(rotation_6d_to_matrix(rot6d), rotations.as_matrix(), atol=1e-6)
    back = Rotation.from_rotvec(rotation_6d_to_axis_angle(rot6d))
    np.testing.assert_allclose((back * rotations.inv()).magnitude(), 0.0, atol=1e-6)
    # A perturbed (non-orthonormal) 6-d vector still decodes to a proper rotation.
    noisy = rotation_6d_to_matrix(rot6d + 0.01 * rng.normal(size=rot6d.shape))
    np.testing.assert_allclose(np.linalg.det(noisy), 1.0, atol=1e-6)
    np.testing.assert_allclose(matrix_to_rotation_6d(noisy)[:, :3], noisy[:, 0, :])


def test_init_states_format(tmp_path):
    states = {3: np.arange(5.0), 0: np.ones(5), 1: np.zeros(5)}
    path = save_init_states(tmp_path, states)
    assert path == tmp_path / "meta" / "init_states.npz"
    indices, loaded = load_init_states(tmp_path)
    assert indices == [0, 1, 3]
    np.testing.assert_array_equal(loaded[2], np.arange(5.0))
    assert pick_init_state(loaded, 0)[0] == 0
    assert pick_init_state(loaded, 1000)[0] == 1000 % 3
    np.savez(tmp_path / "bad.npz", demo_0=np.zeros(3))
    with pytest.raises(ValueError, match="episode_<index>"):
        load_init_states(tmp_path / "bad.npz")
