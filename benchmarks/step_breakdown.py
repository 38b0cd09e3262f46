"""Where the Lift recipe's training step spends its time: encoders with and without autograd, the rest
(U-Net, loss), grad clipping, AdamW, EMA; and which operators the ViT's share is made of.

The recipe (examples/reproduce.sh) fixes how many images and tokens each step pushes through the camera
encoders; whether a cheaper step must come from fewer of them (batch, input size) or from faster kernels
(compiling, fusing, attention kernels) depends on what the step is made of. This times each part of one
step of the recipe's policy (scratch, `encoder_gradient_frames=last`, 2 noise draws, EMA, fused AdamW;
DINOv3-S at 64 px) on the synthetic robomimic batch of train_step.py, at each `--batch`, in one process,
medians over `--repeats`; "rest" is forward+backward minus the two encoder parts. With `--profile` it also
prints the ViT's top operators by self time for one camera's forward+backward.

    .venv/bin/python benchmarks/step_breakdown.py [--encoder dinov3_vits16] [--batch 32 16] [--profile]
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

import torch

from train_step import CAMERAS, batch, machine, our_policy, save_random_pretrained


def median_time(fn, repeats: int) -> float:
    fn()  # warm-up: allocator, oneDNN kernel choice
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def breakdown(encoder: str, pretrained: dict[str, Path], batch_size: int, repeats: int) -> dict[str, float]:
    overrides = {"noise_draws_per_observation": 2, "encoder_gradient_frames": "last", "use_ema": True}
    if encoder == "dinov3_vits16":
        overrides["encoder_input_size"] = 64
    policy = our_policy(encoder, "scratch", pretrained, **overrides)
    policy.train()
    optimizer = torch.optim.AdamW(policy.get_optim_params(), lr=1e-4, weight_decay=1e-6, fused=True)
    data = batch(size=batch_size)
    encoders = policy.diffusion.camera_encoders()
    newest = [data[key][:, -1] for key in CAMERAS]

    def forward_backward():
        loss, _ = policy.forward(data)
        loss.backward()

    def step():
        forward_backward()
        torch.nn.utils.clip_grad_norm_(policy.parameters(), 10.0)
        optimizer.step()
        optimizer.zero_grad()
        policy.update()

    def encoders_with_autograd():
        sum(enc(images).sum() for enc, images in zip(encoders, newest, strict=True)).backward()
        policy.zero_grad()

    @torch.no_grad()
    def encoders_without_autograd():
        for enc, images in zip(encoders, newest, strict=True):
            enc(images)

    times = {"step": median_time(step, repeats)}
    times["forward+backward"] = median_time(lambda: (forward_backward(), policy.zero_grad()), repeats)
    times["encoders, newest step, forward+backward"] = median_time(encoders_with_autograd, repeats)
    times["encoders, earlier step, forward only"] = median_time(encoders_without_autograd, repeats)
    forward_backward()  # the gradients the three update parts act on
    times["clip_grad_norm"] = median_time(lambda: torch.nn.utils.clip_grad_norm_(policy.parameters(), 10.0), repeats)
    times["AdamW (fused)"] = median_time(optimizer.step, repeats)
    times["EMA update"] = median_time(policy.update, repeats)
    encoder_part = times["encoders, newest step, forward+backward"] + times["encoders, earlier step, forward only"]
    times["rest of forward+backward (U-Net, loss)"] = times["forward+backward"] - encoder_part
    return times


def profile_vit(pretrained: dict[str, Path], batch_size: int) -> None:
    from torch.profiler import ProfilerActivity, profile

    policy = our_policy("dinov3_vits16", "scratch", pretrained, encoder_input_size=64)
    policy.train()
    images = batch(size=batch_size)[CAMERAS[0]][:, -1]
    encoder = policy.diffusion.camera_encoders()[0]

    def forward_backward():
        encoder(images).sum().backward()
        policy.zero_grad()

    forward_backward()
    with profile(activities=[ProfilerActivity.CPU]) as prof:
        for _ in range(3):
            forward_backward()
    print(f"\nDINOv3-S, one camera, {batch_size} images at 64 px, forward+backward x 3: top operators by self time")
    print(prof.key_averages().table(sort_by="self_cpu_time_total", row_limit=12))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--encoder", default="dinov3_vits16", choices=["resnet18", "dinov3_vits16"])
    parser.add_argument("--batch", type=int, nargs="+", default=[32, 16])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--profile", action="store_true", help="also profile the ViT's operators")
    args = parser.parse_args()
    torch.manual_seed(0)
    print("machine:", machine())
    with tempfile.TemporaryDirectory() as tmp:
        pretrained = save_random_pretrained(Path(tmp))
        for batch_size in args.batch:
            times = breakdown(args.encoder, pretrained, batch_size, args.repeats)
            print(f"\n{args.encoder} scratch, the recipe's step at batch {batch_size} "
                  f"(2 noise draws, encoder_gradient_frames=last), medians of {args.repeats}")  # fmt: skip
            for name, seconds in times.items():
                share = "" if name == "step" else f"  {seconds / times['step']:4.0%} of the step"
                print(f"  {name:<42s} {seconds:6.3f} s{share}")
        if args.profile and args.encoder == "dinov3_vits16":
            profile_vit(pretrained, args.batch[0])


if __name__ == "__main__":
    main()
