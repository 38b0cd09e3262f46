"""Read a robomimic hdf5 (data/demo_*, mask/*, env_args) as LeRobot episodes, one demo at a time.

Layout as written by robomimic and read by Diffusion Policy: data.attrs["env_args"] (JSON), data/demo_<i>
with obs/{agentview_image, robot0_eye_in_hand_image, robot0_eef_pos, robot0_eef_quat, robot0_gripper_qpos},
actions (T,7), states (T,D), attrs num_samples / model_file; mask/<filter> lists demo names.
"""

from __future__ import annotations

import json
import re
from collections.abc import Iterator
from pathlib import Path

import numpy as np

from lerobot_dinov3 import features as layout
from lerobot_dinov3.datasets.episodes import Episode, Source, SourceInfo, check_finite
from lerobot_dinov3.errors import UserError

_DEMO_NAME = re.compile(r"demo_(0|[1-9][0-9]*)")
_ACTION_DIM_IN_FILE = 7  # [pos(3), axis-angle(3), gripper] - delta, or absolute in DP's *_abs.hdf5


def _image_key(camera: str) -> str:
    return f"obs/{camera}_image"


def _expected_shapes() -> dict[str, tuple[tuple[int, ...], str]]:
    """hdf5 key -> (per-frame shape, dtype kind); dtype kind 'u1' means exactly uint8, 'f' any float."""
    size = layout.ROBOMIMIC_IMAGE_SIZE
    shapes: dict[str, tuple[tuple[int, ...], str]] = {
        _image_key(cam): ((size, size, 3), "u1") for cam in layout.ROBOMIMIC_CAMERAS
    }
    state_dims = {"robot0_eef_pos": 3, "robot0_eef_quat": 4, "robot0_gripper_qpos": 2}
    assert sum(state_dims[k] for k in layout.ROBOMIMIC_STATE_KEYS) == layout.ROBOMIMIC_STATE_DIM
    for key in layout.ROBOMIMIC_STATE_KEYS:
        shapes[f"obs/{key}"] = ((state_dims[key],), "f")
    shapes["actions"] = ((_ACTION_DIM_IN_FILE,), "f")
    shapes["states"] = ((None,), "f")  # width depends on the task (Lift 32, Can 71, Square 45)
    return shapes


def _describe(shape, kind) -> str:
    dims = ", ".join("D" if d is None else str(d) for d in shape)
    return f"(T, {dims}) {'uint8' if kind == 'u1' else 'float'}"


def task_for_env(env_name: str) -> str:
    for task, name in layout.ROBOMIMIC_TASKS.items():
        if name == env_name:
            return layout.ROBOMIMIC_TASK_DESCRIPTIONS[task]
    return env_name  # an env we have no description for still converts; its name is the best we have


