"""Action-chunk latency at batch 1: our DDIM-10 inference vs LeRobot's built-in diffusion at its DDPM-100.

One chunk = encode both cameras for 2 observation steps + the full denoising loop + extracting the 8
executed actions, i.e. what `select_action` costs once every `n_action_steps` env steps. Same U-Net
settings for both policies (the study's down_dims 128/256/512), robomimic shapes, random weights.

    .venv/bin/python benchmarks/inference.py [--repeats 20] [--compile]

`--compile` adds both DDIM-10 cases with `compile_model=true` (the EMA copy's U-Net and backbones
compiled; the two warm-up rounds pay the compile), to show what torch.compile does at batch 1. `--bf16` adds
both DDIM-10 cases under bf16 autocast, which is how lerobot-eval runs a policy whose `precision=auto` chose
bf16 (LeRobot's `use_amp`: `torch.autocast` on the policy's device); the other cases are fp32, as
`predict_action_chunk` is outside lerobot-eval.
"""

from __future__ import annotations

import argparse
import contextlib
import statistics
import time
from collections.abc import Collection

import torch

from train_step import SHARED, features, machine


def observation() -> dict[str, torch.Tensor]:
    g = torch.Generator().manual_seed(0)
    obs = {key: torch.randn(1, 2, 3, 84, 84, generator=g) for key in features()[0] if "images" in key}
    obs["observation.state"] = torch.randn(1, 2, 9, generator=g)
    return obs


def builtin(**overrides):
    from lerobot.policies.diffusion.configuration_diffusion import DiffusionConfig
    from lerobot.policies.diffusion.modeling_diffusion import DiffusionPolicy

    inputs, outputs = features()
    return DiffusionPolicy(DiffusionConfig(input_features=inputs, output_features=outputs, **{**SHARED, **overrides}))


def ours(encoder: str, **overrides):
    from lerobot_dinov3.policy.configuration_diffusion_dinov3 import DiffusionDinov3Config
    from lerobot_dinov3.policy.modeling_diffusion_dinov3 import DiffusionDinov3Policy

    inputs, outputs = features()
    settings = {**SHARED, "vision_encoder": encoder, "encoder_regime": "scratch", **overrides}
    return DiffusionDinov3Policy(DiffusionDinov3Config(input_features=inputs, output_features=outputs, **settings))


def chunk_latency(policy, obs, bf16: bool = False) -> float:
    policy.reset()
    start = time.perf_counter()
    with torch.autocast("cpu", dtype=torch.bfloat16) if bf16 else contextlib.nullcontext():
        actions = policy.predict_action_chunk(obs)
    elapsed = time.perf_counter() - start
    assert actions.shape == (1, 8, 10) and torch.isfinite(actions).all()
    return elapsed


def interleaved_latencies(cases: dict, repeats: int, bf16_cases: Collection[str] = ()) -> dict[str, list[float]]:
    """Each round times one chunk of every case in turn (after 2 warm-up rounds), so the machine's drift
    hits all cases alike and the ratios hold even when absolute times wander. The cases named in
    `bf16_cases` run under bf16 autocast."""
    obs = observation()
    times: dict[str, list[float]] = {name: [] for name in cases}
    for policy in cases.values():
        policy.eval()
    with torch.inference_mode():
        for round_ in range(repeats + 2):
            for name, policy in cases.items():
                elapsed = chunk_latency(policy, obs, bf16=name in bf16_cases)
                if round_ >= 2:
                    times[name].append(elapsed)
    return times


def read_bandwidth(nbytes: int, repeats: int = 10) -> float:
    """Bytes/s this machine streams when reading a buffer of `nbytes` again and again (what a batch-1 U-Net
    does with its weights at every denoising step)."""
    buffer = torch.ones(nbytes // 4)
    buffer.sum()
    start = time.perf_counter()
    for _ in range(repeats):
        buffer.sum()
    return nbytes * repeats / (time.perf_counter() - start)


def weight_floor(policy, steps: int) -> tuple[float, float, float]:
    """(U-Net weight MB, read GB/s, ms): the time `steps` U-Net evaluations need just to read the weights
    once each; no batch-1 implementation on this machine can beat it without shrinking the weights."""
    nbytes = sum(p.numel() * p.element_size() for p in policy.diffusion.unet.parameters())
    bandwidth = read_bandwidth(nbytes)
    return nbytes / 1e6, bandwidth / 1e9, steps * nbytes / bandwidth * 1e3


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=20)
    parser.add_argument("--compile", action="store_true", help="add compile_model=true DDIM-10 cases")
    parser.add_argument("--bf16", action="store_true", help="add DDIM-10 cases under bf16 autocast, as lerobot-eval")
    args = parser.parse_args()
    torch.manual_seed(0)
    print("machine:", machine())
    cases = {
        "builtin diffusion ResNet-18, DDPM-100 (its default)": builtin(),
        "builtin diffusion ResNet-18, DDIM-10": builtin(noise_scheduler_type="DDIM", num_inference_steps=10),
        "ours ResNet-18, DDPM-100": ours("resnet18"),
        "ours ResNet-18, DDIM-10": ours("resnet18", noise_scheduler_type="DDIM", num_inference_steps=10),
        "ours DINOv3 ViT-S/16, DDIM-10": ours("dinov3_vits16", noise_scheduler_type="DDIM", num_inference_steps=10),
    }
    if args.compile:
        for label, encoder in (("ResNet-18", "resnet18"), ("DINOv3 ViT-S/16", "dinov3_vits16")):
            cases[f"ours {label}, DDIM-10, compile_model"] = ours(
                encoder, noise_scheduler_type="DDIM", num_inference_steps=10, compile_model=True
            )
    bf16_cases = set()
    if args.bf16:
        for label, encoder in (("ResNet-18", "resnet18"), ("DINOv3 ViT-S/16", "dinov3_vits16")):
            name = f"ours {label}, DDIM-10, bf16 autocast"
            cases[name] = ours(encoder, noise_scheduler_type="DDIM", num_inference_steps=10)
            bf16_cases.add(name)
    latencies = interleaved_latencies(cases, args.repeats, bf16_cases)
    results = {name: statistics.median(t) for name, t in latencies.items()}
    reference = results["builtin diffusion ResNet-18, DDPM-100 (its default)"]
    print(f"\nmedian latency of one 8-action chunk at batch 1 ({args.repeats} interleaved rounds)")
    for name, seconds in results.items():
        print(f"  {name:<54s} {seconds * 1000:8.1f} ms   {reference / seconds:5.1f}x faster than built-in DDPM-100")
    megabytes, gigabytes_per_s, floor_ms = weight_floor(cases["ours ResNet-18, DDIM-10"], steps=10)
    print(
        f"\nweight-streaming floor of DDIM-10: U-Net weights {megabytes:.0f} MB (fp32) read at {gigabytes_per_s:.1f} GB/s "
        f"(measured now) x 10 steps = {floor_ms:.1f} ms, before any arithmetic or encoder"
    )


if __name__ == "__main__":
    main()
