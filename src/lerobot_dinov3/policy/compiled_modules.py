"""`--policy.compile_model=true`: torch.compile for the camera backbones as well as LeRobot's U-Net.

LeRobot compiles only the U-Net. On a CPU the DINOv3 step is dominated by the ViT, and much of the ViT's
time outside its matmuls goes to small elementwise kernels (layer norms, GELU, RoPE, layer scale,
residual adds, autocast's casts) that inductor fuses; benchmarks/results/train_step.txt has the gain and
the compile time it costs (paid once per process, at the first step of each new shape and mode).

Modules are compiled in place (`nn.Module.compile`), so parameter names, state dicts and checkpoints are
the same compiled or not. The EMA copy, which inference runs, is compiled separately: a deep copy does
not carry a module's compiled forward.
"""

from __future__ import annotations

from torch import nn


def compile_diffusion_modules(model: nn.Module, mode: str | None) -> None:
    """Compile `model`'s U-Net and camera backbones (a `DiffusionDinov3Model`) in place."""
    model.unet.compile(mode=mode)
    for encoder in model.camera_encoders():
        encoder.features.pretrained_module.compile(mode=mode)
