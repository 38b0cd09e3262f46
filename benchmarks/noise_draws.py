"""What `--policy.noise_draws_per_observation=K` costs per training step, and where a step's time goes.

A scratch step is dominated by the camera encoders (two 76 px crops x 2 observation steps per window); the
U-Net sees only (B, 16, 10) action chunks. K draws repeat the chunks, not the images, so the extra cost is
the U-Net's share times K-1. This times the full step (forward, backward, clip, AdamW, EMA) of
`diffusion_dinov3` for K = 1, 2, 4 per encoder at the recipe's batch 32, in interleaved rounds in one
process, plus the U-Net's own forward+backward at B and 4B, in the precision `auto` picks on this machine
(and fp32 where that differs).

    .venv/bin/python benchmarks/noise_draws.py [--rounds 3] [--batch 32]
"""

from __future__ import annotations

import argparse
import contextlib
import statistics
import tempfile
import time
from pathlib import Path

import torch

import train_step
from train_step import Case, machine, our_policy, save_random_pretrained

DRAWS = (1, 2, 4)


def unet_step(model, batch: int, bf16: bool) -> float:
    """Forward+backward of the U-Net alone on `batch` noisy chunks with random conditioning."""
    # Each residual block's FiLM input is the diffusion-step embedding followed by the global conditioning.
    global_dim = model.unet.down_modules[0][0].cond_encoder[1].in_features - model.config.diffusion_step_embed_dim
    start = time.perf_counter()
    autocast = torch.autocast("cpu", dtype=torch.bfloat16) if bf16 else contextlib.nullcontext()
    with autocast:
        out = model.unet(torch.randn(batch, 16, 10), torch.randint(0, 100, (batch,)),
                         global_cond=torch.randn(batch, global_dim))  # fmt: skip
    out.float().pow(2).mean().backward()
    return time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--batch", type=int, default=32)
    args = parser.parse_args()
    from lerobot_dinov3.policy.precision import choose_precision

    train_step.BATCH = args.batch
    auto_bf16 = choose_precision("auto", "cpu").use_amp
    precisions = [auto_bf16] + ([False] if auto_bf16 else [])
    torch.manual_seed(0)
    print("machine:", machine())
    with tempfile.TemporaryDirectory() as tmp:
        pretrained = save_random_pretrained(Path(tmp))
        cases = []
        for bf16 in precisions:
            for encoder in ("resnet18", "dinov3_vits16"):
                for draws in DRAWS:
                    tag = "bf16" if bf16 else "fp32"
                    cases.append(Case(f"{encoder} scratch, K={draws} [{tag}]",
                                      lambda e=encoder, k=draws: our_policy(e, "scratch", pretrained, use_ema=True,
                                                                            noise_draws_per_observation=k),
                                      bf16, fused=True))  # fmt: skip
        data = train_step.batch()
        unet = {}
        for case in cases:
            case.first = case.step(data)
        for _ in range(args.rounds):
            for case in cases:
                case.times.append(case.step(data))
                if "K=1 " in case.name:
                    for scale in (1, 4):
                        unet.setdefault((case.name, scale), []).append(
                            unet_step(case.policy.diffusion, args.batch * scale, case.bf16)
                        )
    print(f"\nmedian seconds per training step (batch {args.batch}, {args.rounds} interleaved rounds)")
    medians = {case.name: statistics.median(case.times) for case in cases}
    for case in cases:
        base = medians[case.name.replace(case.name.split(", ")[1].split(" ")[0], "K=1")]
        print(f"  {case.name:<36s} {medians[case.name]:6.3f} s  {medians[case.name] / base:5.2f}x K=1")
    print("\nthe U-Net alone (forward+backward), median seconds")
    for (name, scale), times in unet.items():
        share = statistics.median(times) / medians[name]
        print(
            f"  {name.split(',')[0] + ' ' + name.split(' ')[-1]:<28s} batch {args.batch * scale:4d}: "
            f"{statistics.median(times):6.3f} s ({share:.0%} of the K=1 step)"
        )


if __name__ == "__main__":
    main()
