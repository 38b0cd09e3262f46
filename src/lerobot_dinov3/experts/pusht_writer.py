"""Write Push-T demos as Diffusion Policy's zarr replay buffer (pusht_cchi_v7_replay.zarr layout).

data/img (N,96,96,3) float32 0..255, data/state (N,5), data/action (N,2), data/keypoint (N,9,2),
data/n_contacts (N,1), all float32, and meta/episode_ends (E,) int64 cumulative ends. Episodes are
appended as they arrive, so memory stays at one episode (the float32 images of 200 demos are ~4 GB).
"""

from __future__ import annotations

import numpy as np

_COLUMNS = {"img": (96, 96, 3), "state": (5,), "action": (2,), "keypoint": (9, 2), "n_contacts": (1,)}
_CHUNK_FRAMES = {"img": 64}


class PushtWriter:
    def __init__(self, path):
        import zarr

        self.root = zarr.open_group(str(path), mode="w")
        data = self.root.create_group("data")
        self.arrays = {
            key: data.zeros(key, shape=(0, *shape), chunks=(_CHUNK_FRAMES.get(key, 1024), *shape), dtype="f4")
            for key, shape in _COLUMNS.items()
        }
        self.ends: list[int] = []
        self.total = 0

    def add(self, rollout, env_seed: int, attempt: int) -> None:
        columns = {
            "img": rollout.img.astype(np.float32),
            "state": rollout.state,
            "action": rollout.action,
            "keypoint": rollout.keypoint,
            "n_contacts": rollout.n_contacts,
        }
        for key, value in columns.items():
            self.arrays[key].append(np.asarray(value, dtype=np.float32))
        self.total += len(rollout.action)
        self.ends.append(self.total)

    def finish(self) -> None:
        meta = self.root.create_group("meta")
        meta.array("episode_ends", np.asarray(self.ends, dtype=np.int64), chunks=(max(1, len(self.ends)),))

    def close(self) -> None:
        pass
