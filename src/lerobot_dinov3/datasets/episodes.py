"""What a source format hands the dataset writer: metadata up front, then episodes one at a time.

Sources validate everything that can be checked from metadata before anything is written (so most bad
files fail in a second, not after minutes of encoding) and yield episodes lazily, so memory holds one
demo, never the file.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass, field

import numpy as np

from lerobot_dinov3.errors import UserError


@dataclass
class Episode:
    index: int
    name: str  # the source's own name for it (demo_7, or episode 7 of a zarr) for error messages
    frames: dict[str, np.ndarray]  # LeRobot feature key -> (T, ...) array, already in the feature's dtype
    init_state: np.ndarray  # simulator state to reset to for this episode's initial conditions
    model_file: str | None = None  # robomimic MJCF XML, if the file has one

    @property
    def length(self) -> int:
        return len(next(iter(self.frames.values())))


@dataclass
class SourceInfo:
    path: str
    fps: int
    features: dict[str, dict]
    task: str
    robot_type: str | None
    num_episodes: int
    num_frames: int
    splits: dict[str, list[int]]  # filter name -> episode indices ("train", "valid", ...)
    extra_meta: dict[str, object] = field(default_factory=dict)  # written as meta/<name>.json


class Source:
    info: SourceInfo

    def episodes(self) -> Iterator[Episode]:
        raise NotImplementedError

    def close(self) -> None:
        pass

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def check_finite(array: np.ndarray, where: str) -> None:
    """NaN/inf anywhere would poison LeRobot's normalisation stats for the whole dataset: refuse it."""
    if not np.issubdtype(array.dtype, np.floating):
        return
    bad = ~np.isfinite(array)
    if bad.any():
        frame = int(np.argwhere(bad)[0][0])
        raise UserError(f"{where}: contains NaN or inf (first at frame {frame}); expected finite values")
