"""Training-batch loading throughput of a converted robomimic dataset, as lerobot-train reads it.

Samples carry 2 cameras x 2 observation steps of 84x84 frames, the 9-d state window and 16 actions
(`diffusion_dinov3`'s delta timestamps). Compare a video dataset (`convert`'s default) with an images one
(`convert --images`), the video decoder (torchcodec, lerobot-train's default where it loads, or pyav) and the
DataLoader worker count. Workers use lerobot-train's default "spawn" context (a forked worker inherits
torchcodec decoders the parent already opened and fails with "Could not push packet to decoder"). A last
row loads only the state and action windows: LeRobot's per-sample floor without any image.

    lerobot-dinov3 convert robomimic demos.hdf5 --root data/lift_video --repo-id b/v --action-space abs
    lerobot-dinov3 convert robomimic demos.hdf5 --root data/lift_images --repo-id b/i --action-space abs --images
    .venv/bin/python benchmarks/data_loading.py data/lift_video data/lift_images [--batches 20]
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import torch

from train_step import machine


def throughput(root: Path, workers: int, batches: int, batch_size: int, backend: str = "torchcodec",
               cameras: bool = True) -> float:
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    from lerobot_dinov3.policy.configuration_diffusion_dinov3 import DiffusionDinov3Config

    config = DiffusionDinov3Config()
    fps = 20
    keys = ["observation.state"]
    if cameras:
        keys += ["observation.images.agentview", "observation.images.robot0_eye_in_hand"]
    delta = {k: [i / fps for i in config.observation_delta_indices] for k in keys}
    delta["action"] = [i / fps for i in config.action_delta_indices]
    dataset = LeRobotDataset("bench/data", root=root, delta_timestamps=delta, video_backend=backend)
    loader = torch.utils.data.DataLoader(
        dataset, batch_size=batch_size, shuffle=True, num_workers=workers,
        multiprocessing_context="spawn" if workers else None, persistent_workers=False,
    )  # fmt: skip
    iterator = iter(loader)
    next(iterator)  # worker start-up and first decode are not the steady state
    start = time.perf_counter()
    n = 0
    for _ in range(batches):
        try:
            n += len(next(iterator)["index"])
        except StopIteration:
            break
    return n / (time.perf_counter() - start)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("datasets", nargs="+", type=Path)
    parser.add_argument("--batches", type=int, default=20)
    parser.add_argument("--batch-size", type=int, default=64)
    args = parser.parse_args()
    print("machine:", machine())
    print(f"samples/s (batch {args.batch_size}; one sample = 2 cameras x 2 frames + state + 16 actions)")
    for root in args.datasets:
        videos = any((root / "videos").glob("*"))
        for backend in ("torchcodec", "pyav") if videos else ("images",):
            for workers in (0, 2):
                rate = throughput(root, workers, args.batches, args.batch_size, backend if videos else "pyav")
                print(f"  {root.name:<24s} {backend:<10s} num_workers={workers}: {rate:8.0f} samples/s", flush=True)
    rate = throughput(args.datasets[0], 0, args.batches, args.batch_size, cameras=False)
    print(f"  {args.datasets[0].name:<24s} state + actions only, num_workers=0: {rate:8.0f} samples/s")


if __name__ == "__main__":
    main()
