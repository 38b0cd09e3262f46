"""robomimic envs over robosuite: gym compliance, declared features, abs/delta control, resets, failures.

Simulators are expensive to build (~2-5 s each on 2 cores), so each (task, action_mode) env is built
once per module and shared.
"""

from __future__ import annotations

import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from lerobot.envs.utils import preprocess_observation

from lerobot_dinov3 import features as layout
from lerobot_dinov3.envs.configs import RobomimicEnvConfig
from lerobot_dinov3.envs.init_states import save_init_states
from lerobot_dinov3.envs.robomimic_env import RobomimicEnv
from lerobot_dinov3.sim.render import RenderOnOwnContext, ensure_render_setting

_ENVS: dict[tuple[str, str], RobomimicEnv] = {}


@pytest.fixture(scope="module")
def get_env():
    def get(task: str, action_mode: str = "delta") -> RobomimicEnv:
        key = (task, action_mode)
        if key not in _ENVS:
            _ENVS[key] = RobomimicEnv(task=task, action_mode=action_mode)
        return _ENVS[key]

    yield get
    for env in _ENVS.values():
        env.close()
    _ENVS.clear()


@pytest.mark.parametrize("task", ["lift", "can", "square"])
def test_check_env_and_declared_features(get_env, task):
    env = get_env(task)
    check_env(env, skip_render_check=False)

    cfg = RobomimicEnvConfig(task=task)
    obs, info = env.reset(seed=0)
    assert info["is_success"] is False
    for cam in layout.ROBOMIMIC_CAMERAS:
        feature = cfg.features[f"pixels/{cam}"]
        assert obs["pixels"][cam].shape == feature.shape and obs["pixels"][cam].dtype == np.uint8
    assert obs["agent_pos"].shape == cfg.features["agent_pos"].shape and obs["agent_pos"].dtype == np.float32
    assert env.action_space.shape == cfg.features["action"].shape
    # LeRobot's own observation mapping yields exactly the dataset keys.
    batch = {"pixels": {c: im[None] for c, im in obs["pixels"].items()}, "agent_pos": obs["agent_pos"][None]}
    assert set(preprocess_observation(batch)) == set(layout.robomimic_features()) - {layout.ACTION_KEY}
    # State = eef_pos + eef_quat (hand body) + gripper_qpos, from robosuite's own observables.
    raw = env.sim_env._get_observations(force_update=True)
    np.testing.assert_allclose(
        obs["agent_pos"], np.concatenate([raw[k] for k in layout.ROBOMIMIC_STATE_KEYS]), rtol=1e-6, atol=1e-6
    )
    frame = env.render()
    assert frame.dtype == np.uint8 and frame.shape == (84, 168, 3)
    assert env.task == task and env.task_description == layout.ROBOMIMIC_TASK_DESCRIPTIONS[task]
    assert env._max_episode_steps == layout.ROBOMIMIC_MAX_STEPS and env.metadata["render_fps"] == layout.ROBOMIMIC_FPS


def test_images_are_robomimic_orientation(get_env):
    """agentview: robot at the top, table at the bottom, so the image is not upside-down (opengl)."""
    env = get_env("lift")
    obs, _ = env.reset(seed=0)
    img = obs["pixels"]["agentview"].astype(np.float32)
    assert np.abs(img[:42] - img[42:]).mean() > 5  # not trivially symmetric
    flipped = env.sim_env.sim.render(camera_name="agentview", width=84, height=84)  # raw = opengl convention
    np.testing.assert_array_equal(flipped[::-1], obs["pixels"]["agentview"])


