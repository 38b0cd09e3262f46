"""The policy's GPU path: bf16 under `precision=auto`, torch.compile, the frozen feature cache, CPU/GPU parity of
`select_action`, and a real `lerobot-train --policy.device=cuda` run whose policy loads and acts on the CPU.

Marked `cuda` and skipped without a GPU; benchmarks/gpu_check.py runs them on one (`pytest -m cuda
tests/test_cuda.py`). Their checks can be tried on the CPU before GPU time is spent on them:
`LEROBOT_DINOV3_CUDA_TESTS_DEVICE=cpu pytest -m cuda tests/test_cuda.py` runs each on the CPU instead (the
parity test then compares the CPU with itself, and bf16 needs a CPU with native bf16). Tiny random models
only, so each test takes seconds on a GPU (the compile test and the lerobot-train run tens of seconds).
"""

from __future__ import annotations

import copy
import json
import os
import subprocess
import sys

import pytest
import torch

from conftest import subprocess_env
from policy_helpers import CAMERAS, observation, pretrained_policy, training_batch

DEVICE = os.environ.get("LEROBOT_DINOV3_CUDA_TESTS_DEVICE", "cuda")

pytestmark = [
    pytest.mark.cuda,
    pytest.mark.skipif(
        DEVICE == "cuda" and not torch.cuda.is_available(),
        reason="needs a CUDA GPU (torch.cuda.is_available() is False); benchmarks/gpu_check.py runs these on one",
    ),
]

STEPS = 3


def _device_type() -> str:
    return torch.device(DEVICE).type


def _native_bf16() -> bool:
    from lerobot_dinov3.policy.precision import bf16_is_native

    return bf16_is_native(DEVICE)[0]


def _needs_native_bf16() -> None:
    if not _native_bf16():
        pytest.skip(f"{DEVICE} has no native bf16")


def _policy(pretrained_dirs, regime: str = "finetune", **overrides):
    """A tiny DINOv3 policy (3-layer width-32 ViT, a 2-level U-Net, DDIM-10) with seeded heads, on DEVICE."""
    torch.manual_seed(0)
    settings = {"device": DEVICE, "down_dims": (16, 32), "diffusion_step_embed_dim": 16,
                "noise_scheduler_type": "DDIM", "num_train_timesteps": 20, "num_inference_steps": 10}  # fmt: skip
    settings.update(overrides)
    return pretrained_policy("dinov3_vits16", regime, pretrained_dirs, **settings).to(DEVICE)


def _to(batch: dict[str, torch.Tensor], device) -> dict[str, torch.Tensor]:
    return {key: value.to(device) for key, value in batch.items()}


def _autocast(bf16: bool):
    return torch.autocast(_device_type(), dtype=torch.bfloat16, enabled=bf16)


def _train(policy, steps: int, bf16: bool) -> torch.Tensor:
    """`steps` lerobot-train steps (autocast as Accelerate applies it); returns the last loss."""
    optimizer = torch.optim.AdamW(policy.get_optim_params(), lr=1e-3)
    policy.train()
    for step in range(steps):
        with _autocast(bf16):
            loss, _ = policy.forward(_to(training_batch(batch_size=4, seed=step), DEVICE))
        loss.backward()
        torch.nn.utils.clip_grad_norm_(policy.parameters(), 10.0)
        optimizer.step()
        optimizer.zero_grad()
        policy.update()
    return loss.detach()


def _chunk(policy, device, bf16: bool = False) -> torch.Tensor:
    """All 8 actions `select_action` returns for one observation, from the same seeded noise on any device."""
    policy.eval()
    policy.reset()
    noise = torch.randn(1, policy.config.horizon, 10, generator=torch.Generator().manual_seed(2)).to(device)
    obs = _to(observation(), device)
    with torch.autocast(torch.device(device).type, dtype=torch.bfloat16, enabled=bf16):
        actions = [policy.select_action(dict(obs), noise=noise) for _ in range(policy.config.n_action_steps)]
    return torch.stack(actions).float().cpu()


