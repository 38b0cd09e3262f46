"""The Lift recipe's training step (examples/reproduce.sh), variants against it, in the real `lerobot-train`.

Issue 15 asks the recipe to fit 2 hours on the slower 2-core kind of machine, where training is most of the
time, so what a step costs there decides how many steps fit. This runs the grid's own command for a
study cell (`--config_path` of the committed study config plus the recipe's flags, as `lerobot-dinov3 grid`
passes them) once per variant in interleaved rounds, so the machine's drift falls on every variant alike,
and reads LeRobot's per-step `updt_s + data_s` (`--log_freq=1`) after the first `--warmup` steps. On 2
cores the loader workers' decoding competes with the trainer's threads, so it shows in `updt_s`, not only in
`data_s`: the sum is what a run pays. Each variant is one name and its extra lerobot-train flags:

    .venv/bin/python benchmarks/recipe_step.py DATASET_ROOT --steps 12 --rounds 2 \\
        --variant "torchcodec=--dataset.video_backend=torchcodec" --variant "workers 0=--num_workers=0"

RECIPE follows examples/reproduce.sh's defaults, `encoder_gradient_frames=last` included since 2026-12-22 (the
results file's earlier runs timed the recipe through both steps; that one is now the variant
"all frames=--policy.encoder_gradient_frames=all"). A variant's flags come after RECIPE's, and lerobot-train's
parser (draccus) keeps the last value of a flag given twice.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from lerobot_dinov3.study.write_configs import config_path
from precision_auto import matmul_gflops
from train_loop import STEP_LOG
from train_step import machine

RECIPE = ["--batch_size=32", "--num_workers=2", "--env.action_space=abs", "--policy.device=cpu",
          "--policy.optimizer_lr=5e-4", "--policy.scheduler_warmup_steps=100",
          "--policy.scheduler_name=constant_with_warmup", "--policy.noise_draws_per_observation=2",
          "--policy.encoder_gradient_frames=last"]  # fmt: skip


def run(dataset: Path, encoder: str, out: Path, flags: list[str], steps: int) -> list[tuple[int, float, float]]:
    script = Path(sys.executable).with_name("lerobot-train")
    cmd = [str(script), f"--config_path={config_path('lift', encoder, 'scratch')}", f"--dataset.root={dataset}",
           "--dataset.repo_id=bench/recipe_step", f"--output_dir={out}", f"--steps={steps}",
           f"--save_freq={steps}", "--log_freq=1", *RECIPE, *flags]  # fmt: skip
    env = dict(os.environ, HF_HUB_OFFLINE="1", WANDB_MODE="disabled")
    result = subprocess.run(cmd, capture_output=True, text=True, env=env)
    if result.returncode != 0:
        raise SystemExit(f"lerobot-train failed ({' '.join(flags)}):\n{result.stderr[-3000:]}")
    return [(int(s), float(u), float(d)) for s, u, d in STEP_LOG.findall(result.stdout + result.stderr)]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("dataset", type=Path, help="a converted Lift LeRobotDataset (e.g. a recipe run's)")
    parser.add_argument("--encoder", default="resnet18", choices=["resnet18", "dinov3_vits16"])
    parser.add_argument("--steps", type=int, default=12)
    parser.add_argument("--warmup", type=int, default=3)
    parser.add_argument("--rounds", type=int, default=2)
    parser.add_argument("--variant", action="append", default=[], metavar="NAME=FLAGS",
                        help="a variant: its name, '=', then space-separated lerobot-train flags (repeatable)")  # fmt: skip
    args = parser.parse_args()
    variants = {"recipe": []}
    for spec in args.variant:
        name, sep, flags = spec.partition("=")
        if not sep or not name.strip():
            parser.error(f"--variant {spec!r}: expected NAME=FLAGS")
        variants[name.strip()] = flags.split()
    extra = ["--policy.encoder_input_size=64"] if args.encoder == "dinov3_vits16" else []
    print("machine:", machine())
    print(f"# {time.strftime('%Y-%m-%d %H:%M')}  {args.encoder} scratch, the recipe's step (batch 32, 2 noise "
          f"draws, 2 workers); steps {args.warmup + 1}-{args.steps} timed, {args.rounds} interleaved rounds; "
          f"fp32 1024^2 matmul {matmul_gflops():.0f} GFLOP/s at start")  # fmt: skip
    steps: dict[str, list[float]] = {name: [] for name in variants}
    speed: dict[str, list[float]] = {name: [] for name in variants}
    with tempfile.TemporaryDirectory() as tmp:
        for round_ in range(args.rounds):
            for i, (name, flags) in enumerate(variants.items()):
                gflops = matmul_gflops()  # the machine's speed just before this run: shared machines drift
                rows = run(args.dataset, args.encoder, Path(tmp) / f"r{round_}_{i}", extra + flags, args.steps)
                timed = [u + d for s, u, d in rows if s > args.warmup]
                if not timed:
                    raise SystemExit(f"{name}: no step after the warm-up was logged")
                steps[name] += timed
                speed[name].append(gflops)
                update = statistics.median(u for s, u, _ in rows if s > args.warmup)
                data = statistics.median(d for s, _, d in rows if s > args.warmup)
                print(f"  round {round_ + 1}  {name:<24s} median step {statistics.median(timed):5.2f} s (update "
                      f"{update:5.2f} + data {data:4.2f}; {len(timed)} steps; matmul {gflops:3.0f} GFLOP/s before)",
                      flush=True)  # fmt: skip
    base = statistics.median(steps["recipe"])
    print(f"# fp32 1024^2 matmul {matmul_gflops():.0f} GFLOP/s at end; medians over all rounds:")
    for name, flags in variants.items():
        median = statistics.median(steps[name])
        print(f"  {name:<24s} {median:5.2f} s  {median / base:4.2f}x the recipe  (matmul "
              f"{min(speed[name]):.0f}-{max(speed[name]):.0f} GFLOP/s)   {' '.join(flags)}")  # fmt: skip


if __name__ == "__main__":
    main()
