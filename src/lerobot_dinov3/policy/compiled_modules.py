"""`--policy.compile_model=true`: torch.compile for the camera backbones as well as LeRobot's U-Net.

LeRobot compiles only the U-Net. On a CPU the DINOv3 step is dominated by the ViT, and much of the ViT's
time outside its matmuls goes to small elementwise kernels (layer norms, GELU, RoPE, layer scale,
residual adds, autocast's casts) that inductor fuses; benchmarks/results/train_step.txt has the gain and
the compile time it costs (paid once per process, at the first step of each new shape and mode).

Modules are compiled in place (`nn.Module.compile`), so parameter names, state dicts and checkpoints are
the same compiled or not. The EMA copy, which inference runs, is compiled separately: a deep copy does
not carry a module's compiled forward.

A frozen backbone (`encoder_regime=frozen`) is also compiled with inductor's `freezing` (its calls run
under `frozen_weights_compilation`): its weights are folded into the graph as constants, so oneDNN gets
them once, pre-packed (and cast to bf16 under autocast), instead of re-reading and converting them at
every call (`benchmarks/encoder_flops.py --frozen-compile` times it against eager and plain compiling).
That is only right because those weights never change after
the first call: a frozen backbone always runs without gradients and is never optimised or averaged.
Finetuned and scratch backbones and the U-Net change every step (and the EMA copy between evaluations),
so they are compiled without it.
"""

from __future__ import annotations

from torch import nn


def compile_diffusion_modules(model: nn.Module, mode: str | None) -> None:
    """Compile `model`'s U-Net and camera backbones (a `DiffusionDinov3Model`) in place."""
    model.unet.compile(mode=mode)
    for encoder in model.camera_encoders():
        encoder.features.pretrained_module.compile(mode=mode)
        encoder.compiled = True  # a frozen one then runs under `frozen_weights_compilation`


def frozen_weights_compilation():
    """Context for calls of a compiled frozen backbone: graphs traced inside it fold the weights in.

    Dynamo decides whether parameters become graph constants when it traces, from inductor's global
    `freezing` setting (a per-module compile option reaches inductor but not that decision, and changes
    nothing), so the setting is patched around the call instead; graphs already compiled are unaffected.
    """
    import torch._inductor.config

    return torch._inductor.config.patch(freezing=True)
