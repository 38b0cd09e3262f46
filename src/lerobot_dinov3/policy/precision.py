"""Which precision a policy computes in, decided by what the machine can do, never assumed.

bf16 autocast pays only where the hardware has native bf16 arithmetic: a CUDA GPU that supports it, or a
CPU whose oneDNN gets native bf16 instructions (AMX tiles or AVX512-BF16). Everywhere else oneDNN
emulates bf16, and emulated it is not a little slower than fp32 but an order of magnitude or more
(benchmarks/README.md and benchmarks/results/precision_auto.txt have the measurements).

`precision=auto` (the default) therefore means:
- CUDA with bf16 support: bf16 autocast;
- a CPU with native bf16: bf16 autocast, in every regime (`frozen` too: its step on cached features showed
  no consistent difference between the two, and the first epoch, which runs the backbone on every image to fill the
  feature cache, takes about two thirds of its fp32 time under bf16);
- anything else: fp32.
`precision=bf16` forces autocast (with a one-time warning where bf16 is emulated) and `precision=fp32`
turns it off. The outcome is written to LeRobot's own `use_amp` flag, which is what lerobot-train
(Accelerate's mixed precision) and lerobot-eval (`torch.autocast`) read. `auto` is decided again on every
load, so a policy trained on one machine is evaluated in the precision that suits the machine it runs on.

oneDNN can be capped below what the CPU has (`ONEDNN_MAX_CPU_ISA`, e.g. `AVX2`); the cap is honoured, which
also lets an AMX machine behave like an AVX2-only one.
"""

from __future__ import annotations

import logging
import os
import platform
from dataclasses import dataclass

import torch

PRECISIONS = ("auto", "fp32", "bf16")

logger = logging.getLogger("lerobot_dinov3")

# oneDNN's ISA names in increasing order, as ONEDNN_MAX_CPU_ISA (or its older name DNNL_MAX_CPU_ISA) takes
# them; native bf16 starts at AVX512_CORE_BF16.
_ONEDNN_ISAS = (
    "SSE41",
    "AVX",
    "AVX2",
    "AVX2_VNNI",
    "AVX2_VNNI_2",
    "AVX512_CORE",
    "AVX512_CORE_VNNI",
    "AVX512_CORE_BF16",
    "AVX10_1_512",
    "AVX512_CORE_FP16",
    "AVX512_CORE_AMX",
    "AVX10_1_512_AMX",
    "AVX512_CORE_AMX_FP16",
    "AVX10_1_512_AMX_FP16",
    "AVX10_2_512",
    "AVX10_2_512_AMX_2",
    "DEFAULT",
    "ALL",
)
_FIRST_NATIVE_BF16_ISA = _ONEDNN_ISAS.index("AVX512_CORE_BF16")

_reported: set[tuple] = set()


@dataclass(frozen=True)
class CpuBf16:
    """What this CPU offers for bf16: the instruction sets present and whether oneDNN may use them."""

    capability: str  # torch's ATen dispatch level: DEFAULT, AVX2, AVX512, ...
    amx: bool
    avx512_bf16: bool
    onednn_cap: str | None  # ONEDNN_MAX_CPU_ISA, if set

    @property
    def native(self) -> bool:
        if not (self.amx or self.avx512_bf16):
            return False
        if self.onednn_cap is None:
            return True
        cap = self.onednn_cap.upper()
        return cap not in _ONEDNN_ISAS or _ONEDNN_ISAS.index(cap) >= _FIRST_NATIVE_BF16_ISA

    def describe(self) -> str:
        units = [name for name, present in (("AMX", self.amx), ("AVX512-BF16", self.avx512_bf16)) if present]
        cap = f", oneDNN capped at {self.onednn_cap}" if self.onednn_cap else ""
        native = f"native bf16 ({' + '.join(units)})" if self.native else "no native bf16 (emulated)"
        return f"CPU capability {self.capability}, {native}{cap}"


def cpu_bf16() -> CpuBf16:
    cpu = torch.cpu
    return CpuBf16(
        capability=torch.backends.cpu.get_cpu_capability(),
        amx=bool(getattr(cpu, "_is_amx_tile_supported", lambda: False)()),
        avx512_bf16=bool(getattr(cpu, "_is_avx512_bf16_supported", lambda: False)()),
        onednn_cap=os.environ.get("ONEDNN_MAX_CPU_ISA") or os.environ.get("DNNL_MAX_CPU_ISA"),
    )


def bf16_is_native(device: str) -> tuple[bool, str]:
    """(native, description) for `device` ("cpu", "cuda", "cuda:1", "mps", ...)."""
    kind = torch.device(device).type
    if kind == "cpu":
        info = cpu_bf16()
        return info.native, info.describe()
    if kind == "cuda":
        native = torch.cuda.is_available() and torch.cuda.is_bf16_supported(including_emulation=False)
        return native, f"CUDA {torch.cuda.get_device_name(0) if torch.cuda.is_available() else '(unavailable)'}"
    return False, f"{kind} (bf16 autocast not used automatically)"


@dataclass(frozen=True)
class PrecisionChoice:
    precision: str  # what was asked for
    device: str
    use_amp: bool
    hardware: str
    reason: str
    emulated_bf16: bool  # bf16 forced where the hardware emulates it


def choose_precision(precision: str, device: str) -> PrecisionChoice:
    """What `precision` means on `device`."""
    native, hardware = bf16_is_native(device)
    if precision == "bf16":
        use_amp, reason = True, "requested (--policy.precision=bf16)"
    elif precision == "fp32":
        use_amp, reason = False, "requested (--policy.precision=fp32)"
    elif not native:
        use_amp, reason = False, "auto: no native bf16"
    else:
        use_amp, reason = True, "auto: native bf16"
    return PrecisionChoice(precision, device, use_amp, hardware, reason, emulated_bf16=use_amp and not native)


def report_precision(choice: PrecisionChoice) -> None:
    """Log the choice once per process (a policy is built several times by lerobot-train and -eval), and
    warn once where bf16 was forced onto hardware that emulates it."""
    if choice.emulated_bf16:
        _once(
            ("emulated", choice.device),
            logging.WARNING,
            f"precision=bf16 on {choice.device}: {choice.hardware}. Emulated bf16 is typically 10-20x slower "
            "than fp32 for this policy's convolutions and matmuls. Use --policy.precision=auto (or fp32) "
            "unless you need bf16 numerics.",
        )
    chosen = "bf16 autocast" if choice.use_amp else "fp32"
    _once(
        ("choice", choice),
        logging.INFO,
        f"diffusion_dinov3 precision: {chosen} on {choice.device} ({platform.machine()}, {choice.hardware}); "
        f"{choice.reason}.",
    )


def _once(key: tuple, level: int, message: str) -> None:
    if key not in _reported:
        _reported.add(key)
        logger.log(level, message)
