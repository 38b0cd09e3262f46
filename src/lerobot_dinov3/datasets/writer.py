"""Stream a Source's episodes into a LeRobotDataset v3, plus the metadata evaluation needs.

Besides LeRobot's own files, the dataset root gets:
- meta/init_states.npz: `episode_<i>` -> that episode's initial simulator state (float64), so an env can
  reset to the exact training initial conditions (Diffusion Policy's "train" rollouts);
- meta/splits.json: {"train": [episode indices], "valid": [...], other robomimic filter keys ...};
- meta/model_files/episode_<i>.xml: robomimic's per-demo MJCF, when the file has it (state replay on
  a model that differs from robosuite's default needs it);
- meta/env_args.json (robomimic) and meta/conversion.json (source, action space, counts).
"""

from __future__ import annotations

import contextlib
import json
import os
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from lerobot_dinov3.atomic_output import atomic_output
from lerobot_dinov3.datasets.episodes import Source


@dataclass
class Summary:
    root: str
    episodes: int
    frames: int
    fps: int
    data_seconds: float  # frames / fps: how much robot time the dataset holds
    wall_seconds: float

    def line(self) -> str:
        return (
            f"wrote {self.episodes} episodes, {self.frames} frames at {self.fps} fps "
            f"({self.data_seconds:.1f} s of data) in {self.wall_seconds:.1f} s "
            f"({self.frames / max(self.wall_seconds, 1e-9):.0f} frames/s) -> {self.root}"
        )


def storage_features(features: dict[str, dict], use_videos: bool) -> dict[str, dict]:
    """The shared feature layout with cameras stored as mp4 (dtype video) or embedded PNGs (dtype image)."""
    if use_videos:
        return features
    return {k: ({**v, "dtype": "image"} if v["dtype"] == "video" else v) for k, v in features.items()}


def thread_scheduling_policy() -> tuple[int, int] | None:
    """The calling thread's (scheduling policy, priority); None where the OS has no such call (not Linux)."""
    if not hasattr(os, "sched_getscheduler"):
        return None
    return os.sched_getscheduler(0), os.sched_getparam(0).sched_priority


@contextlib.contextmanager
def scheduling_policy_kept():
    """Give the calling thread back its scheduling policy when the block ends. SVT-AV1, the encoder behind
    LeRobot's AV1 videos, raises the thread that opens an encoder to real-time priority (SCHED_FIFO 99)
    wherever it may, i.e. when run as root, and leaves it there. The converter encodes in its calling
    thread, so without this the rest of the conversion, and every process that thread starts afterwards
    (they inherit the policy: a test worker's training runs, a script's next stages), would run ahead of
    everything else on the machine, and a child that busy-waits at that priority starves the very
    processes it waits for."""
    before = thread_scheduling_policy()
    try:
        yield
    finally:
        if thread_scheduling_policy() != before:
            os.sched_setscheduler(0, before[0], os.sched_param(before[1]))


def write_dataset(
    source: Source,
    root: Path,
    repo_id: str,
    use_videos: bool = True,
    overwrite: bool = False,
    progress: bool = True,
    conversion_meta: dict | None = None,
) -> Summary:
    from lerobot.datasets.lerobot_dataset import LeRobotDataset
    from tqdm import tqdm

    info = source.info
    started = time.perf_counter()
    with atomic_output(Path(root), overwrite) as build:
        dataset = LeRobotDataset.create(
            repo_id=repo_id,
            fps=info.fps,
            features=storage_features(info.features, use_videos),
            root=build,
            robot_type=info.robot_type,
            use_videos=use_videos,
        )
        init_states: dict[str, np.ndarray] = {}
        model_dir = build / "meta" / "model_files"
        bar = tqdm(total=info.num_frames, unit="frame", disable=not progress, desc="converting")
        try:
            for episode in source.episodes():
                for t in range(episode.length):
                    frame = {key: values[t] for key, values in episode.frames.items()}
                    frame["task"] = info.task
                    dataset.add_frame(frame)
                # One episode's frames in memory at a time; the encoded result goes straight to disk.
                # Cameras are encoded in this process: LeRobot's parallel encoding forks a process pool from
                # this multi-threaded one (torch, tqdm and PyAV threads), and a forked child can deadlock on a
                # lock another thread held at the fork, hanging the conversion for good.
                with scheduling_policy_kept():
                    dataset.save_episode(parallel_encoding=False)
                init_states[f"episode_{episode.index}"] = episode.init_state
                if episode.model_file:
                    model_dir.mkdir(parents=True, exist_ok=True)
                    (model_dir / f"episode_{episode.index}.xml").write_text(episode.model_file)
                bar.update(episode.length)
                bar.set_postfix_str(episode.name)
        finally:
            bar.close()
            # finalize() also stops LeRobot's writer threads, which must not outlive a failed build.
            with scheduling_policy_kept():
                dataset.finalize()

        meta = build / "meta"
        np.savez(meta / "init_states.npz", **init_states)
        (meta / "splits.json").write_text(json.dumps(info.splits, indent=1))
        for name, value in info.extra_meta.items():
            (meta / f"{name}.json").write_text(json.dumps(value, indent=1))
        summary = Summary(
            root=str(Path(root).absolute()),
            episodes=info.num_episodes,
            frames=info.num_frames,
            fps=info.fps,
            data_seconds=info.num_frames / info.fps,
            wall_seconds=0.0,
        )
        (meta / "conversion.json").write_text(
            json.dumps(
                {
                    "source": info.path,
                    "storage": "video" if use_videos else "image",
                    "episodes": summary.episodes,
                    "frames": summary.frames,
                    "fps": summary.fps,
                    "task": info.task,
                    **(conversion_meta or {}),
                },
                indent=1,
            )
        )
    summary.wall_seconds = time.perf_counter() - started
    return summary
