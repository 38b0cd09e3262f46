"""The real `lerobot-train` (and `accelerate launch`) console scripts training `diffusion_dinov3`."""

from __future__ import annotations

import json
import re
import subprocess
from pathlib import Path

import pytest
import torch

from conftest import lerobot_script, subprocess_env

pytestmark = pytest.mark.slow

STEPS = 3


def train_args(dataset: Path, output: Path, *extra: str) -> list[str]:
    return [
        "--policy.type=diffusion_dinov3",
        "--policy.push_to_hub=false",
        "--policy.device=cpu",
        "--policy.down_dims=[32,64,128]",
        "--dataset.repo_id=test/tiny_robomimic",
        f"--dataset.root={dataset}",
        f"--steps={STEPS}",
        "--batch_size=4",
        "--num_workers=0",
        f"--save_freq={STEPS}",
        "--log_freq=1",
        "--wandb.enable=false",
        f"--output_dir={output}",
        *extra,
    ]


def run(cmd: list[str], timeout: int = 300) -> subprocess.CompletedProcess:
    return subprocess.run(cmd, capture_output=True, text=True, env=subprocess_env(), timeout=timeout)


def checkpoint(output: Path) -> Path:
    return output / "checkpoints" / f"{STEPS:06d}" / "pretrained_model"


def backbone_weights(policy) -> dict[str, torch.Tensor]:
    return {
        f"{i}.{k}": v
        for i, enc in enumerate(policy.diffusion.camera_encoders())
        for k, v in enc.features.pretrained_module.state_dict().items()
    }


def pretrained_reference(encoder: str, regime: str, pretrained_dirs) -> dict[str, torch.Tensor]:
    """The backbone weights a fresh policy of `regime` reads from the pretrained directory (the 'before'
    state; a frozen ResNet keeps BatchNorm, a finetuned one gets GroupNorm)."""
    from lerobot_dinov3.policy.modeling_diffusion_dinov3 import DiffusionDinov3Policy
    from policy_helpers import make_config

    config = make_config(
        vision_encoder=encoder, encoder_regime=regime, pretrained_encoder=str(pretrained_dirs[encoder])
    )
    return backbone_weights(DiffusionDinov3Policy(config))


@pytest.mark.parametrize(
    "encoder, regime",
    [
        ("dinov3_vits16", "scratch"),
        ("dinov3_vits16", "frozen"),
        ("dinov3_vits16", "finetune"),
        ("resnet18", "finetune"),
    ],
)
def test_lerobot_train_every_encoder_and_regime(tmp_path, tiny_dataset, pretrained_dirs, encoder, regime):
    """The other two cells go through lerobot-train in other files: ResNet-18 scratch is trained, resumed and
    evaluated in test_experiments_grid.py and loaded back bit for bit in test_push_hub.py; ResNet-18 frozen
    trains in two DDP processes in test_experiments_grid_jobs.py (backbone untouched, EMA stepped and moved)."""
    from lerobot_dinov3.policy.modeling_diffusion_dinov3 import DiffusionDinov3Policy

    output = tmp_path / "run"
    extra = [f"--policy.vision_encoder={encoder}", f"--policy.encoder_regime={regime}",
             f"--policy.pretrained_encoder={pretrained_dirs[encoder]}"]  # fmt: skip
    result = run([lerobot_script("lerobot-train"), *train_args(tiny_dataset, output, *extra)])
    assert result.returncode == 0, result.stderr[-4000:]
    saved = checkpoint(output)
    assert json.loads((saved / "config.json").read_text())["type"] == "diffusion_dinov3"

    policy = DiffusionDinov3Policy.from_pretrained(saved)
    assert (policy.config.vision_encoder, policy.config.encoder_regime) == (encoder, regime)
    assert int(policy.ema.step) == STEPS
    from policy_helpers import observation

    action = policy.select_action(observation())
    assert action.shape == (1, 10) and torch.isfinite(action).all()

    if regime != "scratch":
        reference = pretrained_reference(encoder, regime, pretrained_dirs)
        trained = backbone_weights(policy)
        same = [torch.equal(reference[k], trained[k]) for k in reference]
        if regime == "frozen":
            assert all(same)
        else:
            assert not all(same)


def test_lerobot_train_rejects_unknown_encoder_with_the_valid_names(tmp_path, tiny_dataset):
    result = run([lerobot_script("lerobot-train"), *train_args(tiny_dataset, tmp_path / "run",
                                                                "--policy.vision_encoder=dinov2")])  # fmt: skip
    assert result.returncode != 0
    assert "Unknown vision_encoder 'dinov2'. Choose one of: dinov3_vits16" in result.stderr


def test_lerobot_train_gated_weights_offline_is_one_clear_message(tmp_path, tiny_dataset):
    result = run([lerobot_script("lerobot-train"), *train_args(tiny_dataset, tmp_path / "run",
                                                                "--policy.encoder_regime=frozen")])  # fmt: skip
    assert result.returncode != 0
    assert "PretrainedEncoderError: Could not load the pretrained DINOv3 encoder" in result.stderr
    assert "--policy.pretrained_encoder=/path/to/dir" in result.stderr
    # The grid tells this failure (a weights problem, not a bug) from the traceback's exception type.
    from lerobot_dinov3.grid.weights import weights_failure

    assert weights_failure(result.stderr.splitlines()).startswith("Could not load the pretrained DINOv3 encoder")
    assert weights_failure(["RuntimeError: Could not load the pretrained DINOv3 encoder"]) is None
    # No stack frames from inside the Hub client or transformers' loading code.
    frames = re.findall(r'File "([^"]+)"', result.stderr)
    assert frames and not [f for f in frames if "huggingface_hub" in f or "/transformers/" in f]
