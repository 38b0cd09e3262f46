"""argparse pieces the `lerobot-dinov3` subcommands share, so that a flag means the same in every command."""

from __future__ import annotations

import argparse


def add_output_flags(parser: argparse.ArgumentParser, target_flag: str) -> None:
    """`--overwrite` (with `atomic_output`'s meaning) and `--no-progress`, for a command writing `target_flag`."""
    parser.add_argument(
        "--overwrite", action="store_true", help=f"replace an existing {target_flag} once the new one is done"
    )
    parser.add_argument("--no-progress", dest="progress", action="store_false", help="no progress bar")


# The two demo file formats `generate` writes and `convert` reads: the real datasets come in them.
DEMO_FORMATS = {
    "robomimic": "a robomimic ph hdf5 file (data/demo_*: 20 fps, two 84x84 cameras, 9-d state, 7-d OSC deltas)",
    "pusht": "Diffusion Policy's Push-T zarr replay buffer (10 fps, one 96x96 camera, 2-d state and action)",
}


def add_format_commands(parser: argparse.ArgumentParser, dest: str, verb: str) -> list[argparse.ArgumentParser]:
    """One sub-command per demo format (`DEMO_FORMATS` order), described as `<verb> <format>`; `args.<dest>`
    names the one given."""
    sub = parser.add_subparsers(dest=dest, required=True, metavar="FORMAT")
    return [
        sub.add_parser(name, help=f"{verb} {about}", description=f"{verb.capitalize()} {about}.")
        for name, about in DEMO_FORMATS.items()
    ]


def add_repeatable(parser, flag: str, metavar: str, help: str) -> None:
    """A flag that may be given several times; `args.<flag>` is the list of its values in order."""
    parser.add_argument(flag, action="append", default=[], metavar=metavar, help=f"{help} (repeatable)")