class RobomimicSource(Source):
    def __init__(self, path: str | Path, action_mode: str = "delta"):
        import h5py

        self.path = Path(path)
        self.action_mode = action_mode
        self._converter = None
        if not self.path.exists():
            raise UserError(f"{self.path}: no such file")
        try:
            self._file = h5py.File(self.path, "r")
        except OSError as err:
            raise UserError(f"{self.path}: not a readable HDF5 file (truncated or not HDF5): {err}") from None
        try:
            self._validate()
        except BaseException:
            self._file.close()
            raise

    # ---- validation from metadata only (no image data is read) ----

    def _err(self, where: str, message: str) -> UserError:
        return UserError(f"{self.path}: {where}: {message}")

    def _validate(self) -> None:
        f = self._file
        if "data" not in f:
            raise self._err("data", "missing group; expected robomimic layout data/demo_<i>")
        data = f["data"]
        if "env_args" not in data.attrs:
            raise self._err("data.attrs['env_args']", "missing; expected the JSON env description robomimic writes")
        try:
            self.env_args = json.loads(data.attrs["env_args"])
            self.env_name = self.env_args["env_name"]
        except (json.JSONDecodeError, TypeError, KeyError) as err:
            raise self._err("data.attrs['env_args']", f"expected JSON with 'env_name' ({err})") from None

        names = list(data.keys())
        bad = [n for n in names if not _DEMO_NAME.fullmatch(n)]
        if bad:
            raise self._err(f"data/{bad[0]}", "unexpected group name; expected demo_<i> with i = 0, 1, 2, ...")
        if not names:
            raise self._err("data", "no demos; the dataset is empty")
        # hdf5 lists keys lexicographically (demo_10 before demo_2): order by number instead, as robomimic's
        # loaders do. Numbers may have gaps (filtered or merged files): episode k is the k-th demo in that order.
        numbers = sorted(int(n.split("_")[1]) for n in names)
        self.demo_names = [f"demo_{i}" for i in numbers]

        shapes = _expected_shapes()
        total = 0
        state_width = None
        for name in self.demo_names:
            demo = data[name]
            length = None
            for key, (shape, kind) in shapes.items():
                where = f"data/{name}/{key}"
                if key not in demo:
                    raise self._err(where, f"missing; expected {_describe(shape, kind)}")
                ds = demo[key]
                ok_kind = ds.dtype == np.uint8 if kind == "u1" else np.issubdtype(ds.dtype, np.floating)
                ok_shape = ds.ndim == len(shape) + 1 and all(
                    want is None or want == got for want, got in zip(shape, ds.shape[1:], strict=True)
                )
                if not (ok_kind and ok_shape):
                    raise self._err(where, f"expected {_describe(shape, kind)}, got {ds.shape} {ds.dtype}")
                if length is None:
                    length = ds.shape[0]
                elif ds.shape[0] != length:
                    raise self._err(
                        where, f"has {ds.shape[0]} frames but data/{name}/{next(iter(shapes))} has {length}"
                    )
            if length == 0:
                raise self._err(f"data/{name}", "has 0 frames")
            num_samples = demo.attrs.get("num_samples")
            if num_samples is not None and int(num_samples) != length:
                raise self._err(
                    f"data/{name}.attrs['num_samples']", f"is {int(num_samples)} but arrays have {length} frames"
                )
            width = demo["states"].shape[1]
            if state_width is None:
                state_width = width
            elif width != state_width:
                raise self._err(f"data/{name}/states", f"has width {width}; demo_0 has {state_width}")
            total += length
        self.total_frames = total
        self.splits = self._read_masks()
        self.already_absolute = self.action_mode == "abs" and _file_is_absolute(self.env_args)
        if self.action_mode == "delta" and _file_is_absolute(self.env_args):
            raise self._err(
                "data.attrs['env_args'] controller_configs",
                "says the actions are absolute (control_delta false); convert with --action-space abs",
            )

    def _read_masks(self) -> dict[str, list[int]]:
        index = {name: i for i, name in enumerate(self.demo_names)}
        splits: dict[str, list[int]] = {}
        if "mask" in self._file:
            for key, ds in self._file["mask"].items():
                members = []
                for raw in ds[()]:
                    name = raw.decode() if isinstance(raw, bytes) else str(raw)
                    if name not in index:
                        raise self._err(f"mask/{key}", f"names {name!r}, which is not a demo in data/")
                    members.append(index[name])
                splits[key] = sorted(members)
        # Without filter keys every demo is a training demo; always provide both keys for the runner.
        splits.setdefault("train", list(range(len(self.demo_names))))
        splits.setdefault("valid", [])
        return splits

    @property
    def info(self) -> SourceInfo:
        robots = self.env_args.get("env_kwargs", {}).get("robots", ["Panda"])
        robot = robots[0] if isinstance(robots, (list, tuple)) else robots
        return SourceInfo(
            path=str(self.path),
            fps=layout.ROBOMIMIC_FPS,
            features=layout.robomimic_features(self.action_mode),
            task=task_for_env(self.env_name),
            robot_type=str(robot).lower(),
            num_episodes=len(self.demo_names),
            num_frames=self.total_frames,
            splits=self.splits,
            # meta/source_demos.json: which demo of the source file each episode index is.
            extra_meta={"env_args": self.env_args, "source_demos": {"episodes": self.demo_names}},
        )

    # ---- streaming ----

    def _read(self, name: str, key: str) -> np.ndarray:
        try:
            return self._file["data"][name][key][()]
        except OSError as err:  # a truncated file can open fine and fail on the first chunk it lacks
            raise self._err(f"data/{name}/{key}", f"unreadable (truncated file?): {err}") from None

    def _actions(self, name: str, states: np.ndarray, actions: np.ndarray) -> np.ndarray:
        if self.action_mode == "delta":
            return actions
        from lerobot_dinov3.datasets import abs_actions
        from lerobot_dinov3.sim.actions import robosuite_to_abs10

        if self.already_absolute:  # [pos, rotvec, gripper] -> [pos, rotation_6d, gripper]
            return robosuite_to_abs10(actions)
        if self._converter is None:
            self._converter = abs_actions.AbsoluteActionConverter(self.env_args)
            if self._converter.state_dim != states.shape[1]:
                raise self._err(
                    f"data/{name}/states",
                    f"has width {states.shape[1]} but robosuite {self.env_name} has a {self._converter.state_dim}-d "
                    "flattened state; the file was recorded with a different model",
                )
        return self._converter.convert(states, actions)

    def episodes(self) -> Iterator[Episode]:
        for index, name in enumerate(self.demo_names):
            lowdim = {
                key: self._read(name, key)
                for key in (*(f"obs/{k}" for k in layout.ROBOMIMIC_STATE_KEYS), "actions", "states")
            }
            for key, array in lowdim.items():
                check_finite(array, f"{self.path}: data/{name}/{key}")
            state = np.concatenate([lowdim[f"obs/{k}"] for k in layout.ROBOMIMIC_STATE_KEYS], axis=1)
            frames = {
                feature: self._read(name, _image_key(camera)) for camera, feature in layout.ROBOMIMIC_CAMERAS.items()
            }
            frames[layout.STATE_KEY] = state.astype(np.float32)
            frames[layout.ACTION_KEY] = self._actions(name, lowdim["states"], lowdim["actions"]).astype(np.float32)
            model_file = self._file["data"][name].attrs.get("model_file")
            if isinstance(model_file, bytes):
                model_file = model_file.decode()
            yield Episode(
                index=index,
                name=f"data/{name}",
                frames=frames,
                # Full float64: the sim is reset from this, and float32 would move objects by ~1e-7 m.
                init_state=np.asarray(lowdim["states"][0], dtype=np.float64),
                model_file=model_file,
            )

    def close(self) -> None:
        if self._converter is not None:
            self._converter.close()
            self._converter = None
        self._file.close()


def _file_is_absolute(env_args: dict) -> bool:
    from lerobot_dinov3.sim.controllers import controller_is_absolute

    return controller_is_absolute(env_args.get("env_kwargs", {}))
