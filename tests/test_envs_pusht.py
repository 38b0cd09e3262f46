"""pusht_dp: gym compliance, declared features, DP seeds and score, stored-state resets, failures."""

from __future__ import annotations

import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from lerobot_dinov3 import features as layout
from lerobot_dinov3.envs.configs import PushtDPEnvConfig
from lerobot_dinov3.envs.init_states import save_init_states
from lerobot_dinov3.envs.pusht_env import PushtDPEnv, dp_initial_state

GOAL = np.array([256.0, 256.0, np.pi / 4])  # gym-pusht's fixed goal pose of the T


def state_on_goal(env) -> list[float]:
    """A reset state that puts the block exactly on the goal (agent out of the way). With the legacy
    set order the angle is applied after the position, shifting the body by an angle-only offset."""
    env.reset(options={"state": [100.0, 100.0, *GOAL]})
    offset = env.get_state()[2:4] - GOAL[:2]
    return [100.0, 100.0, *(GOAL[:2] - offset), GOAL[2]]


@pytest.fixture
def env():
    env = PushtDPEnv()
    yield env
    env.close()


def test_check_env_and_declared_features(env):
    check_env(env, skip_render_check=False)
    cfg = PushtDPEnvConfig()
    obs, info = env.reset(seed=0)
    assert obs["pixels"].shape == cfg.features["pixels"].shape == (96, 96, 3) and obs["pixels"].dtype == np.uint8
    assert obs["agent_pos"].shape == cfg.features["agent_pos"].shape and obs["agent_pos"].dtype == np.float32
    assert env.action_space.shape == cfg.features["action"].shape
    frame = env.render()
    assert frame.dtype == np.uint8 and frame.shape == (384, 384, 3)
    assert env._max_episode_steps == layout.PUSHT_MAX_STEPS and env.metadata["render_fps"] == layout.PUSHT_FPS
    assert env.task == "PushT-v0" and env.task_description == layout.PUSHT_TASK_DESCRIPTION


def test_seeds_follow_diffusion_policy(env):
    env.reset(seed=100000)
    state = env.get_state()
    expected = dp_initial_state(100000)
    np.testing.assert_allclose(state[:2], expected[:2])
    np.testing.assert_allclose(state[4], expected[4])
    obs_a, _ = env.reset(seed=100000)
    obs_b, _ = env.reset(seed=100000)
    np.testing.assert_array_equal(obs_a["pixels"], obs_b["pixels"])
    env.reset(seed=100001)
    assert not np.allclose(env.get_state(), state)


def test_train_rows_start_from_seeds_0_to_5_as_diffusion_policy():
    """DP's PushTImageRunner seeds its train envs with env.seed(0..5) (n_train 6, train_start_seed 0), never with
    dataset states; `lerobot-eval --seed=0 --eval.n_episodes=6` resets the vector env with the same seeds."""
    envs = PushtDPEnvConfig().create_envs(n_envs=6)["pusht_dp"][0]
    try:
        obs, _ = envs.reset(seed=list(range(6)))
        starts = [dp_initial_state(seed) for seed in range(6)]
        np.testing.assert_allclose(obs["agent_pos"], np.stack([s[:2] for s in starts]))
        np.testing.assert_allclose(np.stack(envs.get_attr("initial_state")), np.stack(starts))
    finally:
        envs.close()


def test_reset_from_stored_state_twice_is_identical(env):
    state = [300.0, 120.0, 200.0, 320.0, 1.0]
    obs_a, _ = env.reset(options={"state": state})
    for _ in range(5):
        env.step(np.array([256.0, 256.0], dtype=np.float32))
    obs_b, _ = env.reset(options={"state": state})
    np.testing.assert_array_equal(obs_a["pixels"], obs_b["pixels"])
    np.testing.assert_array_equal(obs_a["agent_pos"], obs_b["agent_pos"])
    np.testing.assert_allclose(obs_a["agent_pos"], state[:2])
    with pytest.raises(ValueError, match="5 values"):
        env.reset(options={"state": [1.0, 2.0]})


def test_init_states_file(tmp_path):
    goal_state = [100.0, 100.0, 256.0, 256.0, 0.5]
    save_init_states(tmp_path, {0: [300, 120, 200, 320, 1.0], 1: goal_state})
    cfg = PushtDPEnvConfig(init_states_path=str(tmp_path / "meta" / "init_states.npz"))
    env = PushtDPEnv(init_states_path=cfg.init_states_path)
    env.reset(options={"state": goal_state})
    expected = env.get_state()
    _, info = env.reset(seed=1001)  # 1001 % 2 == 1
    assert info["init_state_position"] == 1
    np.testing.assert_allclose(env.initial_state, goal_state)
    np.testing.assert_allclose(env.get_state(), expected)


def test_success_score_and_truncation(env):
    _, info = env.reset(options={"state": state_on_goal(env)})
    np.testing.assert_allclose(env.get_state()[2:], GOAL, atol=1e-6)
    assert info["coverage"] > 0.99
    _, reward, terminated, truncated, info = env.step(np.array([100.0, 100.0], dtype=np.float32))
    assert terminated and not truncated and info["is_success"] is True
    assert reward == pytest.approx(1.0) and info["score"] == pytest.approx(1.0)

    # DP score = max over the episode of clip(coverage / 0.95): it never decreases.
    env._max_episode_steps = 5
    env.reset(seed=7)
    scores = []
    for step in range(1, 6):
        _, reward, terminated, truncated, info = env.step(np.array([256.0, 300.0], dtype=np.float32))
        assert reward == pytest.approx(min(1.0, info["coverage"] / 0.95))
        scores.append(info["score"])
        assert truncated == (step == 5) or terminated
    assert scores == sorted(scores)


def test_physics_failure_ends_episode_as_failure(env, monkeypatch, caplog):
    env.reset(seed=0)

    def boom(action):
        raise RuntimeError("pymunk exploded")

    monkeypatch.setattr(env._env, "step", boom)
    with caplog.at_level("WARNING", logger="lerobot_dinov3.envs.pusht_env"):
        _, _, terminated, _, info = env.step(np.array([10.0, 10.0], dtype=np.float32))
    assert terminated and info["is_success"] is False and "pymunk exploded" in info["sim_failure"]
    assert "simulator failure" in caplog.text