def test_abs_hold_still_and_reach_target(get_env):
    env = get_env("lift", "abs")
    obs, _ = env.reset(seed=3)
    hold = env.current_abs_action()
    start = obs["agent_pos"][:3].astype(np.float64)
    for _ in range(20):
        obs, *_ = env.step(hold)
    # An absolute action equal to the current eef pose holds the arm still: sub-millimetre drift in 1 s.
    assert np.linalg.norm(obs["agent_pos"][:3] - start) < 1e-3

    # A short absolute trajectory: 6 cm diagonal move over 15 steps (0.75 s), then 15 steps to settle.
    target = hold.copy()
    target[:3] += np.array([0.04, -0.03, 0.03], dtype=np.float32)
    for i in range(30):
        waypoint = hold.copy()
        waypoint[:3] = hold[:3] + min(1.0, (i + 1) / 15) * (target[:3] - hold[:3])
        obs, *_ = env.step(waypoint)
    reached = env.current_abs_action()
    assert np.linalg.norm(reached[:3] - target[:3]) < 3e-3  # within 3 mm
    assert np.abs(reached[3:9] - target[3:9]).max() < 0.02  # orientation held (rotation_6d entries)


def test_delta_zero_action_barely_moves(get_env):
    env = get_env("lift")
    obs, _ = env.reset(seed=3)
    start = obs["agent_pos"][:3].copy()
    for _ in range(10):
        obs, *_ = env.step(np.array([0, 0, 0, 0, 0, 0, -1], dtype=np.float32))
    assert np.linalg.norm(obs["agent_pos"][:3] - start) < 5e-3


@pytest.mark.parametrize("task", ["lift", "square"])
def test_reset_from_stored_state_is_identical(get_env, task):
    env = get_env(task)
    env.reset(seed=11)
    for _ in range(3):
        env.step(env.action_space.sample() * 0.3)
    state = env.get_state()
    obs_a, _ = env.reset(options={"state": state})
    env.step(np.zeros(7, dtype=np.float32))
    obs_b, _ = env.reset(options={"state": state})
    np.testing.assert_allclose(env.get_state(), state, atol=1e-12)
    for cam in layout.ROBOMIMIC_CAMERAS:
        np.testing.assert_array_equal(obs_a["pixels"][cam], obs_b["pixels"][cam])
    np.testing.assert_array_equal(obs_a["agent_pos"], obs_b["agent_pos"])


def test_seeds_are_reproducible(get_env):
    env = get_env("can")
    obs_a, _ = env.reset(seed=100000)
    state_a = env.get_state()
    env.reset(seed=100001)
    state_other = env.get_state()
    obs_b, _ = env.reset(seed=100000)
    np.testing.assert_array_equal(state_a, env.get_state())
    np.testing.assert_array_equal(obs_a["pixels"]["agentview"], obs_b["pixels"]["agentview"])
    assert not np.allclose(state_a, state_other)  # object placement differs between seeds


def test_init_states_file_picks_state_by_seed(tmp_path, get_env):
    env = get_env("lift")
    states = {}
    for episode in range(3):
        env.reset(seed=500 + episode)
        states[episode] = env.get_state()
    save_init_states(tmp_path, states)
    cfg = RobomimicEnvConfig(task="lift", init_states_path=str(tmp_path))
    stored = RobomimicEnv(task="lift", init_states_path=cfg.init_states_path)
    stored._env = env.sim_env  # share the already-built simulator
    try:
        _, info = stored.reset(seed=4)  # 4 % 3 == 1
        assert info["init_state_position"] == 1
        np.testing.assert_allclose(stored.get_state(), states[1], atol=1e-12)
        stored.reset(options={"episode_index": 2})
        np.testing.assert_allclose(stored.get_state(), states[2], atol=1e-12)
    finally:
        stored._env = None  # owned (and closed) by the module fixture


def test_success_terminates_and_length_truncates(get_env, monkeypatch):
    env = get_env("lift")
    env.reset(seed=0)
    env._max_episode_steps = 3
    try:
        for step in range(1, 4):
            _, _, terminated, truncated, info = env.step(np.zeros(7, dtype=np.float32))
            assert not terminated and truncated == (step == 3) and info["is_success"] is False
        env.reset(seed=0)
        monkeypatch.setattr(env.sim_env, "_check_success", lambda: True)
        _, reward, terminated, truncated, info = env.step(np.zeros(7, dtype=np.float32))
        assert terminated and not truncated and info["is_success"] is True and reward == 1.0
    finally:
        env._max_episode_steps = layout.ROBOMIMIC_MAX_STEPS


