"""`lerobot-dinov3 generate`: files in the upstream layouts, images from the eval render path, determinism.

One session fixture generates 2 demos per task through the real console script (the expensive part);
every test below reads those files back.
"""

from __future__ import annotations

import json
import subprocess
from pathlib import Path

import h5py
import numpy as np
import pytest
import zarr

from conftest import lerobot_script, run_concurrently, subprocess_env
from lerobot_dinov3 import features as layout

ROBOMIMIC_TASKS = ("lift", "can", "square")
STATE_DIMS = layout.ROBOMIMIC_INIT_STATE_SIZES  # pinned here against the real simulators
OBJECT_DIMS = {"lift": 10, "can": 14, "square": 14}
LOWDIM = {
    "robot0_eef_pos": 3, "robot0_eef_quat": 4, "robot0_eef_quat_site": 4, "robot0_gripper_qpos": 2,
    "robot0_gripper_qvel": 2, "robot0_joint_pos": 7, "robot0_joint_pos_cos": 7, "robot0_joint_pos_sin": 7,
    "robot0_joint_vel": 7,
}  # fmt: skip


@pytest.fixture(scope="session")
def generated(tmp_path_factory) -> dict[str, Path]:
    out = tmp_path_factory.mktemp("generated")
    files = {task: out / f"{task}.hdf5" for task in ROBOMIMIC_TASKS} | {"pusht": out / "pusht.zarr"}
    jobs = {task: ["robomimic", "--task", task, "--num-demos", "2", "--out", str(files[task])]
            for task in ROBOMIMIC_TASKS}  # fmt: skip
    jobs["pusht"] = ["pusht", "--num-demos", "2", "--out", str(files["pusht"])]
    script = lerobot_script("lerobot-dinov3")
    commands = {name: [script, "generate", *args, "--no-progress"] for name, args in jobs.items()}
    for name, (returncode, log) in run_concurrently(commands, out, timeout=300).items():
        assert returncode == 0, f"{name}: {log[-3000:]}"
        # Attempts 0 and 1 of seed 0 both succeed: fixed seeds on which each expert must work.
        assert "kept 2 of 2 attempted" in log, f"{name}: {log[-3000:]}"
    return files


@pytest.mark.slow
@pytest.mark.parametrize("task", ROBOMIMIC_TASKS)
def test_robomimic_layout_matches_upstream_readers(generated, task):
    from lerobot_dinov3.datasets.robomimic_source import RobomimicSource

    with h5py.File(generated[task], "r") as f:
        data = f["data"]
        assert sorted(data.keys()) == ["demo_0", "demo_1"]  # contiguous, as DP's loop assumes
        env_args = json.loads(data.attrs["env_args"])
        assert env_args["env_name"] == layout.ROBOMIMIC_TASKS[task] and env_args["env_type"] == 1
        arm = env_args["env_kwargs"]["controller_configs"]["body_parts"]["right"]
        assert arm["type"] == "OSC_POSE" and arm["input_type"] == "delta" and arm["kp"] == 150
        total = 0
        for name in ("demo_0", "demo_1"):
            demo = data[name]
            t = int(demo.attrs["num_samples"])
            total += t
            assert demo.attrs["model_file"].startswith("<mujoco")
            assert demo["actions"].shape == (t, 7) and demo["actions"].dtype == np.float64
            actions = demo["actions"][()]
            assert np.all(np.abs(actions) <= 1.0) and set(np.unique(actions[:, 6])) <= {-1.0, 1.0}
            assert demo["states"].shape == (t, STATE_DIMS[task]) and demo["states"].dtype == np.float64
            assert demo["rewards"].shape == (t,) and demo["rewards"][-1] == 1.0
            assert demo["dones"].shape == (t,) and demo["dones"][-1] == 1
            obs = demo["obs"]
            for cam in ("agentview_image", "robot0_eye_in_hand_image"):
                assert obs[cam].shape == (t, 84, 84, 3) and obs[cam].dtype == np.uint8
            for key, dim in LOWDIM.items():
                assert obs[key].shape == (t, dim) and obs[key].dtype == np.float64, key
            assert obs["object"].shape == (t, OBJECT_DIMS[task])
            # eef quat is xyzw and unit norm (robomimic's convention).
            np.testing.assert_allclose(np.linalg.norm(obs["robot0_eef_quat"][()], axis=1), 1.0, atol=1e-6)
        assert int(data.attrs["total"]) == total
        masks = {k: sorted(v.decode() for v in f["mask"][k][()]) for k in f["mask"]}
        assert set(masks) == {"train", "valid"}
        assert sorted(masks["train"] + masks["valid"]) == ["demo_0", "demo_1"]
        assert len(masks["valid"]) == 1
    # The converters' reader (which checks DP's expectations) accepts it as is.
    with RobomimicSource(generated[task]) as source:
        assert source.info.num_episodes == 2 and source.info.num_frames == total


