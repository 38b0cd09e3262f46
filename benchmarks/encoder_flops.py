"""Encoder forward throughput against this machine's measured matmul peak (issue P6).

In one run: the peak of a 2048^3 matmul in fp32 and in bf16 (AMX), then each encoder's forward over one
robomimic training batch (64 samples x 2 obs steps x 2 cameras = 256 crops of 76x76) without gradients,
in fp32 and under bf16 autocast, eager and (with --compile) torch.compile'd. FLOPs are counted by
torch.utils.flop_counter (matmuls, convolutions and attention; elementwise work is not counted, so the
fraction of peak is the fraction of the matmul engine the encoder keeps busy).

    .venv/bin/python benchmarks/encoder_flops.py [--repeats 5] [--compile]
"""

from __future__ import annotations

import argparse
import contextlib
import time

import torch
from torch.utils.flop_counter import FlopCounterMode

from train_step import features, machine

IMAGES, SIDE = 256, 76


def best_seconds(fn, repeats: int) -> float:
    fn()  # warm-up: oneDNN kernel selection, allocator
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return min(times)


def matmul_peak(dtype: torch.dtype, repeats: int) -> float:
    a, b = torch.randn(2048, 2048, dtype=dtype), torch.randn(2048, 2048, dtype=dtype)
    return 2 * 2048**3 / best_seconds(lambda: a @ b, repeats)


def encoders():
    from lerobot_dinov3.policy.configuration_diffusion_dinov3 import DiffusionDinov3Config
    from lerobot_dinov3.policy.vision_encoders import make_camera_encoders

    inputs, outputs = features()
    for name in ("dinov3_vits16", "resnet18"):
        config = DiffusionDinov3Config(input_features=inputs, output_features=outputs, device="cpu",
                                       vision_encoder=name, encoder_regime="scratch", crop_shape=(SIDE, SIDE))  # fmt: skip
        encoder = make_camera_encoders(config, 1, load_weights=False)[0].eval()
        yield name, encoder.features


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--compile", action="store_true", help="also time torch.compile'd forwards")
    args = parser.parse_args()
    torch.manual_seed(0)
    print("machine:", machine())
    peak = {"fp32": matmul_peak(torch.float32, args.repeats), "bf16": matmul_peak(torch.bfloat16, args.repeats)}
    print(f"2048^3 matmul peak: fp32 {peak['fp32'] / 1e9:.0f} GFLOP/s, bf16 {peak['bf16'] / 1e9:.0f} GFLOP/s")
    images = torch.rand(IMAGES, 3, SIDE, SIDE)
    print(f"\nencoder forward, {IMAGES} images of {SIDE}x{SIDE}, no grad (best of {args.repeats})")
    for name, module in encoders():
        with FlopCounterMode(display=False) as counter, torch.no_grad():
            module.backbone_features(images)
        flops = counter.get_total_flops()
        variants = [("eager", module.backbone_features)]
        if args.compile:
            variants.append(("compiled", torch.compile(module.backbone_features)))
        for label, forward in variants:
            for precision in ("fp32", "bf16"):
                autocast = (torch.autocast("cpu", dtype=torch.bfloat16) if precision == "bf16"
                            else contextlib.nullcontext())  # fmt: skip
                layouts = [("", images)]
                if name == "resnet18":
                    layouts.append((" channels_last", images.contiguous(memory_format=torch.channels_last)))
                for layout, x in layouts:
                    if layout:
                        module.to(memory_format=torch.channels_last)

                    def run(x=x, forward=forward, autocast=autocast):
                        with torch.no_grad(), autocast:
                            forward(x)

                    start = time.perf_counter()
                    seconds = best_seconds(run, args.repeats)
                    rate = flops / seconds
                    print(f"  {name:14s} {label:8s} {precision}{layout:14s} {seconds * 1e3:7.0f} ms  "
                          f"{rate / 1e9:6.0f} GFLOP/s = {100 * rate / peak[precision]:3.0f}% of the {precision} peak"
                          f"  ({flops / IMAGES / 1e9:.2f} GFLOP/image; incl. warm-up {time.perf_counter() - start:.0f} s)",
                          flush=True)  # fmt: skip
                    module.to(memory_format=torch.contiguous_format)


if __name__ == "__main__":
    main()
