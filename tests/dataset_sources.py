"""Small robomimic hdf5 and Push-T zarr files in the exact upstream layouts, written by h5py / zarr.

Images are smooth gradients with a moving square (different per demo, camera and frame) rather than
noise: AV1 would turn noise into mush, and a dataset with constant frames could not catch a frame
shuffled or dropped by the converter.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

# robomimic ph's env_args for Lift, as robomimic (robosuite 1.2) writes it: an old-style controller config.
LIFT_ENV_ARGS = {
    "env_name": "Lift",
    "type": 1,
    "env_kwargs": {
        "has_renderer": False,
        "has_offscreen_renderer": True,
        "ignore_done": True,
        "use_object_obs": True,
        "use_camera_obs": True,
        "control_freq": 20,
        "controller_configs": {
            "type": "OSC_POSE",
            "input_max": 1,
            "input_min": -1,
            "output_max": [0.05, 0.05, 0.05, 0.5, 0.5, 0.5],
            "output_min": [-0.05, -0.05, -0.05, -0.5, -0.5, -0.5],
            "kp": 150,
            "damping": 1,
            "impedance_mode": "fixed",
            "kp_limits": [0, 300],
            "damping_limits": [0, 10],
            "position_limits": None,
            "orientation_limits": None,
            "uncouple_pos_ori": True,
            "control_delta": True,
            "interpolation": None,
            "ramp_ratio": 0.2,
        },
        "robots": ["Panda"],
        "camera_depths": False,
        "camera_heights": 84,
        "camera_widths": 84,
        "reward_shaping": False,
        "camera_names": ["agentview", "robot0_eye_in_hand"],
        "render_gpu_device_id": 0,
    },
}


def varied_images(n: int, size: int, seed: int) -> np.ndarray:
    """(n, size, size, 3) uint8: a colour gradient plus a bright square that moves frame to frame."""
    rng = np.random.default_rng(seed)
    yy, xx = np.mgrid[0:size, 0:size].astype(np.float32) / size
    base = np.stack([xx, yy, 1 - xx], axis=-1) * rng.uniform(60, 200, 3) + rng.uniform(0, 50, 3)
    out = np.empty((n, size, size, 3), dtype=np.uint8)
    for t in range(n):
        img = base.copy()
        x0 = (5 + 3 * t + seed) % (size - 16)
        y0 = (10 + 2 * t) % (size - 16)
        img[y0 : y0 + 16, x0 : x0 + 16] = rng.uniform(150, 255, 3)
        out[t] = np.clip(img, 0, 255).astype(np.uint8)
    return out


def robomimic_demo(length: int, seed: int, state_dim: int = 32) -> dict[str, np.ndarray]:
    """Upstream dtypes: uint8 images, float64 low-dim obs / actions / states."""
    rng = np.random.default_rng(seed)
    return {
        "obs/agentview_image": varied_images(length, 84, seed * 2),
        "obs/robot0_eye_in_hand_image": varied_images(length, 84, seed * 2 + 1),
        "obs/robot0_eef_pos": rng.normal(size=(length, 3)),
        "obs/robot0_eef_quat": rng.normal(size=(length, 4)),
        "obs/robot0_gripper_qpos": rng.normal(size=(length, 2)),
        "actions": rng.uniform(-1, 1, size=(length, 7)),
        "states": rng.normal(size=(length, state_dim)),
        "rewards": np.zeros(length),
        "dones": np.zeros(length),
    }


def write_robomimic(
    path: Path,
    demos: dict[str, dict[str, np.ndarray]],
    env_args: dict | None = LIFT_ENV_ARGS,
    masks: dict[str, list[str]] | None = None,
    model_file: str | None = "<mujoco model='test'/>",
) -> Path:
    """Write `demos` (name -> arrays) in robomimic's layout, in the given order of names."""
    import h5py

    with h5py.File(path, "w") as f:
        data = f.create_group("data")
        if env_args is not None:
            data.attrs["env_args"] = json.dumps(env_args)
        total = 0
        for name, arrays in demos.items():
            group = data.create_group(name)
            length = len(arrays["actions"])
            group.attrs["num_samples"] = length
            if model_file is not None:
                group.attrs["model_file"] = model_file
            for key, value in arrays.items():
                group.create_dataset(key, data=value)
                if key.startswith("obs/"):
                    group.create_dataset("next_obs/" + key[4:], data=value)
            total += length
        data.attrs["total"] = total
        if masks:
            for key, names in masks.items():
                f.create_dataset(f"mask/{key}", data=np.array([n.encode() for n in names], dtype="S"))
    return path


def pusht_arrays(lengths: list[int], seed: int = 0) -> dict[str, np.ndarray]:
    rng = np.random.default_rng(seed)
    n = sum(lengths)
    images = np.concatenate([varied_images(k, 96, seed + i) for i, k in enumerate(lengths)])
    return {
        "data/img": images.astype(np.float32),  # DP stores the pixels as float32 0..255
        "data/state": rng.uniform(0, 512, size=(n, 5)).astype(np.float32),
        "data/action": rng.uniform(0, 512, size=(n, 2)).astype(np.float32),
        "data/keypoint": rng.uniform(0, 512, size=(n, 9, 2)).astype(np.float32),
        "data/n_contacts": np.zeros((n, 1), dtype=np.float32),
        "meta/episode_ends": np.cumsum(lengths).astype(np.int64),
    }


def write_pusht(path: Path, arrays: dict[str, np.ndarray]) -> Path:
    import zarr

    root = zarr.open_group(str(path), mode="w")
    for key, value in arrays.items():
        # DP's ReplayBuffer chunks images one frame at a time, low-dim by a block of frames.
        chunks = (1, *value.shape[1:]) if key == "data/img" else None
        root.create_dataset(key, data=value, chunks=chunks)
    return path
