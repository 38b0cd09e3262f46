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

Compiled graphs are cached on disk across processes, and torch (2.11) keys a CPU graph by neither the
vector instruction set its kernels were generated for nor the thread count they were specialised to. A
graph cached under one is then served under the other: with `ATEN_CPU_CAPABILITY=avx2` on an AVX-512
machine (this project's stand-in for an AVX2-only CPU, `precision.py`) the graphs cached without the cap
were served under it and crashed the process (SIGBUS); a cache shared by unlike cluster nodes is exposed
the same way.
`tag_compile_caches` therefore adds both to torch's cache key (`torch.compiler.config.cache_key_tag`).
"""

from __future__ import annotations

from torch import nn

_TAG_PREFIX = "lerobot_dinov3:"


def compile_diffusion_modules(model: nn.Module, mode: str | None) -> None:
    """Compile `model`'s U-Net and camera backbones (a `DiffusionDinov3Model`) in place."""
    tag_compile_caches()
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


def vector_isa() -> str:
    """The vector instruction set inductor generates CPU kernels for here (it honours ATEN_CPU_CAPABILITY)."""
    from torch._inductor.cpu_vec_isa import pick_vec_isa

    return str(pick_vec_isa()).replace(" ", "+")


def tag_compile_caches() -> None:
    """Add this process's vector ISA and thread count to torch.compile's cache key.

    A tag of the user's own (TORCH_COMPILE_CACHE_KEY_TAG) is kept; an earlier one of ours is replaced, so
    that compiling again after `torch.set_num_threads` keys the new graphs by the new count.
    """
    import torch.compiler.config

    ours = f"{_TAG_PREFIX}isa={vector_isa()},threads={torch.get_num_threads()}"
    kept = [
        part for part in torch.compiler.config.cache_key_tag.split("|") if part and not part.startswith(_TAG_PREFIX)
    ]
    torch.compiler.config.cache_key_tag = "|".join([*kept, ours])
