"""The real `lerobot-train` loop, data loading included: DINOv3-S finetune with every option on vs plain fp32.

`train_step.py` times the step alone on a batch already in memory; issue P1 asks for the step *with* data
loading, and P4 for data loading's share of it. This runs the real console script on a LeRobotDataset
with robomimic shapes (e.g. `make demo`'s Lift dataset) at batch 64, once per case, and reads LeRobot's
own per-step accounting from its log (`--log_freq=1`): `data_s` is the time the loop waits for the next
batch (worker prefetch hides what it can), `updt_s` the update itself, which on 2 cores also pays for the
CPU time the loader workers take. A step is their sum. The first `--warmup` steps (torch.compile's
compile, oneDNN kernel selection, worker start-up) are left out; only full batches are timed, because a
short last batch would compile a second graph.

Cases: plain fp32 (no autocast, no compile, LeRobot's AdamW, no EMA; the naive step of issue P1),
and every option on (bf16, compile_model, fused AdamW, EMA) with `--num_workers` 0 and 2: a benchmark for
CPUs with native bf16 (on others bf16 is emulated, see precision_auto.py). Random
DINOv3-S weights are saved and loaded through `--policy.pretrained_encoder`, as real ones would be.

    .venv/bin/python benchmarks/train_loop.py outputs/demo/datasets/lift [--steps 10 --warmup 3]  (~10 min)
"""

from __future__ import annotations

import argparse
import json
import os
import re
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from train_step import machine, save_random_pretrained

PLAIN = ["--policy.encoder_regime=finetune", "--policy.precision=fp32", "--policy.compile_model=false",
         "--policy.optimizer_fused=false", "--policy.use_ema=false"]  # fmt: skip
EVERY_OPTION = ["--policy.encoder_regime=finetune", "--policy.precision=bf16", "--policy.compile_model=true",
                "--policy.optimizer_fused=true", "--policy.use_ema=true"]  # fmt: skip
# Frozen: the feature cache is filled during the first epoch, so only later epochs are timed. No bf16 and
# no compile there: they buy the small U-Net nothing (train_step.txt), and compile would recompile for the
# short last batch of every epoch before its graph goes dynamic.
FROZEN = ["--policy.encoder_regime=frozen", "--policy.precision=fp32", "--policy.compile_model=false",
          "--policy.optimizer_fused=true", "--policy.use_ema=true"]  # fmt: skip
# (options, num_workers, timed from the second epoch?) in run order; plain fp32 runs first and last, so
# the machine's drift over the ~12 minutes shows and the baseline is their mean.
CASES = {
    "plain fp32, num_workers=0": (PLAIN, 0, False),
    "every option on, num_workers=0": (EVERY_OPTION, 0, False),
    "every option on, num_workers=2": (EVERY_OPTION, 2, False),
    "frozen, cache + EMA + fused, workers=2": (FROZEN, 2, True),
    "plain fp32, num_workers=0 (again)": (PLAIN, 0, False),
}
STEP_LOG = re.compile(r"\bstep:(\d+)\b.*?\bupdt_s:([\d.]+).*?\bdata_s:([\d.]+)")


