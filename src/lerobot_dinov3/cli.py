"""`lerobot-dinov3`: the commands LeRobot lacks (generate, convert, replay, grid, report, push).

Each subcommand lives next to the code it drives and is imported only when it is run, so
`lerobot-dinov3 --help` stays fast and one broken optional dependency cannot break the others.
A subcommand module exposes `add_arguments(parser)` and `run(args) -> int`.
"""

from __future__ import annotations

import argparse
import importlib
import sys

from lerobot_dinov3.errors import UserError
from lerobot_dinov3.extras import MissingExtra

# name -> (module, one-line help)
COMMANDS: dict[str, tuple[str, str]] = {
    "convert": (
        "lerobot_dinov3.datasets.convert_cli",
        "convert robomimic hdf5 / Push-T zarr demos to a LeRobotDataset",
    ),
    "generate": (
        "lerobot_dinov3.experts.generate_cli",
        "generate scripted-expert demos as robomimic hdf5 / Push-T zarr",
    ),
    "replay": (
        "lerobot_dinov3.datasets.replay_check",
        "replay a converted dataset's episodes in its simulator and compare (a data/env mismatch check)",
    ),
    "grid": (
        "lerobot_dinov3.grid.cli",
        "train and evaluate the study's task x encoder x regime grid (resumable)",
    ),
    "report": (
        "lerobot_dinov3.report.cli",
        "Table I-style Markdown/CSV report and plots of a grid's results",
    ),
    "push": (
        "lerobot_dinov3.hub.push_cli",
        "push a trained policy with its model card to a (Hub-compatible) registry",
    ),
}


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="lerobot-dinov3", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name, (module_name, help_text) in COMMANDS.items():
        module = importlib.import_module(module_name)
        cmd = sub.add_parser(name, help=help_text, description=help_text)
        module.add_arguments(cmd)
        cmd.set_defaults(_run=module.run)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return int(args._run(args) or 0)
    except (UserError, MissingExtra) as err:
        print(f"lerobot-dinov3 {args.command}: error: {err}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"lerobot-dinov3 {args.command}: interrupted; nothing was left half-written", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
