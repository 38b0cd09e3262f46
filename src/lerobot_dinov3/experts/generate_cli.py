"""`lerobot-dinov3 generate {robomimic,pusht}`: scripted-expert demos in the upstream file formats.

The files are the ones the real datasets come in (robomimic ph hdf5, Diffusion Policy's Push-T zarr), so
`lerobot-dinov3 convert`, training and evaluation run on them unchanged. Only successful episodes are
kept; the summary line says how many were attempted.
"""

from __future__ import annotations

import argparse
import time

from lerobot_dinov3.cli_args import add_format_commands, add_output_flags
from lerobot_dinov3.errors import UserError
from lerobot_dinov3.extras import require_extra
from lerobot_dinov3.features import ROBOMIMIC_TASKS

# The experts rarely fail (benchmarks/results/generate_demos.txt): this many attempts per demo asked for
# means something is broken.
MAX_ATTEMPT_FACTOR = 3
MAX_ATTEMPT_SLACK = 20


def _add_common(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--num-demos", type=int, required=True, help="number of successful demos to keep")
    parser.add_argument("--seed", type=int, default=0, help="run seed; the same seed gives the same file (default 0)")
    parser.add_argument("--workers", type=int, default=1, help="parallel worker processes (default 1)")
    add_output_flags(parser, "--out")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    robomimic, pusht = add_format_commands(parser, "target_format", "write scripted demos as")
    robomimic.add_argument("--task", required=True, choices=list(ROBOMIMIC_TASKS), help="robosuite task")
    robomimic.add_argument("--out", required=True, help="output .hdf5 file")
    _add_common(robomimic)
    pusht.add_argument("--out", required=True, help="output .zarr directory")
    _add_common(pusht)


def run(args: argparse.Namespace) -> int:
    require_extra("sim", "the scripted experts")
    from tqdm import tqdm

    from lerobot_dinov3.atomic_output import atomic_output
    from lerobot_dinov3.experts.parallel import attempts

    if args.num_demos < 1:
        raise UserError(f"--num-demos must be >= 1, got {args.num_demos}")
    if args.workers < 1:
        raise UserError(f"--workers must be >= 1, got {args.workers}")
    if args.target_format == "robomimic":
        if not args.out.endswith((".hdf5", ".h5")):
            raise UserError(f"--out {args.out}: expected a .hdf5 file name")
        from lerobot_dinov3.experts.robomimic_writer import RobomimicWriter

        kind, task, label = "robomimic", args.task, args.task
        make_writer = lambda path: RobomimicWriter(path, args.seed)  # noqa: E731
    else:
        if not args.out.rstrip("/").endswith(".zarr"):
            raise UserError(f"--out {args.out}: expected a .zarr directory name")
        from lerobot_dinov3.experts.pusht_writer import PushtWriter

        kind, task, label = "pusht", None, "pusht"
        make_writer = PushtWriter
    max_attempts = MAX_ATTEMPT_FACTOR * args.num_demos + MAX_ATTEMPT_SLACK

    start = time.monotonic()
    attempted = kept = frames = 0
    first_demo_at = None
    failures: dict[str, int] = {}
    with atomic_output(args.out.rstrip("/"), overwrite=args.overwrite) as temp:
        writer = make_writer(temp)
        try:
            bar = tqdm(total=args.num_demos, desc=f"generate {label}", unit="demo", disable=not args.progress)
            for attempt, env_seed, rollout in attempts(
                kind, task, args.num_demos, args.seed, args.workers, max_attempts
            ):
                attempted += 1
                if rollout.success:
                    writer.add(rollout, env_seed, attempt)
                    kept += 1
                    frames += len(rollout.actions)
                    if first_demo_at is None:
                        first_demo_at = time.monotonic() - start
                    bar.update(1)
                else:
                    reason = (rollout.failure or "failed").split(":")[0]
                    failures[reason] = failures.get(reason, 0) + 1
                bar.set_postfix(attempted=attempted, kept=kept)
            bar.close()
            if kept < args.num_demos:
                raise UserError(
                    f"only {kept} of {attempted} attempts succeeded (needed {args.num_demos}); failures: {failures}"
                )
            writer.finish()
        finally:
            writer.close()
    elapsed = time.monotonic() - start
    detail = ", ".join(f"{n} {reason}" for reason, n in sorted(failures.items())) or "none"
    # Start-up (imports, building the sims in every worker) is paid once; the steady rate is what scales.
    steady = 60 * (kept - 1) / max(elapsed - first_demo_at, 1e-9) if kept > 1 else float("nan")
    print(
        f"{args.out}: kept {kept} of {attempted} attempted {label} demos ({frames} frames; failures: {detail}) "
        f"in {elapsed:.1f} s with {args.workers} worker(s); first demo after {first_demo_at:.1f} s, "
        f"then {steady:.1f} demos/min"
    )
    return 0
