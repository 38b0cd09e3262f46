"""delta -> abs conversion on real robosuite: the abs actions reproduce the delta rollout's eef path.

A scripted delta rollout is recorded in robosuite like robomimic records demos (states[t] before
action t), written as a robomimic hdf5, converted with `--action-space abs`, and the dataset's 10-d actions
are executed open loop in an absolute-OSC env (input_ref_frame="world") from states[0].

Measured (Lift and PickPlaceCan, 40 steps): the eef path matches to < 1e-8 m once the replay env's
controller is aligned to the episode start (align_controllers); without that alignment the OSC
nullspace target of another episode's reset gives 0.2-2 mm (up to 14 mm with larger motions).
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from dataset_sources import LIFT_ENV_ARGS, varied_images, write_robomimic
from lerobot_dinov3 import features as layout
from lerobot_dinov3.cli import main
from lerobot_dinov3.datasets import abs_actions as A
from lerobot_dinov3.sim.actions import abs10_to_robosuite
from lerobot_dinov3.sim.robosuite_env import make_replay_env
from lerobot_dinov3.sim.rotations import rotation_6d_to_matrix
from lerobot_dinov3.sim.state import eef_pose, set_flat_state

STEPS = 30
PATH_TOL_M = 1e-5
ROT_TOL_RAD = 1e-5


def scripted_delta_rollout(env, seed: int, steps: int):
    """Move toward a random target, rotate a little, close the gripper halfway: robomimic-style record."""
    np.random.seed(seed)
    env.reset()
    rng = np.random.default_rng(seed)
    target = eef_pose(env, recompute=True)[0] + rng.uniform([-0.1, -0.1, -0.1], [0.1, 0.1, 0.05])
    states, actions, pos, ori = [], [], [], []
    for t in range(steps):
        states.append(env.sim.get_state().flatten())
        eef = eef_pose(env, recompute=True)[0]
        action = np.concatenate([np.clip(10 * (target - eef), -1, 1), rng.uniform(-0.3, 0.3, 3),
                                 [-1.0 if t < steps // 2 else 1.0]])  # fmt: skip
        env.step(action)
        actions.append(action)
        p, r = eef_pose(env, recompute=True)
        pos.append(p)
        ori.append(r)
    return np.array(states), np.array(actions), np.array(pos), np.array(ori)


@pytest.fixture(scope="module")
def rollout():
    env = make_replay_env(LIFT_ENV_ARGS, absolute=False)
    try:
        return [scripted_delta_rollout(env, seed, STEPS) for seed in (0, 1)]
    finally:
        env.close()


@pytest.fixture(scope="module")
def converted(rollout, tmp_path_factory):
    tmp = tmp_path_factory.mktemp("abs")
    demos = {}
    for i, (states, actions, pos, _) in enumerate(rollout):
        demos[f"demo_{i}"] = {
            "obs/agentview_image": varied_images(STEPS, 84, 2 * i),
            "obs/robot0_eye_in_hand_image": varied_images(STEPS, 84, 2 * i + 1),
            "obs/robot0_eef_pos": pos,
            "obs/robot0_eef_quat": np.tile([1.0, 0, 0, 0], (STEPS, 1)),
            "obs/robot0_gripper_qpos": np.zeros((STEPS, 2)),
            "actions": actions,
            "states": states,
        }
    src = write_robomimic(tmp / "lift.hdf5", demos)
    root = tmp / "lift_abs"
    assert main(["convert", "robomimic", str(src), "--root", str(root), "--repo-id", "test/lift_abs",
                 "--action-space", "abs", "--images", "--no-progress"]) == 0  # fmt: skip
    return root


def dataset_actions(root, episode):
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    ds = LeRobotDataset("test/lift_abs", root=root, episodes=[episode], video_backend="pyav")
    return np.stack([ds[i][layout.ACTION_KEY].numpy() for i in range(len(ds))])


def test_abs_dataset_layout(converted):
    info = json.loads((converted / "meta/info.json").read_text())
    assert tuple(info["features"][layout.ACTION_KEY]["shape"]) == (layout.ROBOMIMIC_ACTION_DIMS["abs"],)
    assert json.loads((converted / "meta/conversion.json").read_text())["action_space"] == "abs"


@pytest.mark.parametrize("episode", [0, 1])
def test_abs_actions_reproduce_delta_path(rollout, converted, episode):
    states, delta, pos, ori = rollout[episode]
    actions = dataset_actions(converted, episode)  # float32, as training sees them
    assert actions.shape == (STEPS, 10)
    np.testing.assert_array_equal(actions[:, 9], delta[:, 6].astype(np.float32))  # gripper kept
    rot = rotation_6d_to_matrix(actions[:, 3:9])
    assert np.allclose(rot @ np.swapaxes(rot, 1, 2), np.eye(3), atol=1e-5)

    env = make_replay_env(LIFT_ENV_ARGS, absolute=True)
    try:
        set_flat_state(env, states[0])
        A.align_controllers(env)
        path, path_ori = [], []
        for action in actions:
            env.step(abs10_to_robosuite(action))
            p, r = eef_pose(env, recompute=True)
            path.append(p)
            path_ori.append(r)
    finally:
        env.close()
    pos_err = np.linalg.norm(np.array(path) - pos, axis=1)
    rot_err = [np.linalg.norm(A.Rotation.from_matrix(a @ b.T).as_rotvec()) for a, b in zip(path_ori, ori, strict=True)]
    assert pos_err.max() < PATH_TOL_M, f"eef path off by up to {pos_err.max():.2e} m"
    assert max(rot_err) < ROT_TOL_RAD, f"eef orientation off by up to {max(rot_err):.2e} rad"
    # The arm really moved, so a match is not trivial.
    assert np.linalg.norm(pos[-1] - pos[0]) > 0.02


def test_one_step_replay_error_is_tiny(rollout):
    states, delta, _, _ = rollout[0]
    converter = A.AbsoluteActionConverter(LIFT_ENV_ARGS)
    env = make_replay_env(LIFT_ENV_ARGS, absolute=True)
    try:
        abs10 = converter.convert(states, delta).astype(np.float32)
        err = A.one_step_replay_error(env, states, abs10)
    finally:
        converter.close()
        env.close()
    assert err.steps == STEPS - 1
    assert err.pos_max_m < PATH_TOL_M and err.rot_max_rad < ROT_TOL_RAD


def test_goal_is_world_frame():
    """robosuite 1.5.1 keeps the delta controller's goal in the base frame; the converter reports world."""
    converter = A.AbsoluteActionConverter(LIFT_ENV_ARGS)
    try:
        env = converter.env
        state = env.sim.get_state().flatten()
        eef_world = eef_pose(env, recompute=True)[0]
        out = converter.convert(state[None], np.array([[0, 0, 0, 0, 0, 0, -1.0]]))
        arm = env.robots[0].part_controllers["right"]
        assert arm.input_ref_frame == "base"
        np.testing.assert_allclose(out[0, :3], eef_world, atol=1e-9)  # zero delta: goal = current eef, world
        assert np.linalg.norm(arm.goal_pos - eef_world) > 0.5  # the raw goal is base-frame (base at x=-0.56)
    finally:
        converter.close()
