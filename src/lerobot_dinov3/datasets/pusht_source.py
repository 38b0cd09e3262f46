"""Read Diffusion Policy's Push-T replay buffer (zarr) as LeRobot episodes, one episode at a time.

Layout (pusht_cchi_v7_replay.zarr): data/img (N,96,96,3) float32 0..255, data/state (N,5)
[agent_x, agent_y, block_x, block_y, block_angle], data/action (N,2), meta/episode_ends (E,) cumulative
ends. keypoint and n_contacts are not used by an image policy and are not required.
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import numpy as np

from lerobot_dinov3 import features as layout
from lerobot_dinov3.datasets.episodes import Episode, Source, SourceInfo, check_finite
from lerobot_dinov3.errors import UserError

_SIM_STATE_DIM = 5
# Diffusion Policy holds out max(1, round(0.02 N)) episodes chosen with seed 42 (get_val_mask in its
# sampler); the zarr itself stores no split, so the same rule is applied here to keep runs comparable.
_VAL_RATIO = 0.02
_VAL_SEED = 42


def dp_validation_episodes(num_episodes: int, ratio: float = _VAL_RATIO, seed: int = _VAL_SEED) -> list[int]:
    if ratio <= 0 or num_episodes < 2:
        return []
    count = min(max(1, round(num_episodes * ratio)), num_episodes - 1)
    return sorted(int(i) for i in np.random.default_rng(seed=seed).choice(num_episodes, size=count, replace=False))


class PushtSource(Source):
    def __init__(self, path: str | Path):
        import zarr

        self.path = Path(path)
        if not self.path.exists():
            raise UserError(f"{self.path}: no such file or directory")
        try:
            store = zarr.ZipStore(str(self.path), mode="r") if self.path.suffix == ".zip" else str(self.path)
            self._root = zarr.open_group(store, mode="r")
        except Exception as err:  # zarr raises several unrelated types for "this is not a zarr group"
            raise UserError(f"{self.path}: not a readable zarr group: {err}") from None
        self._validate()

    def _err(self, where: str, message: str) -> UserError:
        return UserError(f"{self.path}: {where}: {message}")

    def _array(self, key: str, shape: tuple[int, ...], float_only: bool = True):
        if key not in self._root:
            raise self._err(key, f"missing; expected (N, {', '.join(map(str, shape))})")
        arr = self._root[key]
        ok_shape = len(arr.shape) == len(shape) + 1 and tuple(arr.shape[1:]) == shape
        ok_dtype = np.issubdtype(arr.dtype, np.floating) or (not float_only and arr.dtype == np.uint8)
        if not (ok_shape and ok_dtype):
            want = "float" if float_only else "float 0..255 or uint8"
            raise self._err(key, f"expected (N, {', '.join(map(str, shape))}) {want}, got {arr.shape} {arr.dtype}")
        return arr

    def _validate(self) -> None:
        size = layout.PUSHT_IMAGE_SIZE
        self._img = self._array("data/img", (size, size, 3), float_only=False)
        self._state = self._array("data/state", (_SIM_STATE_DIM,))
        self._action = self._array("data/action", (layout.PUSHT_ACTION_DIM,))
        n = self._img.shape[0]
        for key, arr in (("data/state", self._state), ("data/action", self._action)):
            if arr.shape[0] != n:
                raise self._err(key, f"has {arr.shape[0]} frames but data/img has {n}")
        if "meta/episode_ends" not in self._root:
            raise self._err("meta/episode_ends", "missing; expected (E,) cumulative episode end indices")
        ends = np.asarray(self._root["meta/episode_ends"][()])
        if ends.ndim != 1 or not np.issubdtype(ends.dtype, np.integer):
            raise self._err("meta/episode_ends", f"expected a 1-d integer array, got {ends.shape} {ends.dtype}")
        if len(ends) == 0 or n == 0:
            raise self._err("meta/episode_ends", "no episodes; the dataset is empty")
        starts = np.concatenate([[0], ends[:-1]])
        if np.any(ends <= starts):
            i = int(np.argmax(ends <= starts))
            raise self._err("meta/episode_ends", f"episode {i} ends at {ends[i]}, not after its start {starts[i]}")
        if ends[-1] != n:
            raise self._err("meta/episode_ends", f"last end is {ends[-1]} but data/img has {n} frames")
        self._bounds = list(zip(starts.tolist(), ends.tolist(), strict=True))

    @property
    def info(self) -> SourceInfo:
        num = len(self._bounds)
        valid = dp_validation_episodes(num)
        return SourceInfo(
            path=str(self.path),
            fps=layout.PUSHT_FPS,
            features=layout.pusht_features(),
            task=layout.PUSHT_TASK_DESCRIPTION,
            robot_type="pusht",
            num_episodes=num,
            num_frames=self._bounds[-1][1],
            splits={"train": [i for i in range(num) if i not in set(valid)], "valid": valid},
        )

    def _image(self, index: int, start: int, end: int) -> np.ndarray:
        img = self._img[start:end]
        if img.dtype == np.uint8:
            return img
        where = f"{self.path}: data/img (episode {index})"
        check_finite(img, where)
        if img.min() < 0 or img.max() > 255:
            raise UserError(f"{where}: values span {img.min():g}..{img.max():g}; expected 0..255")
        # DP stores uint8 pixels as float32; rounding (not truncating) makes the round trip exact.
        return np.rint(img).astype(np.uint8)

    def episodes(self) -> Iterator[Episode]:
        for index, (start, end) in enumerate(self._bounds):
            state = np.asarray(self._state[start:end])
            action = np.asarray(self._action[start:end])
            check_finite(state, f"{self.path}: data/state (episode {index})")
            check_finite(action, f"{self.path}: data/action (episode {index})")
            yield Episode(
                index=index,
                name=f"episode {index}",
                frames={
                    layout.PUSHT_IMAGE_KEY: self._image(index, start, end),
                    layout.STATE_KEY: state[:, : layout.PUSHT_STATE_DIM].astype(np.float32),
                    layout.ACTION_KEY: action.astype(np.float32),
                },
                init_state=state[0].astype(np.float64),
            )
