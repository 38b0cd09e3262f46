"""Write scripted robosuite demos in robomimic's hdf5 layout (the "ph" image datasets).

What robomimic and Diffusion Policy read, and therefore what is written:
- data.attrs: `total` (frames over all demos) and `env_args` (JSON: env_name, env_type, env_kwargs with
  the controller config) so a reader can rebuild the env;
- data/demo_<i> for i = 0..N-1 (contiguous; DP loops over exactly these names) with attrs `num_samples`
  and `model_file` (the MJCF XML), datasets `actions` (T,7) delta OSC_POSE, `states` (T,D) flattened MuJoCo
  states, `rewards`, `dones`, and obs/<key>: both 84x84x3 uint8 cameras plus robomimic's low-dim keys;
- mask/train and mask/valid: lists of demo names, as robomimic's split_train_val_from_hdf5 makes them.
`next_obs` is left out: neither DP nor the converters read it and it would double the file.
Everything is written without HDF5 timestamps, so the same seed gives a byte-identical file.
"""

from __future__ import annotations

import json

import numpy as np

VALID_RATIO = 0.1  # robomimic's default val_ratio


def valid_demos(num_demos: int, seed: int) -> list[int]:
    if num_demos < 2:
        return []
    count = max(1, int(VALID_RATIO * num_demos))
    return sorted(int(i) for i in np.random.default_rng([int(seed), 42]).choice(num_demos, count, replace=False))


class RobomimicWriter:
    def __init__(self, path, seed: int):
        import h5py

        self.file = h5py.File(path, "w", track_order=False)
        self.data = self.file.create_group("data")
        self.seed = int(seed)
        self.count = 0
        self.total = 0
        self.env_args: dict | None = None

    def _dataset(self, group, key, array, image: bool = False):
        array = np.ascontiguousarray(array)
        if image:
            chunks = (min(len(array), 16), *array.shape[1:])
            group.create_dataset(
                key, data=array, chunks=chunks, compression="gzip", compression_opts=4, track_times=False
            )
        else:
            group.create_dataset(key, data=array, track_times=False)

    def add(self, rollout, env_seed: int, attempt: int) -> None:
        demo = self.data.create_group(f"demo_{self.count}")
        length = len(rollout.actions)
        demo.attrs["num_samples"] = length
        demo.attrs["model_file"] = rollout.model_file
        demo.attrs["seed"] = int(env_seed)
        demo.attrs["attempt"] = int(attempt)
        self._dataset(demo, "actions", rollout.actions.astype(np.float64))
        self._dataset(demo, "states", rollout.states.astype(np.float64))
        self._dataset(demo, "rewards", rollout.rewards.astype(np.float64))
        dones = np.zeros(length, dtype=np.int64)
        dones[-1] = 1
        self._dataset(demo, "dones", dones)
        obs = demo.create_group("obs")
        for key in sorted(rollout.obs):
            value = rollout.obs[key]
            image = value.dtype == np.uint8
            self._dataset(obs, key, value if image else value.astype(np.float64), image=image)
        if self.env_args is None:
            self.env_args = rollout.env_args
        self.count += 1
        self.total += length

    def finish(self) -> None:
        self.data.attrs["total"] = self.total
        self.data.attrs["env_args"] = json.dumps(self.env_args, sort_keys=True)
        valid = set(valid_demos(self.count, self.seed))
        names = {
            "train": [f"demo_{i}" for i in range(self.count) if i not in valid],
            "valid": [f"demo_{i}" for i in sorted(valid)],
        }
        for key, members in names.items():
            self.file.create_dataset(
                f"mask/{key}", data=np.array([n.encode() for n in members], dtype="S16"), track_times=False
            )
        self.file.close()

    def close(self) -> None:
        if self.file.id.valid:
            self.file.close()
