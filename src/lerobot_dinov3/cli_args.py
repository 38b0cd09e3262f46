"""argparse pieces the `lerobot-dinov3` subcommands share, so that a flag means the same in every command."""

from __future__ import annotations

import argparse


def add_output_flags(parser: argparse.ArgumentParser, target_flag: str) -> None:
    """`--overwrite` (with `atomic_output`'s meaning) and `--no-progress`, for a command writing `target_flag`."""
    parser.add_argument(
        "--overwrite", action="store_true", help=f"replace an existing {target_flag} once the new one is done"
    )
    parser.add_argument("--no-progress", dest="progress", action="store_false", help="no progress bar")


def add_format_commands(
    parser: argparse.ArgumentParser, dest: str, formats: dict[str, tuple[str, str]]
) -> dict[str, argparse.ArgumentParser]:
    """One sub-command per file format, from {name: (one-line help, description)}; `args.<dest>` names it."""
    sub = parser.add_subparsers(dest=dest, required=True, metavar="FORMAT")
    return {name: sub.add_parser(name, help=text, description=about) for name, (text, about) in formats.items()}


def add_repeatable(parser, flag: str, metavar: str, help: str) -> None:
    """A flag that may be given several times; `args.<flag>` is the list of its values in order."""
    parser.add_argument(flag, action="append", default=[], metavar=metavar, help=f"{help} (repeatable)")