def test_precision_auto_is_bf16_on_the_gpu_and_a_step_trains_under_it(pretrained_dirs):
    from lerobot_dinov3.policy.precision import choose_precision

    _needs_native_bf16()
    choice = choose_precision("auto", DEVICE)
    assert (choice.use_amp, choice.reason) == (True, "auto: native bf16")
    policy = _policy(pretrained_dirs)
    assert policy.config.precision == "auto" and policy.config.use_amp  # what lerobot-train and -eval read
    seen = set()
    vit = policy.diffusion.camera_encoders()[0].features.vit
    linear = next(m for m in vit.modules() if isinstance(m, torch.nn.Linear))
    conv = next(m for m in policy.diffusion.unet.modules() if isinstance(m, torch.nn.Conv1d))
    for module in (linear, conv):
        module.register_forward_hook(lambda m, args, out: seen.add((out.dtype, out.device.type)))
    before = {name: p.detach().clone() for name, p in policy.named_parameters() if p.requires_grad}
    loss = _train(policy, steps=1, bf16=policy.config.use_amp)
    assert torch.isfinite(loss)
    assert seen == {(torch.bfloat16, _device_type())}  # the ViT's and the U-Net's layers computed in bf16
    changed = {name for name, p in policy.named_parameters() if name in before and not torch.equal(p, before[name])}
    assert any(name.startswith("diffusion.unet.") for name in changed)
    assert any(".features.vit." in name for name in changed)  # finetune: the backbone trains too


def test_compiled_policy_trains_and_its_checkpoint_loads_uncompiled_and_acts(pretrained_dirs, tmp_path):
    from lerobot.configs import PreTrainedConfig
    from torch._dynamo.utils import counters

    from lerobot_dinov3.policy.modeling_diffusion_dinov3 import DiffusionDinov3Policy

    # One encoder for both cameras: fewer graphs to compile, the same code paths.
    policy = _policy(pretrained_dirs, compile_model=True, compile_mode="default",
                     use_separate_rgb_encoder_per_camera=False)  # fmt: skip
    assert policy.diffusion.unet._compiled_call_impl is not None
    counters.clear()
    loss = _train(policy, steps=2, bf16=_native_bf16())
    assert torch.isfinite(loss)
    assert counters["stats"]["unique_graphs"] > 0  # dynamo really compiled something
    policy.save_pretrained(tmp_path / "saved")

    config = PreTrainedConfig.from_pretrained(tmp_path / "saved", cli_overrides=["--compile_model=false"])
    loaded = DiffusionDinov3Policy.from_pretrained(tmp_path / "saved", config=config)
    assert loaded.diffusion.unet._compiled_call_impl is None
    assert all(e.features.pretrained_module._compiled_call_impl is None for e in loaded.diffusion.camera_encoders())
    saved = policy.state_dict()
    assert loaded.state_dict().keys() == saved.keys()  # compiled in place: no `_orig_mod.` in the checkpoint
    for name, value in loaded.state_dict().items():
        assert torch.equal(value.cpu(), saved[name].cpu()), name
    actions = _chunk(loaded, DEVICE)
    assert actions.shape == (8, 1, 10) and torch.isfinite(actions).all()


def test_frozen_feature_cache_fills_then_hits_on_the_gpu(pretrained_dirs):
    """The first step runs the backbone on the GPU for each frame once and stores it; the second finds every
    frame (no backbone call) and gives the same conditioning, which is the live encoder's."""
    bf16 = _native_bf16()
    policy = _policy(pretrained_dirs, "frozen", crop_is_random=False, frozen_cache_crops=1, use_ema=False)
    model = policy.diffusion
    data = training_batch(batch_size=4)
    data["index"] = torch.tensor([10, 20, 30, 40])  # 8 distinct frames per camera: 9, 10, 19, 20, ...
    data["observation.state_is_pad"] = torch.zeros(4, 2, dtype=torch.bool)
    data["observation.images"] = torch.stack([data[key] for key in CAMERAS], dim=-4)
    data = _to(data, DEVICE)
    fills = []
    for encoder in model.camera_encoders():
        cache = encoder.feature_cache
        assert cache is not None

        def fill(keys, images, backbone, original=cache._fill):
            fills.append((sorted(keys.tolist()), images.device.type))
            return original(keys, images, backbone)

        cache._fill = fill
    model.train()
    with _autocast(bf16):
        first = model._prepare_global_conditioning(data)
    frames = [9, 10, 19, 20, 29, 30, 39, 40]
    assert fills == [(frames, _device_type())] * 2  # one fill per camera, on the GPU's images
    for encoder in model.camera_encoders():
        assert encoder.feature_cache.filled.nonzero().squeeze(1).tolist() == frames
    with _autocast(bf16):
        again = model._prepare_global_conditioning(data)
    assert len(fills) == 2  # every frame a hit
    assert again.device.type == _device_type() and torch.equal(first, again)
    model.eval()  # evaluation runs the encoder live
    with _autocast(bf16):
        live = model._prepare_global_conditioning(data)
    torch.testing.assert_close(first, live.float(), rtol=2e-2, atol=2e-2)  # the cache holds 16-bit floats
    with _autocast(bf16):
        loss, _ = policy.train().forward(data)  # a training step on cached features
    loss.backward()
    assert torch.isfinite(loss) and len(fills) == 2


