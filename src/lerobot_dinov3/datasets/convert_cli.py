"""`lerobot-dinov3 convert {robomimic,pusht}`: upstream demo files -> LeRobotDataset v3 directories."""

from __future__ import annotations

import argparse

from lerobot_dinov3.cli_args import add_format_commands, add_output_flags
from lerobot_dinov3.extras import require_extra


def _add_common(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--root", required=True, help="output dataset directory (must not exist unless --overwrite)")
    parser.add_argument("--repo-id", required=True, help="dataset id stored in the metadata, e.g. local/lift_ph")
    storage = parser.add_mutually_exclusive_group()
    storage.add_argument(
        "--video",
        dest="use_videos",
        action="store_true",
        default=True,
        help="store cameras as AV1 mp4 (default; lossy, small)",
    )
    storage.add_argument(
        "--images",
        dest="use_videos",
        action="store_false",
        help="embed cameras losslessly as PNG in the parquet files (larger, exact)",
    )
    add_output_flags(parser, "--root")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    robomimic, pusht = add_format_commands(parser, "source_format", "convert")
    robomimic.add_argument("input", help="robomimic .hdf5 file")
    robomimic.add_argument(
        "--action-space",
        choices=["delta", "abs"],
        default="delta",
        help="delta: the file's 7-d OSC deltas; abs: Diffusion Policy's 10-d [pos, rotation_6d, gripper] goals, "
        "computed by replaying every state through robosuite's OSC controller",
    )
    _add_common(robomimic)
    pusht.add_argument("input", help="Push-T .zarr directory (or .zarr.zip)")
    _add_common(pusht)


def run(args: argparse.Namespace) -> int:
    require_extra("sim", "the demo converters")
    from lerobot_dinov3.datasets.writer import write_dataset

    if args.source_format == "robomimic":
        from lerobot_dinov3.datasets.robomimic_source import RobomimicSource

        source = RobomimicSource(args.input, action_mode=args.action_space)
        meta = {"action_space": args.action_space}
    else:
        from lerobot_dinov3.datasets.pusht_source import PushtSource

        source = PushtSource(args.input)
        meta = {"action_space": "abs"}
    with source:
        summary = write_dataset(
            source,
            args.root,
            args.repo_id,
            use_videos=args.use_videos,
            overwrite=args.overwrite,
            progress=args.progress,
            conversion_meta=meta,
        )
    print(summary.line())
    return 0
