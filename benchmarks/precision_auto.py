"""`--policy.precision=auto` in the real `lerobot-train` loop: the automatic choice against explicit fp32 and bf16.

Issue 14 asks that, with no precision flag, training runs in fp32 on a CPU without native bf16 at the speed
of an explicit fp32 run (within 10%), and in bf16 where the committed benchmarks show bf16 is faster.
This runs the real console script three times per case in interleaved rounds (auto, fp32, bf16), reads
LeRobot's own per-step `updt_s` + `data_s` (`--log_freq=1`), and reads which precision `auto` chose from
the policy's start-up log line. Cases: ResNet-18 scratch at batch 16 (the `make demo` and recipe encoder)
and DINOv3-S scratch at batch 16; `--encoders "dinov3_vits16 frozen"` adds the frozen regime, whose first
epoch fills the feature cache (the backbone runs on every image once, without gradients) and whose later
epochs train the U-Net and heads on cached features: it trains for two epochs and reports each apart, with
the two-epoch total (the small dataset sets its epoch's length; a real one has more frames per epoch, not a
different mix within one).

Where the CPU has native bf16, `ONEDNN_MAX_CPU_ISA=AVX2` caps oneDNN to AVX2 kernels, which is how an AMX
machine can show what emulated bf16 costs; the header then says so. It is not an AVX2-only CPU: ATen's
kernels (ATEN_CPU_CAPABILITY=avx2) and MKL's fp32 matmuls, which the ViT's linear layers use
(MKL_ENABLE_INSTRUCTIONS=AVX2), have caps of their own, and its caches and clocks still differ.

    .venv/bin/python benchmarks/precision_auto.py outputs/demo/datasets/lift [--steps 8 --warmup 3]
"""

from __future__ import annotations

import argparse
import json
import os
import re
import statistics
import tempfile
import time
from pathlib import Path

import torch

from encoder_flops import matmul_peak
from lerobot_dinov3.policy.configuration_diffusion_dinov3 import DiffusionDinov3Config
from train_loop import train
from train_step import machine, save_random_pretrained

ENCODERS = {
    "resnet18 scratch": ["--policy.vision_encoder=resnet18", "--policy.encoder_regime=scratch"],
    "dinov3_vits16 scratch": ["--policy.vision_encoder=dinov3_vits16", "--policy.encoder_regime=scratch"],
    "dinov3_vits16 frozen": ["--policy.vision_encoder=dinov3_vits16", "--policy.encoder_regime=frozen"],
}
FROZEN_EPOCHS = 2
PRECISIONS = {"auto (no flag)": [], "fp32": ["--policy.precision=fp32"], "bf16": ["--policy.precision=bf16"]}
CHOICE = re.compile(r"diffusion_dinov3 precision: (.*)")


