"""Pushing policies to a Hub-compatible registry with the real huggingface_hub client over HTTP.

The registry is our local Hub stand-in on 127.0.0.1; the client processes get HF_ENDPOINT pointing at it
(read by huggingface_hub at import, hence subprocesses).
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
import torch
from safetensors.torch import load_file

from conftest import lerobot_script, subprocess_env

TOKEN = "hf_localtesttoken_0123456789abcdef"

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def hub(tmp_path_factory):
    from lerobot_dinov3.hub.server import LocalHubServer

    with LocalHubServer(tmp_path_factory.mktemp("hub") / "registry", tokens={TOKEN: ["lab"]}) as server:
        yield server


def hub_env(hub) -> dict[str, str]:
    env = subprocess_env(HF_ENDPOINT=hub.url, HF_HUB_DISABLE_XET="1", HF_TOKEN=TOKEN)
    env.pop("HF_HUB_OFFLINE")
    return env


@pytest.fixture(scope="module")
def trained_run(tmp_path_factory, tiny_dataset, hub):
    """A real lerobot-train run that pushes its policy to the registry at the end (`--policy.push_to_hub`),
    whose weights exceed 10 MB (so they go through LFS), plus an eval result for `lerobot-dinov3 push`."""
    out = tmp_path_factory.mktemp("push") / "run"
    cmd = [lerobot_script("lerobot-train"), "--policy.type=diffusion_dinov3", "--policy.vision_encoder=resnet18",
           "--policy.encoder_regime=scratch", "--policy.use_separate_rgb_encoder_per_camera=false",
           "--policy.push_to_hub=true", "--policy.repo_id=lab/pushed-by-train", "--policy.device=cpu",
           "--policy.down_dims=[32,64,128]", "--dataset.repo_id=test/tiny_robomimic", f"--dataset.root={tiny_dataset}",
           "--steps=2", "--batch_size=2", "--num_workers=0", "--save_freq=2", "--wandb.enable=false",
           f"--output_dir={out}"]  # fmt: skip
    result = subprocess.run(cmd, capture_output=True, text=True, env=hub_env(hub), timeout=300)
    assert result.returncode == 0, result.stderr[-3000:]
    eval_dir = out / "eval" / "test_seed100000"
    eval_dir.mkdir(parents=True)
    overall = {"n_episodes": 10, "pc_success": 80.0, "avg_max_reward": 0.8, "avg_sum_reward": 0.8}
    (eval_dir / "eval_info.json").write_text(json.dumps({"overall": overall}))
    return out, result


def weights(run: Path) -> Path:
    return run / "checkpoints" / "last" / "pretrained_model" / "model.safetensors"


@pytest.fixture(scope="module")
def pushed(hub, trained_run, tmp_path_factory):
    """The run pushed again with `lerobot-dinov3 push`, then both repos (this one and the one lerobot-train
    pushed) downloaded by `from_pretrained` in one fresh client process, as a user's machine would."""
    run, _ = trained_run
    push = subprocess.run([lerobot_script("lerobot-dinov3"), "push", str(run), "--repo-id", "lab/dinov3-lift"],
                          capture_output=True, text=True, env=hub_env(hub), timeout=300)  # fmt: skip
    assert push.returncode == 0, push.stderr[-3000:]
    out = tmp_path_factory.mktemp("downloaded")
    repos = {"lab/dinov3-lift": out / "cli.safetensors", "lab/pushed-by-train": out / "train.safetensors"}
    targets = {repo_id: str(path) for repo_id, path in repos.items()}
    code = (
        "from safetensors.torch import save_file\n"
        "from lerobot_dinov3.policy.modeling_diffusion_dinov3 import DiffusionDinov3Policy\n"
        f"for repo_id, path in {targets!r}.items():\n"
        "    p = DiffusionDinov3Policy.from_pretrained(repo_id)\n"
        "    save_file({k: v.contiguous() for k, v in p.state_dict().items()}, path)"
    )
    loaded = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=hub_env(hub),
                            timeout=300)  # fmt: skip
    assert loaded.returncode == 0, loaded.stderr[-3000:]
    return push, loaded, repos


def assert_same_weights(saved: Path, downloaded: Path) -> None:
    original, client = load_file(saved), load_file(downloaded)
    assert original.keys() <= client.keys()
    assert all(torch.equal(original[k], client[k]) for k in original)


def test_push_command_round_trips_bit_identical_weights(hub, trained_run, pushed):
    run, _ = trained_run
    push, loaded, downloaded = pushed
    assert weights(run).stat().st_size > 10 * 1024 * 1024
    assert f"{hub.url}/lab/dinov3-lift" in push.stdout
    _, repo = hub.hub.snapshot("lab/dinov3-lift")  # the current revision
    assert any(p.stat().st_size > 10 * 1024 * 1024 for p in (hub.hub.root / ".lfs").iterdir())  # via LFS
    card = (repo / "README.md").read_text()
    assert "| vision encoder | `resnet18` |" in card and "| encoder regime | `scratch` |" in card
    assert "| training steps | 2 |" in card and "test/tiny_robomimic" in card
    assert "0.80 [0.49, 0.94] (8/10)" in card
    assert_same_weights(weights(run), downloaded["lab/dinov3-lift"])
    for output in (push.stdout, push.stderr, loaded.stdout, loaded.stderr):
        assert TOKEN not in output