def test_simulator_failure_ends_episode_as_failure(get_env, monkeypatch, tmp_path, caplog):
    monkeypatch.chdir(tmp_path)  # MuJoCo writes MUJOCO_LOG.TXT into the working directory
    env = get_env("lift")
    obs, _ = env.reset(seed=0)
    env.sim_env.sim.data.qvel[0] = np.nan  # an unstable integration, as MuJoCo sees one
    with caplog.at_level("WARNING", logger="lerobot_dinov3.envs.robomimic_env"):
        _, reward, terminated, truncated, info = env.step(np.zeros(7, dtype=np.float32))
    assert terminated and not truncated and reward == 0.0
    assert info["is_success"] is False and "BADQVEL" in info["sim_failure"]
    assert "simulator failure" in caplog.text
    # Stepping on repeats the terminal transition; a reset brings back a healthy episode.
    assert env.step(np.zeros(7, dtype=np.float32))[2] is True
    env.reset(seed=0)
    _, _, terminated, _, info = env.step(np.zeros(7, dtype=np.float32))
    assert not terminated and "sim_failure" not in info

    # A controller/physics exception is also an episode failure, not a crash.
    def boom(action):
        raise RuntimeError("controller blew up")

    monkeypatch.setattr(env.sim_env, "step", boom)
    _, _, terminated, _, info = env.step(np.zeros(7, dtype=np.float32))
    assert terminated and info["sim_failure"] == "RuntimeError: controller blew up"
    monkeypatch.undo()
    env.reset(seed=0)
    assert env.step(np.full(7, np.nan, dtype=np.float32))[4]["sim_failure"] == "non-finite action"


def test_render_setting_survives_xml_reset(get_env):
    """The fast setting is re-applied when robosuite rebuilds the sim (and its GL context) from XML."""
    env = get_env("lift")
    env.reset(seed=0)
    sim = env.sim_env.sim
    assert sim.model._model.vis.quality.offsamples == 0
    assert not ensure_render_setting(sim, "fast")  # already applied: a no-op
    env.sim_env.reset_from_xml_string(sim.model.get_xml())
    assert ensure_render_setting(env.sim_env.sim, "fast")  # new context: re-applied
    obs, _ = env.reset(seed=0)
    assert env.sim_env.sim.model._model.vis.quality.offsamples == 0
    assert obs["pixels"]["agentview"].dtype == np.uint8


def test_each_env_renders_with_its_own_gl_context(get_env):
    """robosuite draws with whatever GL context is current; several envs in one process (a sync vector env)
    must still each render their own scene."""
    lift = get_env("lift")
    before = lift.reset(seed=5)[0]["pixels"]
    get_env("square").reset(seed=0)  # its context is now the current one
    after = lift.reset(seed=5)[0]["pixels"]
    for cam in layout.ROBOMIMIC_CAMERAS:
        np.testing.assert_array_equal(before[cam], after[cam])


@pytest.mark.parametrize("task", ["lift", "can", "square"])
def test_frustum_culling_is_exact(get_env, task):
    """Culling geoms outside each camera's frustum never changes a pixel, over varied arm poses; and it
    does cull (the wrist camera cannot see most of the arm)."""
    env = get_env(task)
    env.reset(seed=3)
    ctx = env.sim_env.sim._render_context_offscreen
    assert isinstance(ctx.render, RenderOnOwnContext)
    rng = np.random.default_rng(0)
    culled = {}
    for _ in range(8):
        for _ in range(3):
            env.step(rng.uniform(-1, 1, 7).astype(np.float32))
        for cam in layout.ROBOMIMIC_CAMERAS:
            camera_id = env.sim_env.sim.model.camera_name2id(cam)
            ctx.render(84, 84, camera_id=camera_id)
            fast = ctx.read_pixels(84, 84)
            ctx.render.draw_scene(84, 84, camera_id=camera_id)
            np.testing.assert_array_equal(fast, ctx.read_pixels(84, 84), err_msg=f"{task} {cam}")
            culled[cam] = len(ctx.render.culled_geoms(camera_id, 84, 84))
    assert culled["robot0_eye_in_hand"] >= 10