def matmul_gflops() -> float:
    """fp32 1024^2 matmul throughput of this process (the threads lerobot-train will use): the yardstick for
    comparing a step time with another machine's, since a shared machine's speed drifts between runs."""
    return matmul_peak(torch.float32, repeats=20, side=1024) / 1e9


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("dataset", type=Path)
    parser.add_argument("--steps", type=int, default=8)
    parser.add_argument("--warmup", type=int, default=3)
    parser.add_argument("--batch-size", type=int, default=16)
    parser.add_argument("--rounds", type=int, default=2)
    parser.add_argument("--encoders", default=",".join(ENCODERS))
    parser.add_argument("--skip-bf16", action="store_true", help="leave out forced bf16 (slow where emulated)")
    parser.add_argument("--train-arg", action="append", default=[], metavar="FLAG",
                        help="one more lerobot-train flag for every run (repeatable), e.g. a variant of the recipe")  # fmt: skip
    args = parser.parse_args()
    print("machine:", machine())
    cap = os.environ.get("ONEDNN_MAX_CPU_ISA")
    if cap:
        print(
            f"# oneDNN capped at {cap} (ONEDNN_MAX_CPU_ISA), ATEN_CPU_CAPABILITY="
            f"{os.environ.get('ATEN_CPU_CAPABILITY', 'unset')}, MKL_ENABLE_INSTRUCTIONS="
            f"{os.environ.get('MKL_ENABLE_INSTRUCTIONS', 'unset')}: not a real AVX2-only CPU"
        )
    print(f"# {time.strftime('%Y-%m-%d %H:%M')}  dataset {args.dataset}, batch {args.batch_size}, num_workers 2, "
          f"steps {args.warmup + 1}-{args.steps} timed (frozen: {FROZEN_EPOCHS} whole epochs), {args.rounds} interleaved rounds; "
          f"extra flags: {' '.join(args.train_arg) or 'none'}; load average at start: {os.getloadavg()[0]:.2f}; "
          f"1024^2 fp32 matmul peak {matmul_gflops():.0f} GFLOP/s")  # fmt: skip
    precisions = {k: v for k, v in PRECISIONS.items() if not (args.skip_bf16 and k == "bf16")}
    info = json.loads((args.dataset / "meta" / "info.json").read_text())
    # LeRobot's episode-aware sampler leaves out each episode's last frames (the policy's drop_n_last_frames).
    sampled = info["total_frames"] - DiffusionDinov3Config.drop_n_last_frames * info["total_episodes"]
    epoch = -(-sampled // args.batch_size)  # steps per epoch, a short last batch included
    with tempfile.TemporaryDirectory() as tmp:
        pretrained = save_random_pretrained(Path(tmp))["dinov3_vits16"]
        for encoder in args.encoders.split(","):
            frozen = encoder.endswith(" frozen")
            run_steps = FROZEN_EPOCHS * epoch if frozen else args.steps
            steps: dict[str, list[float]] = {name: [] for name in precisions}
            epochs: dict[str, list[list[float]]] = {name: [] for name in precisions}  # per run: [fill, cached] sums
            chosen = {}
            for round_ in range(args.rounds):
                for name, flags in precisions.items():
                    out = Path(tmp) / f"{re.sub(r'\W+', '_', encoder + name)}_{round_}"
                    options = ENCODERS[encoder] + flags + args.train_arg
                    rows, _, log = train(args.dataset, pretrained, out, options, 2, run_steps, args.batch_size)
                    chosen[name] = CHOICE.search(log).group(1) if CHOICE.search(log) else "(not logged)"
                    if frozen:  # the first epoch's warm-up steps stay in: a run pays for them too
                        epochs[name].append([sum(u + d for s, u, d in rows if (s > epoch) == later)
                                             for later in (False, True)])  # fmt: skip
                        steps[name] += [u + d for s, u, d in rows if s > epoch]
                    else:
                        steps[name] += [u + d for s, u, d in rows if s > args.warmup]
            print(f"\n{encoder}:" + (f" {FROZEN_EPOCHS} epochs of {epoch} steps" if frozen else ""))
            medians = {name: statistics.median(times) for name, times in steps.items()}
            for name, median in medians.items():
                line = f"  {name:<15s} {median:6.2f} s/step (update + data)"
                if frozen:
                    fill, cached = (statistics.median(run[i] for run in epochs[name]) for i in (0, 1))
                    line = (f"  {name:<15s} cache-filling epoch {fill:6.1f} s, cached epoch {cached:6.1f} s "
                            f"(median step {median:.2f} s), both {fill + cached:6.1f} s")  # fmt: skip
                print(f"{line}   {chosen[name]}")
            if frozen:  # the ratios below compare whole two-epoch runs
                medians = {name: statistics.median(sum(run) for run in runs) for name, runs in epochs.items()}
            fp32 = medians["fp32"]
            line = f"  auto / fp32 = {medians['auto (no flag)'] / fp32:.2f}"
            if "bf16" in medians:
                line += f", auto / bf16 = {medians['auto (no flag)'] / medians['bf16']:.2f}, bf16 / fp32 = {medians['bf16'] / fp32:.2f}"
            print(line)
    print(f"# load average at end: {os.getloadavg()[0]:.2f}; 1024^2 fp32 matmul peak {matmul_gflops():.0f} GFLOP/s")


if __name__ == "__main__":
    main()