def test_lerobot_train_push_to_hub_against_a_custom_endpoint(hub, trained_run, pushed):
    run, result = trained_run
    _, _, downloaded = pushed
    assert TOKEN not in result.stdout + result.stderr
    _, repo = hub.hub.snapshot("lab/pushed-by-train")
    assert {"README.md", "config.json", "model.safetensors", "policy_preprocessor.json"} <= {
        p.name for p in repo.iterdir()
    }
    assert "| encoder regime | `scratch` |" in (repo / "README.md").read_text()
    assert_same_weights(weights(run), downloaded["lab/pushed-by-train"])


def test_push_of_a_directory_without_a_policy_is_one_clear_error(hub, tmp_path):
    result = subprocess.run([lerobot_script("lerobot-dinov3"), "push", str(tmp_path), "--repo-id", "lab/x"],
                            capture_output=True, text=True, env=hub_env(hub), timeout=120)  # fmt: skip
    assert result.returncode == 2
    assert result.stderr.strip().startswith("lerobot-dinov3 push: error:") and "no saved policy found" in result.stderr
    assert "Traceback" not in result.stderr


def _truncate_weights(model: Path) -> str:
    weights = model / "model.safetensors"
    weights.write_bytes(weights.read_bytes()[: weights.stat().st_size // 2])
    return "model.safetensors"


def _nan_weight(model: Path) -> str:
    from safetensors.torch import save_file

    tensors = load_file(model / "model.safetensors")
    key = sorted(k for k, v in tensors.items() if v.is_floating_point())[0]
    tensors[key][0] = float("nan")
    save_file(tensors, model / "model.safetensors")
    return "NaN"


def _drop_tensor(model: Path) -> str:
    from safetensors.torch import save_file

    tensors = load_file(model / "model.safetensors")
    del tensors[sorted(tensors)[-1]]
    save_file(tensors, model / "model.safetensors")
    return "missing tensor"


def _break_config(model: Path) -> str:
    (model / "config.json").write_text((model / "config.json").read_text()[:-20])
    return "config.json"


def _drop_postprocessor(model: Path) -> str:
    (model / "policy_postprocessor.json").unlink()
    return "policy_postprocessor.json"


def _break_normalizer_state(model: Path) -> str:
    state = next(model.glob("policy_preprocessor_step_*_normalizer_processor.safetensors"))
    state.write_bytes(b"\x00" * 16)
    return state.name


@pytest.mark.parametrize("regime", ["frozen", "finetune"])
def test_a_dinov3_policy_passes_the_checkpoint_check(tiny_dinov3_dir, tmp_path, regime):
    """Frozen parameters are one tensor shared by the model and its EMA copy and saved once; the check
    counts them once, so push (and the grid's resume) accept every DINOv3 policy."""
    from lerobot_dinov3.envs.configs import RobomimicEnvConfig
    from lerobot_dinov3.hub.checkpoint_check import verify_pretrained_model
    from tiny_policy import save_tiny_policy

    path = save_tiny_policy(tmp_path / regime, RobomimicEnvConfig(action_space="abs"), vision_encoder="dinov3_vits16",
                            encoder_regime=regime, pretrained_encoder=str(tiny_dinov3_dir), use_ema=True)  # fmt: skip
    from safetensors import safe_open

    from lerobot_dinov3.policy.modeling_diffusion_dinov3 import DiffusionDinov3Policy

    with safe_open(str(path / "model.safetensors"), framework="pt") as f:
        saved = set(f.keys())
    names = set(DiffusionDinov3Policy.from_pretrained(path).state_dict())
    assert saved < names  # the shared tensors are in the file once: the case the check must accept
    verify_pretrained_model(path)


@pytest.mark.parametrize("damage", [_truncate_weights, _nan_weight, _drop_tensor, _break_config, _drop_postprocessor,
                                    _break_normalizer_state])  # fmt: skip
def test_push_refuses_a_corrupt_checkpoint_before_uploading_anything(hub, trained_run, tmp_path, damage, capsys):
    """In process (the CLI's own entry point): the check runs before the Hub client is ever called."""
    import shutil

    from lerobot_dinov3.cli import main

    model = tmp_path / "policy"
    shutil.copytree(trained_run[0] / "checkpoints" / "last" / "pretrained_model", model)
    expected = damage(model)
    assert main(["push", str(model), "--repo-id", "lab/corrupt"]) == 2
    stderr = capsys.readouterr().err
    assert stderr.strip().startswith("lerobot-dinov3 push: error:") and expected in stderr
    assert "Traceback" not in stderr
    assert not list(hub.hub.root.rglob("corrupt*")), "a repo was created for a refused push"
