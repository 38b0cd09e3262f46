"""Training-step time of `diffusion_dinov3` per encoder x regime, against LeRobot's built-in `diffusion`.

Robomimic shapes: batch 64, two 84x84 cameras cropped to 76, 2 observation steps (256 images per step),
9-d state, 10-d action, horizon 16, the study's U-Net (down_dims 128/256/512). Encoders are randomly
initialised; "pretrained" ones are saved and re-loaded through the same `from_pretrained` path as real
weights. Everything runs in one process on the same inputs, in interleaved rounds, so the printed ratios
are comparable even though this shared machine's absolute speed drifts.

A step is what lerobot-train does: forward, backward, grad-norm clip, optimizer step, zero_grad, and the
policy's `update()` (our EMA). "identical settings" runs our ResNet-18 configuration exactly like the
built-in (same optimizer, no EMA, default memory layout); "our options" adds what our defaults turn on
(EMA, fused AdamW, NHWC convolutions under bf16). The DINOv3 "+compile" cases turn on every option,
`compile_model=true` included (U-Net and camera backbones torch.compile'd), in each `--compile-modes` mode;
their compile time is the warm-up step's time, printed separately.

    .venv/bin/python benchmarks/train_step.py [--rounds 3] [--only resnet18] [--emulated-bf16] [--compile-modes reduce-overhead ...]
"""

from __future__ import annotations

import argparse
import contextlib
import statistics
import tempfile
import time
from pathlib import Path

import torch

BATCH, CAMERAS = 64, ("observation.images.agentview", "observation.images.robot0_eye_in_hand")


def machine() -> str:
    from lerobot_dinov3.grid.provenance import describe_machine

    return describe_machine()


def features():
    from lerobot.configs.types import FeatureType, PolicyFeature

    inputs = {key: PolicyFeature(FeatureType.VISUAL, (3, 84, 84)) for key in CAMERAS}
    inputs["observation.state"] = PolicyFeature(FeatureType.STATE, (9,))
    return inputs, {"action": PolicyFeature(FeatureType.ACTION, (10,))}


def batch(seed: int = 0, size: int = BATCH) -> dict[str, torch.Tensor]:
    """The benchmarks' shared batch (_common.batch) at this script's default size."""
    import _common

    return _common.batch(size, seed)


SHARED = {"horizon": 16, "n_action_steps": 8, "crop_shape": (76, 76), "down_dims": (128, 256, 512),
          "diffusion_step_embed_dim": 64, "use_group_norm": True, "pretrained_backbone_weights": None,
          "device": "cpu"}  # fmt: skip


def builtin_policy():
    from lerobot.policies.diffusion.configuration_diffusion import DiffusionConfig
    from lerobot.policies.diffusion.modeling_diffusion import DiffusionPolicy

    inputs, outputs = features()
    return DiffusionPolicy(DiffusionConfig(input_features=inputs, output_features=outputs, **SHARED))


def our_policy(encoder: str, regime: str, pretrained: dict[str, Path], **overrides):
    from lerobot_dinov3.policy.configuration_diffusion_dinov3 import DiffusionDinov3Config
    from lerobot_dinov3.policy.modeling_diffusion_dinov3 import DiffusionDinov3Policy

    inputs, outputs = features()
    settings = {**SHARED, "pretrained_backbone_weights": None, "vision_encoder": encoder, "encoder_regime": regime,
                "pretrained_encoder": str(pretrained[encoder]), "use_ema": False, "encoder_channels_last": False,
                **overrides}  # fmt: skip
    return DiffusionDinov3Policy(DiffusionDinov3Config(input_features=inputs, output_features=outputs, **settings))


def save_random_pretrained(root: Path) -> dict[str, Path]:
    import torchvision
    from safetensors.torch import save_file
    from transformers import DINOv3ViTModel

    from lerobot_dinov3.policy.dinov3_architectures import DINOV3_ARCHITECTURES
    from lerobot_dinov3.policy.pretrained_encoders import dinov3_config

    DINOv3ViTModel(dinov3_config(DINOV3_ARCHITECTURES["dinov3_vits16"]["config"])).save_pretrained(root / "vits16")
    (root / "resnet18").mkdir()
    save_file(torchvision.models.resnet18().state_dict(), root / "resnet18" / "model.safetensors")
    return {"dinov3_vits16": root / "vits16", "resnet18": root / "resnet18"}


