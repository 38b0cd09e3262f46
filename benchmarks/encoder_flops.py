"""Encoder forward throughput against this machine's measured matmul peak (issue P6).

In one run: the peak of a 2048^3 matmul in fp32 and in bf16 (AMX), then each encoder's forward over one
robomimic training batch (64 samples x 2 obs steps x 2 cameras = 256 crops of 76x76) without gradients,
in fp32 and under bf16 autocast, eager and (with --compile) with the backbone torch.compile'd the way
`compile_model=true` compiles it, eager and compiled timed in interleaved rounds. FLOPs are counted by
torch.utils.flop_counter (matmuls, convolutions and attention; elementwise work is not counted, so the
fraction of peak is the fraction of the matmul engine the encoder keeps busy).

`--frozen-compile` instead compiles the backbone the way compile_model compiles a *frozen* one (with
inductor's freezing: weights folded in as pre-packed constants) and times the forward only. One compiled
variant per process: dynamo keys its graphs on the forward's code, so two differently compiled copies of
the same module in one process could share a graph.

    .venv/bin/python benchmarks/encoder_flops.py [--repeats 5] [--compile | --frozen-compile]
"""

from __future__ import annotations

import argparse
import contextlib
import copy
import time

import torch
from torch.utils.flop_counter import FlopCounterMode

from lerobot_dinov3.policy.compiled_modules import frozen_weights_compilation, tag_compile_caches
from train_step import features, machine

IMAGES, SIDE = 256, 76


def best_seconds(fn, repeats: int) -> float:
    return best_interleaved([fn], repeats)[0]


def best_interleaved(fns, repeats: int) -> list[float]:
    """Best time of each function over `repeats` rounds that run them in turn, so that this machine's
    drift hits every function alike."""
    for fn in fns:
        fn()  # warm-up: oneDNN kernel selection, allocator, torch.compile
    times = [[] for _ in fns]
    for _ in range(repeats):
        for fn, own in zip(fns, times, strict=True):
            start = time.perf_counter()
            fn()
            own.append(time.perf_counter() - start)
    return [min(own) for own in times]


def matmul_peak(dtype: torch.dtype, repeats: int, side: int = 2048) -> float:
    a, b = torch.randn(side, side, dtype=dtype), torch.randn(side, side, dtype=dtype)
    return 2 * side**3 / best_seconds(lambda: a @ b, repeats)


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
    compiled = parser.add_mutually_exclusive_group()
    compiled.add_argument("--compile", action="store_true", help="also time the backbones torch.compile'd")
    compiled.add_argument("--frozen-compile", action="store_true",
                          help="also time them compiled as compile_model compiles a frozen backbone (inductor "
                               "freezing; forward only, since a frozen backbone never runs backward)")  # fmt: skip
    args = parser.parse_args()
    import torch._dynamo

    # Each precision x layout x pass is a new graph; past dynamo's default limit (8) it would run eager.
    torch._dynamo.config.recompile_limit = 64
    if args.compile or args.frozen_compile:
        tag_compile_caches()  # as compile_model=true does: cached graphs keyed by this CPU's vector ISA
    torch.manual_seed(0)
    print("machine:", machine())
    peak = {"fp32": matmul_peak(torch.float32, args.repeats), "bf16": matmul_peak(torch.bfloat16, args.repeats)}
    print(f"2048^3 matmul peak: fp32 {peak['fp32'] / 1e9:.0f} GFLOP/s, bf16 {peak['bf16'] / 1e9:.0f} GFLOP/s")
    images = torch.rand(IMAGES, 3, SIDE, SIDE)
    print(f"\nencoder, {IMAGES} images of {SIDE}x{SIDE} (best of {args.repeats}); ResNet NHWC = "
          "`encoder_channels_last` (inputs only, as the policy runs it; it acts under bf16 only)")  # fmt: skip
    for name, module in encoders():
        with FlopCounterMode(display=False) as counter, torch.no_grad():
            module.backbone_features(images)
        flops = counter.get_total_flops()
        layouts = (False, True) if name == "resnet18" else (None,)
        variants = {"eager": module}
        if args.compile or args.frozen_compile:  # as compile_model=true compiles it: the backbone, in place
            variants["compiled"] = copy.deepcopy(module)
            variants["compiled"].pretrained_module.compile()
        for precision in ("fp32", "bf16"):
            for nhwc in layouts:
                for variant in variants.values():
                    if nhwc is not None:
                        variant.channels_last = nhwc
                passes = (("forward", False), ("forward+backward", True))
                for label, backward in passes[:1] if args.frozen_compile else passes:
                    # frozen: both variants run under the freezing patch, as a frozen backbone does; it only
                    # changes what dynamo traces, so the eager one is unaffected.
                    runs = [lambda v=v, p=precision, b=backward: _run(v.backbone_features, images, p, b, args.frozen_compile)
                            for v in variants.values()]  # fmt: skip
                    for kind, seconds in zip(variants, best_interleaved(runs, args.repeats), strict=True):
                        work = flops * (3 if backward else 1)  # backward ~ 2x the forward's matmuls
                        layout = "" if nhwc is None else (" NHWC" if nhwc else " NCHW")
                        print(f"  {name:14s} {kind:8s} {precision}{layout:5s} "
                              f"{label:16s} {seconds * 1e3:7.0f} ms  {work / seconds / 1e9:6.0f} GFLOP/s = "
                              f"{100 * work / seconds / peak[precision]:3.0f}% of the {precision} peak",
                              flush=True)  # fmt: skip
        print(f"  ({name}: {flops / IMAGES / 1e9:.2f} GFLOP/image forward)")


def _run(forward, images: torch.Tensor, precision: str, backward: bool, frozen: bool = False) -> None:
    autocast = torch.autocast("cpu", dtype=torch.bfloat16) if precision == "bf16" else contextlib.nullcontext()
    if not backward:
        # frozen: as CameraEncoder calls a compiled frozen backbone
        with torch.no_grad(), autocast, frozen_weights_compilation() if frozen else contextlib.nullcontext():
            forward(images)
        return
    with autocast:
        out = forward(images)
    out.float().sum().backward()


if __name__ == "__main__":
    main()
