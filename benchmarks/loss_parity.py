"""Do the fast training options learn as well as the plain fp32 path? Short runs per regime, same data.

For each DINOv3 ViT-S/16 regime, train from the same initial weights on the same real batches (a converted
robomimic dataset, pre-loaded so data loading plays no part) with
- plain: fp32, plain AdamW, the frozen backbone re-run on every step (no feature cache);
- fast: bf16 autocast, fused AdamW, and for `frozen` the per-frame feature cache (our defaults), and with
  `--compile` also `compile_model=true` (its s/step then includes the compile time);
each with 2 seeds (diffusion noise, timesteps and crops), and compare the mean training loss over the
last quarter of the run. The seed-to-seed spread of the plain path is the noise the fast path is judged
against. The "pretrained" backbone is randomly initialised (no weights can be downloaded here) and loaded
through the same `from_pretrained` path as real weights.

    .venv/bin/python benchmarks/loss_parity.py outputs/demo/datasets/lift [--steps 60] [--batch-size 8] [--compile]
"""

from __future__ import annotations

import argparse
import contextlib
import copy
import statistics
import tempfile
import time
from pathlib import Path

import torch

from train_step import machine, save_random_pretrained


def load_batches(root: Path, meta, config, count: int, batch_size: int) -> list[dict]:
    from lerobot.datasets.factory import resolve_delta_timestamps
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    dataset = LeRobotDataset("bench/data", root=root, delta_timestamps=resolve_delta_timestamps(config, meta))
    loader = torch.utils.data.DataLoader(dataset, batch_size=batch_size, shuffle=True,
                                         generator=torch.Generator().manual_seed(0))  # fmt: skip
    batches = []
    for batch in loader:
        batches.append(batch)
        if len(batches) == count:
            break
    return batches


def make_policy(meta, regime: str, pretrained: Path, fast: bool, compile_model: bool = False):
    from lerobot.utils.feature_utils import dataset_to_policy_features

    from lerobot_dinov3.policy.configuration_diffusion_dinov3 import DiffusionDinov3Config
    from lerobot_dinov3.policy.modeling_diffusion_dinov3 import DiffusionDinov3Policy
    from lerobot_dinov3.policy.processor_diffusion_dinov3 import make_diffusion_dinov3_pre_post_processors

    features = dataset_to_policy_features(meta.features)
    outputs = {key: ft for key, ft in features.items() if key == "action"}
    inputs = {key: ft for key, ft in features.items() if key.startswith("observation.")}
    config = DiffusionDinov3Config(
        input_features=inputs, output_features=outputs, device="cpu", vision_encoder="dinov3_vits16",
        encoder_regime=regime, pretrained_encoder=str(pretrained), use_ema=False,
        frozen_feature_cache=fast, optimizer_fused=fast, compile_model=fast and compile_model,
    )  # fmt: skip
    policy = DiffusionDinov3Policy(config)
    preprocess, _ = make_diffusion_dinov3_pre_post_processors(config, dataset_stats=meta.stats)
    return policy, preprocess


def train(policy, preprocess, batches: list[dict], steps: int, seed: int, fast: bool) -> tuple[list[float], float]:
    preset = policy.config.get_optimizer_preset()
    optimizer = preset.build(policy.get_optim_params())
    torch.manual_seed(seed)
    losses, start = [], time.perf_counter()
    policy.train()
    for step in range(steps):
        batch = preprocess(copy.copy(batches[step % len(batches)]))
        autocast = torch.autocast("cpu", dtype=torch.bfloat16) if fast else contextlib.nullcontext()
        with autocast:
            loss, _ = policy.forward(batch)
        loss.backward()
        torch.nn.utils.clip_grad_norm_(policy.parameters(), preset.grad_clip_norm)
        optimizer.step()
        optimizer.zero_grad()
        policy.update()
        losses.append(loss.item())
    return losses, (time.perf_counter() - start) / steps


def main() -> None:
    from lerobot.datasets.lerobot_dataset import LeRobotDatasetMetadata

    from lerobot_dinov3.policy.configuration_diffusion_dinov3 import DiffusionDinov3Config

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("dataset", type=Path, help="root of a converted robomimic LeRobotDataset")
    parser.add_argument("--steps", type=int, default=60)
    parser.add_argument("--batch-size", type=int, default=8)
    parser.add_argument("--regimes", nargs="+", default=["frozen", "finetune", "scratch"])
    parser.add_argument("--seeds", type=int, default=2)
    parser.add_argument("--compile", action="store_true", help="the fast path also sets compile_model=true")
    args = parser.parse_args()
    print("machine:", machine())
    print(f"dataset {args.dataset}, batch {args.batch_size}, {args.steps} steps, {args.seeds} seeds; "
          f"loss = mean over the last {args.steps // 4} steps")  # fmt: skip
    meta = LeRobotDatasetMetadata("bench/data", root=args.dataset)
    with tempfile.TemporaryDirectory() as tmp:
        torch.manual_seed(0)  # the same random "pretrained" DINOv3 in every run, so absolute losses repeat
        pretrained = save_random_pretrained(Path(tmp))["dinov3_vits16"]
        # Every regime reads the same frames: the observation / action windows do not depend on the regime.
        batches = load_batches(args.dataset, meta, DiffusionDinov3Config(), 32, args.batch_size)
        for regime in args.regimes:
            results = {False: [], True: []}
            for fast in (False, True):
                for seed in range(args.seeds):
                    torch.manual_seed(1234)  # the same initial weights for every run of this regime
                    policy, preprocess = make_policy(meta, regime, pretrained, fast, args.compile)
                    losses, per_step = train(policy, preprocess, batches, args.steps, seed, fast)
                    last = losses[-max(2, args.steps // 4) :]
                    tail = statistics.mean(last)
                    results[fast].append((tail, per_step, statistics.stdev(last) / len(last) ** 0.5))
                    print(f"  {regime:8s} {'fast ' if fast else 'plain'} seed {seed}: first loss {losses[0]:.3f}, "
                          f"final {tail:.4f}, {per_step:.2f} s/step", flush=True)  # fmt: skip
            plain = [r[0] for r in results[False]]
            fast_ = [r[0] for r in results[True]]
            spread = max(plain) - min(plain)
            # Standard error of the difference of the two means of tail means.
            sigma = (sum(r[2] ** 2 for r in results[False] + results[True]) / args.seeds**2) ** 0.5
            noise = max(spread, 2 * sigma)
            gap = statistics.mean(fast_) - statistics.mean(plain)
            speed = statistics.mean(r[1] for r in results[False]) / statistics.mean(r[1] for r in results[True])
            verdict = "within noise" if abs(gap) <= noise else "OUTSIDE noise"
            print(f"{regime:8s} plain {statistics.mean(plain):.4f} vs fast {statistics.mean(fast_):.4f}: gap {gap:+.4f}; "
                  f"noise = max(plain seed spread {spread:.4f}, 2 sigma {2 * sigma:.4f}) -> {verdict}; "
                  f"fast {speed:.1f}x faster per step", flush=True)  # fmt: skip


if __name__ == "__main__":
    main()