class Case:
    def __init__(self, name: str, make, bf16: bool = False, fused: bool = False):
        self.name, self.bf16, self.times, self.first = name, bf16, [], None
        self.tag = "bf16" if bf16 else "fp32"
        self.policy = make()
        self.policy.train()
        params = self.policy.get_optim_params()
        self.optimizer = torch.optim.AdamW(params, lr=1e-4, weight_decay=1e-6, fused=True if fused else None)

    def step(self, data: dict[str, torch.Tensor]) -> float:
        start = time.perf_counter()
        self.policy.train()
        autocast = torch.autocast("cpu", dtype=torch.bfloat16) if self.bf16 else contextlib.nullcontext()
        with autocast:
            loss, _ = self.policy.forward(data)
        loss.backward()
        torch.nn.utils.clip_grad_norm_(self.policy.parameters(), 10.0)
        self.optimizer.step()
        self.optimizer.zero_grad()
        if hasattr(self.policy, "update"):
            self.policy.update()
        return time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=3, help="timed rounds per case (after one warm-up)")
    parser.add_argument("--only", choices=["resnet18", "dinov3_vits16"], help="run one encoder's cases only")
    parser.add_argument("--emulated-bf16", action="store_true",
                        help="run the bf16 cases where bf16 is emulated too (~20x slower than fp32 there)")  # fmt: skip
    parser.add_argument(
        "--compile-modes",
        nargs="+",
        default=["reduce-overhead"],
        help="torch.compile modes of the all-options DINOv3 bf16 cases (frozen: the first only)",
    )
    args = parser.parse_args()
    from lerobot_dinov3.policy.precision import cpu_bf16

    torch.manual_seed(0)
    print("machine:", machine())
    # bf16 cases measure what native bf16 buys; where it is emulated they only measure the emulation, for minutes.
    with_bf16 = cpu_bf16().native or args.emulated_bf16
    if not with_bf16:
        print("# bf16 cases left out: bf16 is emulated on this CPU (--emulated-bf16 runs them anyway)")
    with tempfile.TemporaryDirectory() as tmp:
        pretrained = save_random_pretrained(Path(tmp))
        cases = []
        for bf16 in (False, True) if with_bf16 else (False,):
            tag = "bf16" if bf16 else "fp32"
            if args.only in (None, "resnet18"):
                cases.append(Case(f"builtin diffusion ResNet-18 [{tag}]", builtin_policy, bf16))
            for encoder in ("resnet18", "dinov3_vits16"):
                if args.only not in (None, encoder):
                    continue
                for regime in ("scratch", "frozen", "finetune"):
                    cases.append(Case(f"ours {encoder} {regime} [{tag}]",
                                      lambda e=encoder, r=regime: our_policy(e, r, pretrained), bf16))  # fmt: skip
                cases.append(Case(f"ours {encoder} frozen, no feature cache [{tag}]",
                                  lambda e=encoder: our_policy(e, "frozen", pretrained, frozen_feature_cache=False),
                                  bf16))  # fmt: skip
                if encoder == "dinov3_vits16" and bf16:
                    # What dinov3_attention=auto's eager kernel saves.
                    cases.append(Case(f"ours {encoder} finetune, SDPA attention [{tag}]",
                                      lambda: our_policy("dinov3_vits16", "finetune", pretrained,
                                                         dinov3_attention="sdpa"), bf16))  # fmt: skip
                    # Every option on, compile_model included (issue P1, and P2 under the same options).
                    compiled = [("finetune", m) for m in args.compile_modes] + [("frozen", args.compile_modes[0])]
                    for regime, mode in compiled:
                        cases.append(Case(f"ours {encoder} {regime} +EMA +fused AdamW +compile {mode} [{tag}]",
                                          lambda r=regime, m=mode: our_policy(
                                              "dinov3_vits16", r, pretrained, use_ema=True, compile_model=True,
                                              compile_mode=m), bf16, fused=True))  # fmt: skip
            if args.only in (None, "resnet18"):
                cases.append(Case(f"ours resnet18 scratch +EMA +fused AdamW +NHWC [{tag}]",
                                  lambda: our_policy("resnet18", "scratch", pretrained, use_ema=True,
                                                     encoder_channels_last=True), bf16, fused=True))  # fmt: skip
        data = batch()
        for case in cases:  # warm-up (allocator, oneDNN kernel selection, torch.compile)
            case.first = case.step(data)
        for _ in range(args.rounds):
            for case in cases:
                case.times.append(case.step(data))
    medians = {c.name: statistics.median(c.times) for c in cases}
    print(f"\nmedian seconds per training step (batch {BATCH}, {args.rounds} interleaved rounds)")
    for case in cases:
        ratio = ""
        if case.name.startswith("ours resnet18 scratch"):  # the built-in's configuration: ResNet-18, scratch
            ratio = f"  {medians[case.name] / medians[f'builtin diffusion ResNet-18 [{case.tag}]']:.2f}x built-in"
        elif case.name.startswith("ours dinov3_vits16 finetune") and case.bf16:  # issue P1
            ratio = f"  {medians[case.name] / medians['ours dinov3_vits16 finetune [fp32]']:.2f}x fp32 finetune"
        elif case.name.startswith("ours dinov3_vits16 frozen") and case.name.replace("frozen", "finetune") in medians:
            finetune = medians[case.name.replace("frozen", "finetune")]  # issue P2: the same options, finetuned
            ratio = f"  {finetune / medians[case.name]:.1f}x faster than finetune"
        spread = f"(min {min(case.times):.3f}, max {max(case.times):.3f})"
        print(f"  {case.name:<74s} {medians[case.name]:7.3f} s {spread}{ratio}")
    compiled = [case for case in cases if "+compile" in case.name]
    if compiled:
        print("\nfirst step (torch.compile's compile time included)")
        for case in compiled:
            print(f"  {case.name:<74s} {case.first:7.1f} s")


if __name__ == "__main__":
    main()