def train(dataset: Path, pretrained: Path, out: Path, options: list[str], workers: int, steps: int,
          batch_size: int) -> tuple[list[tuple[int, float, float]], float, str]:  # fmt: skip
    """Run lerobot-train; return (step, updt_s, data_s) per logged step, the wall time and the log."""
    script = Path(sys.executable).with_name("lerobot-train")
    cmd = [str(script), "--policy.type=diffusion_dinov3",
           f"--policy.pretrained_encoder={pretrained}", "--policy.push_to_hub=false", "--policy.device=cpu",
           "--dataset.repo_id=bench/train_loop", f"--dataset.root={dataset}", f"--batch_size={batch_size}",
           f"--steps={steps}", f"--save_freq={steps}", "--log_freq=1", f"--num_workers={workers}",
           "--wandb.enable=false", f"--output_dir={out}", *options]  # fmt: skip
    env = dict(os.environ, HF_HUB_OFFLINE="1", WANDB_MODE="disabled", TOKENIZERS_PARALLELISM="false")
    start = time.perf_counter()
    result = subprocess.run(cmd, capture_output=True, text=True, env=env)
    wall = time.perf_counter() - start
    if result.returncode != 0:
        raise SystemExit(f"lerobot-train failed ({' '.join(options)}):\n{result.stderr[-3000:]}")
    log = result.stdout + result.stderr
    rows = [(int(s), float(u), float(d)) for s, u, d in STEP_LOG.findall(log)]
    return rows, wall, log


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("dataset", type=Path, help="LeRobotDataset root with robomimic shapes (two 84x84 cameras)")
    parser.add_argument("--steps", type=int, default=10)
    parser.add_argument("--warmup", type=int, default=3, help="finetune steps left out (frozen: its first epoch)")
    parser.add_argument("--batch-size", type=int, default=64)
    args = parser.parse_args()
    frames = json.loads((args.dataset / "meta" / "info.json").read_text())["total_frames"]
    if args.steps * args.batch_size > frames:
        raise SystemExit(f"{args.dataset}: {frames} frames hold fewer than --steps {args.steps} full batches of "
                         f"{args.batch_size}; lower --steps")  # fmt: skip
    print("machine:", machine())
    print(
        f"# {time.strftime('%Y-%m-%d %H:%M')}  dataset {args.dataset} ({frames} frames), batch {args.batch_size}, "
        f"steps {args.warmup + 1}-{args.steps} timed; load average at start: {os.getloadavg()[0]:.2f}"
    )
    medians = {}
    with tempfile.TemporaryDirectory() as tmp:
        pretrained = save_random_pretrained(Path(tmp))["dinov3_vits16"]
        for name, (options, workers, later_epochs) in CASES.items():
            epoch = -(-frames // args.batch_size)  # steps per epoch, a short last batch included
            steps, skip = (3 * epoch, epoch + 1) if later_epochs else (args.steps, args.warmup)
            rows, wall, _ = train(args.dataset, pretrained, Path(tmp) / re.sub(r"\W+", "_", name), options, workers,
                               steps, args.batch_size)  # fmt: skip
            timed = [(u, d) for s, u, d in rows if s > skip]
            if not timed:
                raise SystemExit(f"{name}: no step after the warm-up was logged")
            update, data = statistics.median(u for u, _ in timed), statistics.median(d for _, d in timed)
            medians[name] = (update, data)
            first = " + ".join(f"{u + d:.1f}" for s, u, d in rows if s <= min(skip, 3))
            print(f"  {name:<38s} step {update + data:6.2f} s = update {update:5.2f} + data {data:5.2f} s "
                  f"(data {data / (update + data):4.0%}; steps {skip + 1}-{steps});  first steps {first} s; "
                  f"whole run {wall:.0f} s")  # fmt: skip
    plain = statistics.mean(update for name, (update, _) in medians.items() if name.startswith("plain"))
    finetune = {name: sum(m) for name, m in medians.items() if name.startswith("every option")}
    print(f"\nagainst the plain fp32 update alone (mean of the two plain runs: {plain:.2f} s; issue P1's naive step):")
    for name, step in finetune.items():
        print(f"  {name:<38s} {step / plain:.2f}x with data loading, {medians[name][0] / plain:.2f}x update alone")
    frozen = sum(medians["frozen, cache + EMA + fused, workers=2"])
    best = min(finetune.values())
    print(
        f"  frozen vs the fastest finetune loop: {best / frozen:.1f}x faster per step ({frozen:.2f} vs {best:.2f} s);"
        f" vs plain fp32 finetune: {plain / frozen:.1f}x"
    )
    print(f"# load average at end: {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