@pytest.mark.slow
@pytest.mark.parametrize("task", ROBOMIMIC_TASKS)
def test_robomimic_states_reproduce_the_stored_images_in_the_eval_env(generated, task):
    from lerobot_dinov3.envs.robomimic_env import RobomimicEnv
    from lerobot_dinov3.sim.robosuite_env import make_replay_env

    with h5py.File(generated[task], "r") as f:
        demo = f["data/demo_1"]
        states = demo["states"][()]
        images = {cam: demo[f"obs/{cam}_image"][()] for cam in layout.ROBOMIMIC_CAMERAS}
        eef = demo["obs/robot0_eef_pos"][()]
        model_file = demo.attrs["model_file"]
        env_args = json.loads(f["data"].attrs["env_args"])
    env = RobomimicEnv(task=task)
    try:
        # robomimic's reset_to loads the demo's model first. Only Lift needs it: it draws its cube size when
        # the model is built, so a freshly built env may differ from the demo's by up to 2 mm.
        sim_env = env.sim_env
        reloaded = sim_env.sim.model.get_xml() != model_file
        if reloaded:
            sim_env.reset_from_xml_string(sim_env.edit_model_xml(model_file))
        for t in (0, len(states) // 2, len(states) - 1):
            obs, _ = env.reset(options={"state": states[t]})
            for cam, stored in images.items():
                if not reloaded:
                    np.testing.assert_array_equal(obs["pixels"][cam], stored[t], err_msg=f"{cam} frame {t}")
                    continue
                # A model reloaded from XML text carries the printed (rounded) floats, the generator's sim
                # the compiled ones: up to ~1% of pixels (edges) may differ by a few grey levels.
                diff = np.abs(obs["pixels"][cam].astype(int) - stored[t].astype(int))
                assert (diff > 0).mean() < 0.03 and diff.mean() < 0.1, f"{cam} frame {t}: {diff.mean()}"
            np.testing.assert_allclose(obs["agent_pos"][:3], eef[t], atol=1e-6)
        # The last stored state is a success (the episode ended after 5 successful steps).
        env.reset(options={"state": states[-1]})
        assert env.is_success()
    finally:
        env.close()
    # A reader rebuilding the env from env_args gets the same simulator (state width).
    replay = make_replay_env(env_args, absolute=False)
    try:
        assert replay.sim.get_state().flatten().shape == (states.shape[1],)
    finally:
        replay.close()


@pytest.mark.slow
def test_pusht_layout_and_stored_state_reproduces_images(generated):
    from lerobot_dinov3.datasets.pusht_source import PushtSource
    from lerobot_dinov3.envs.pusht_env import PushtDPEnv

    root = zarr.open_group(str(generated["pusht"]), mode="r")
    ends = root["meta/episode_ends"][()]
    assert ends.dtype == np.int64 and ends.shape == (2,)
    n = int(ends[-1])
    expected = {"img": (96, 96, 3), "state": (5,), "action": (2,), "keypoint": (9, 2), "n_contacts": (1,)}
    for key, shape in expected.items():
        assert root[f"data/{key}"].shape == (n, *shape) and root[f"data/{key}"].dtype == np.float32, key
    img = root["data/img"][()]
    assert img.min() >= 0 and img.max() <= 255 and np.all(img == np.rint(img))
    action = root["data/action"][()]
    assert np.all((action >= 0) & (action <= 512))
    state = root["data/state"][()]
    with PushtSource(generated["pusht"]) as source:
        assert source.info.num_episodes == 2 and source.info.num_frames == n

    # Episode 1: reset from state[0] (what the converter stores as its init state) and replay the actions:
    # the eval env shows the stored frames and ends in success at the last action.
    start, end = int(ends[0]), int(ends[1])
    env = PushtDPEnv()
    obs, _ = env.reset(options={"state": state[start].astype(np.float64)})
    np.testing.assert_array_equal(obs["pixels"], img[start].astype(np.uint8))
    for t in range(start, end):
        if t > start:
            np.testing.assert_array_equal(obs["pixels"], img[t].astype(np.uint8), err_msg=f"frame {t}")
            np.testing.assert_allclose(obs["agent_pos"], state[t, :2], atol=1e-3)
        obs, _, terminated, _, info = env.step(action[t])
        assert terminated == (t == end - 1)
    assert info["is_success"]
    env.close()


@pytest.mark.slow
def test_end_to_end_generate_convert_load_train(generated, tmp_path):
    """generate -> lerobot-dinov3 convert -> LeRobotDataset -> lerobot-train diffusion_dinov3 (2 steps). The
    conversion runs in this process (the console script's `main`; test_fault_injection.py starts it as a
    process): an interpreter start-up is most of a tiny conversion's time."""
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    from lerobot_dinov3.cli import main

    root = tmp_path / "lift_ds"
    assert main(["convert", "robomimic", str(generated["lift"]), "--root", str(root), "--repo-id",
                 "local/lift_scripted", "--no-progress"]) == 0  # fmt: skip

    dataset = LeRobotDataset("local/lift_scripted", root=root)
    assert dataset.num_episodes == 2
    item = dataset[0]
    assert tuple(item["observation.images.agentview"].shape) == (3, 84, 84)
    assert tuple(item["observation.state"].shape) == (9,) and tuple(item["action"].shape) == (7,)

    output = tmp_path / "train"
    train = [
        lerobot_script("lerobot-train"), "--policy.type=diffusion_dinov3", "--policy.vision_encoder=resnet18",
        "--policy.encoder_regime=scratch", "--policy.push_to_hub=false", "--policy.device=cpu",
        "--policy.down_dims=[32,64,128]", "--dataset.repo_id=local/lift_scripted", f"--dataset.root={root}",
        "--steps=2", "--batch_size=2", "--num_workers=0", "--save_freq=2", "--wandb.enable=false",
        f"--output_dir={output}",
    ]  # fmt: skip
    result = subprocess.run(train, capture_output=True, text=True, env=subprocess_env(), timeout=300)
    assert result.returncode == 0, result.stderr[-3000:]
    assert (output / "checkpoints" / "000002" / "pretrained_model" / "model.safetensors").is_file()


@pytest.mark.slow
@pytest.mark.parametrize("task", ["pusht", "lift"])
def test_converted_demos_replay_in_the_eval_env(generated, task, tmp_path, capsys):
    """`lerobot-dinov3 replay`: the converted dataset's actions, from its stored initial states, reach success in
    the eval env, whose observations match the decoded frames; episodes given each other's initial states do not
    (what a data/env mismatch looks like)."""
    from lerobot_dinov3.cli import main
    from lerobot_dinov3.envs.init_states import load_init_states, save_init_states

    root = tmp_path / task
    kind = ["pusht"] if task == "pusht" else ["robomimic", "--action-space", "abs"]
    assert main(["convert", kind[0], str(generated[task]), *kind[1:], "--root", str(root), "--repo-id",
                 f"local/{task}", "--no-progress"]) == 0  # fmt: skip
    capsys.readouterr()
    assert main(["replay", str(root), "--episodes", "2", "--image-every", "5"]) == 0
    out = capsys.readouterr().out
    assert "replay: 2/2 episodes reach success" in out, out
    indices, states = load_init_states(root)
    save_init_states(root, dict(zip(indices, states[::-1], strict=True)))  # swapped
    assert main(["replay", str(root), "--episodes", "2"]) == 1
    out = capsys.readouterr().out
    assert "the env does not match the data" in out and "replay: 0/2" in out, out
