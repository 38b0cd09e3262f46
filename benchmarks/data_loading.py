"""Training-batch loading throughput of a converted robomimic dataset, as lerobot-train reads it.

Samples carry 2 cameras x 2 observation steps of 84x84 frames, the 9-d state window and 16 actions
(`diffusion_dinov3`'s delta timestamps). Compare a video dataset (`convert`'s default) with an images one
(`convert --images`), the video decoder (torchcodec, lerobot-train's default where it loads, or pyav) and the
DataLoader worker count. Workers use lerobot-train's default "spawn" context (a forked worker inherits
torchcodec decoders the parent already opened and fails with "Could not push packet to decoder"). The
single-process video rows also split each sample's time into LeRobot's video decoding and the rest
(parquet rows, delta windows, collation).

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


def throughput(
    root: Path, workers: int, batches: int, batch_size: int, backend: str = "torchcodec", decode_share: bool = False
) -> tuple[float, float | None]:
    """(samples/s, fraction of the loading time spent decoding video, measured only with 0 workers)."""
    from lerobot.datasets.factory import resolve_delta_timestamps
    from lerobot.datasets.lerobot_dataset import LeRobotDataset, LeRobotDatasetMetadata

    from lerobot_dinov3.policy.configuration_diffusion_dinov3 import DiffusionDinov3Config

    # The windows lerobot-train asks for, resolved by LeRobot's own function.
    delta = resolve_delta_timestamps(DiffusionDinov3Config(), LeRobotDatasetMetadata("bench/data", root=root))
    dataset = LeRobotDataset("bench/data", root=root, delta_timestamps=delta, video_backend=backend)
    decoding = [0.0]
    if decode_share:
        reader = dataset._ensure_reader()
        query_videos = reader._query_videos

        def timed_query_videos(*args, **kwargs):
            start = time.perf_counter()
            try:
                return query_videos(*args, **kwargs)
            finally:
                decoding[0] += time.perf_counter() - start

        reader._query_videos = timed_query_videos
    loader = torch.utils.data.DataLoader(
        dataset, batch_size=batch_size, shuffle=True, num_workers=workers,
        multiprocessing_context="spawn" if workers else None, persistent_workers=False,
    )  # fmt: skip
    iterator = iter(loader)
    next(iterator)  # worker start-up and first decode are not the steady state
    decoding[0] = 0.0
    start = time.perf_counter()
    n = 0
    for _ in range(batches):
        try:
            n += len(next(iterator)["index"])
        except StopIteration:
            break
    elapsed = time.perf_counter() - start
    return n / elapsed, (decoding[0] / elapsed if decode_share else None)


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
                rate, share = throughput(root, workers, args.batches, args.batch_size,
                                         backend if videos else "pyav", decode_share=videos and not workers)  # fmt: skip
                split = ""
                if share is not None:
                    per_sample = 1e3 / rate
                    split = (f"  ({per_sample * share:.1f} ms/sample decoding video, "
                             f"{per_sample * (1 - share):.1f} ms/sample everything else)")  # fmt: skip
                print(f"  {root.name:<24s} {backend:<10s} num_workers={workers}: {rate:8.0f} samples/s{split}",
                      flush=True)  # fmt: skip


if __name__ == "__main__":
    main()