@pytest.mark.parametrize("precision", ["fp32", "bf16"])
def test_select_action_on_the_gpu_equals_the_cpu(pretrained_dirs, precision):
    """The same weights, observation and seeded noise give the CPU's actions on the GPU: to fp32 rounding
    with TF32 off, and to bf16's precision under bf16 autocast (against the CPU in fp32)."""
    if precision == "bf16":
        _needs_native_bf16()
    policy = _policy(pretrained_dirs)
    _train(policy, steps=1, bf16=False)  # trained weights and a stepped EMA copy, not the seeded init
    cpu, gpu = copy.deepcopy(policy).to("cpu"), policy
    expected = _chunk(cpu, "cpu")
    matmul, cudnn = torch.backends.cuda.matmul.allow_tf32, torch.backends.cudnn.allow_tf32
    torch.backends.cuda.matmul.allow_tf32 = torch.backends.cudnn.allow_tf32 = False
    try:
        actions = _chunk(gpu, DEVICE, bf16=precision == "bf16")
    finally:
        torch.backends.cuda.matmul.allow_tf32, torch.backends.cudnn.allow_tf32 = matmul, cudnn
    assert actions.shape == (8, 1, 10) and torch.isfinite(actions).all()
    if precision == "fp32":
        torch.testing.assert_close(actions, expected, rtol=1e-3, atol=1e-3)
    else:
        # bf16 keeps about 3 significant digits, and 10 DDIM steps carry its rounding on: on a CPU with native
        # bf16 these actions moved by up to 0.044 (0.008 on average) from fp32's, while another noise draw
        # moves them by 0.85 on average.
        error = (actions - expected).abs()
        assert error.max() < 0.2 and error.mean() < 0.05, (error.max().item(), error.mean().item())


def test_lerobot_train_on_the_gpu_saves_a_policy_that_acts_on_the_cpu(tmp_path, tiny_dataset, pretrained_dirs):
    from lerobot.configs import PreTrainedConfig

    from lerobot_dinov3.policy.modeling_diffusion_dinov3 import DiffusionDinov3Policy
    from lerobot_dinov3.policy.precision import choose_precision

    output = tmp_path / "run"
    args = [
        "--policy.type=diffusion_dinov3",
        "--policy.push_to_hub=false",
        f"--policy.device={DEVICE}",
        "--policy.vision_encoder=dinov3_vits16",
        "--policy.encoder_regime=finetune",
        f"--policy.pretrained_encoder={pretrained_dirs['dinov3_vits16']}",
        "--policy.down_dims=[16,32]",
        "--policy.diffusion_step_embed_dim=16",
        "--policy.noise_scheduler_type=DDIM",
        "--policy.num_inference_steps=10",
        "--dataset.repo_id=test/tiny_robomimic",
        f"--dataset.root={tiny_dataset}",
        f"--steps={STEPS}",
        "--batch_size=4",
        "--num_workers=0",
        f"--save_freq={STEPS}",
        "--log_freq=1",
        "--wandb.enable=false",
        f"--output_dir={output}",
    ]
    # As a module of this interpreter: a GPU machine's wheels installed with --target have no console
    # scripts on the PATH.
    result = subprocess.run([sys.executable, "-m", "lerobot.scripts.lerobot_train", *args], capture_output=True,
                            text=True, env=subprocess_env(), timeout=600)  # fmt: skip
    log = result.stdout + result.stderr
    assert result.returncode == 0, log[-4000:]
    expected = "bf16 autocast" if _native_bf16() else "fp32"
    assert f"diffusion_dinov3 precision: {expected} on {DEVICE}" in log
    saved = output / "checkpoints" / f"{STEPS:06d}" / "pretrained_model"
    assert json.loads((saved / "config.json").read_text())["device"] == DEVICE

    config = PreTrainedConfig.from_pretrained(saved, cli_overrides=["--device=cpu"])
    policy = DiffusionDinov3Policy.from_pretrained(saved, config=config)
    assert {p.device.type for p in policy.parameters()} == {"cpu"}
    assert int(policy.ema.step) == STEPS
    assert policy.config.use_amp == choose_precision("auto", "cpu").use_amp  # auto is decided again, for the CPU
    action = policy.select_action(observation())
    assert action.shape == (1, 10) and torch.isfinite(action).all()
