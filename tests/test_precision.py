"""`--policy.precision`: bf16 autocast only where the hardware has it natively, decided per machine."""

from __future__ import annotations

import logging

import pytest

from lerobot_dinov3.policy import precision
from lerobot_dinov3.policy.precision import CpuBf16, choose_precision, report_precision
from policy_helpers import make_config

AVX2_ONLY = CpuBf16(capability="AVX2", amx=False, avx512_bf16=False, onednn_cap=None)
AMX = CpuBf16(capability="AVX512", amx=True, avx512_bf16=True, onednn_cap=None)
AVX512_BF16 = CpuBf16(capability="AVX512", amx=False, avx512_bf16=True, onednn_cap=None)  # e.g. AMD Zen 4


@pytest.fixture
def cpu(monkeypatch):
    """Pretend to run on a given CPU; every decision is reported again."""
    monkeypatch.setattr(precision, "_reported", set())

    def use(info: CpuBf16) -> None:
        monkeypatch.setattr(precision, "cpu_bf16", lambda: info)

    return use


@pytest.mark.parametrize(
    ("info", "regime", "expected"),
    [(AVX2_ONLY, "scratch", False), (AVX2_ONLY, "finetune", False), (AVX2_ONLY, "frozen", False),
     (AMX, "scratch", True), (AMX, "finetune", True), (AMX, "frozen", True),
     (AVX512_BF16, "scratch", True), (AVX512_BF16, "frozen", True)],
)  # fmt: skip
def test_auto_uses_bf16_only_where_native_and_faster(cpu, info, regime, expected):
    """Every regime alike: frozen's step on cached features shows no consistent difference between the
    precisions, and the epoch that fills its feature cache is faster under bf16 (benchmarks/README.md)."""
    cpu(info)
    config = make_config(vision_encoder="resnet18", encoder_regime=regime)
    assert config.precision == "auto" and config.use_amp is expected


def test_native_bf16_needs_amx_or_avx512_bf16_and_respects_a_onednn_cap():
    assert not AVX2_ONLY.native and AMX.native
    assert CpuBf16("AVX512", amx=False, avx512_bf16=True, onednn_cap=None).native  # e.g. Zen 4, Cooper Lake
    assert not CpuBf16("AVX512", amx=False, avx512_bf16=False, onednn_cap=None).native  # Skylake: emulated
    assert not CpuBf16("AVX512", amx=True, avx512_bf16=True, onednn_cap="AVX2").native
    assert not CpuBf16("AVX512", amx=True, avx512_bf16=True, onednn_cap="avx512_core").native
    assert CpuBf16("AVX512", amx=True, avx512_bf16=True, onednn_cap="AVX512_CORE_AMX").native


def test_explicit_choices_win_and_forced_bf16_on_emulating_hardware_warns_once(cpu, caplog):
    cpu(AVX2_ONLY)
    assert make_config(precision="fp32").use_amp is False
    with caplog.at_level(logging.INFO, logger="lerobot_dinov3"):
        for _ in range(3):
            choice = choose_precision("bf16", "cpu")
            assert choice.use_amp and choice.emulated_bf16
            report_precision(choice)
    warnings = [r for r in caplog.records if r.levelno == logging.WARNING]
    assert len(warnings) == 1 and "emulated" in warnings[0].getMessage().lower()
    assert "--policy.precision=auto" in warnings[0].getMessage()
    cpu(AMX)
    assert make_config(precision="fp32", encoder_regime="finetune").use_amp is False


def test_the_decision_is_logged_once_with_device_capability_and_precision(cpu, caplog):
    from lerobot_dinov3.policy.modeling_diffusion_dinov3 import DiffusionDinov3Policy

    cpu(AVX2_ONLY)
    with caplog.at_level(logging.INFO, logger="lerobot_dinov3"):
        for _ in range(2):  # lerobot-train and lerobot-eval build the policy more than once
            DiffusionDinov3Policy(make_config(vision_encoder="resnet18", encoder_regime="scratch"))
    lines = [r.getMessage() for r in caplog.records if "precision:" in r.getMessage()]
    assert len(lines) == 1
    assert "fp32 on cpu" in lines[0] and "AVX2" in lines[0] and "no native bf16" in lines[0]


def test_a_saved_policy_decides_again_on_the_machine_that_loads_it(cpu, tmp_path):
    from lerobot_dinov3.policy.modeling_diffusion_dinov3 import DiffusionDinov3Policy

    cpu(AMX)
    policy = DiffusionDinov3Policy(make_config(vision_encoder="resnet18", encoder_regime="scratch"))
    assert policy.config.use_amp
    policy.save_pretrained(tmp_path)
    cpu(AVX2_ONLY)
    assert DiffusionDinov3Policy.from_pretrained(tmp_path).config.use_amp is False
