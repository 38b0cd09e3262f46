"""EMA schedule, save -> load round trips, inference schedulers, and pretrained-weight error messages."""

from __future__ import annotations

import urllib.error

import pytest
import torch

from policy_helpers import make_config, observation, train_steps


def _new_policy(**overrides):
    from lerobot_dinov3.policy.modeling_diffusion_dinov3 import DiffusionDinov3Policy

    return DiffusionDinov3Policy(make_config(**overrides))


def _actions(policy, seed: int = 7) -> torch.Tensor:
    policy.eval()
    policy.reset()
    torch.manual_seed(seed)
    noise = torch.randn(1, 16, 10)
    history = {k: torch.stack([v, v], dim=1) for k, v in observation().items()}  # n_obs_steps = 2
    return policy.predict_action_chunk(history, noise=noise)


def test_ema_decay_is_diffusion_policys_schedule():
    policy = _new_policy(vision_encoder="resnet18", encoder_regime="scratch")
    ema = policy.ema
    for step in (1, 2, 3, 10, 100, 1000, 10**6):
        ema.step.fill_(step)
        expected = 0.0 if step <= 1 else min(0.9999, max(0.0, 1 - (1 + (step - 1) / 1.0) ** -0.75))
        assert ema.decay == pytest.approx(expected, abs=1e-12), step


def test_ema_tracks_the_weights_with_that_decay():
    policy = _new_policy(vision_encoder="resnet18", encoder_regime="scratch")
    name = "unet.final_conv.1.weight"
    trained = dict(policy.diffusion.named_parameters())[name]
    averaged = dict(policy.ema.model.named_parameters())[name]
    expected = averaged.detach().clone()
    from lerobot.optim import AdamWConfig

    optimizer = AdamWConfig(lr=1e-2, weight_decay=0.0).build(policy.get_optim_params())
    from policy_helpers import training_batch

    policy.train()
    for step in range(1, 5):
        loss, _ = policy.forward(training_batch(seed=step))
        loss.backward()
        optimizer.step()
        optimizer.zero_grad()
        policy.update()
        decay = 0.0 if step <= 1 else 1 - (1 + (step - 1)) ** -0.75
        expected = decay * expected + (1 - decay) * trained.detach()
        assert torch.allclose(averaged, expected, atol=1e-6), step
    assert int(policy.ema.step) == 4
    assert not torch.equal(averaged, trained)


def test_eval_mode_acts_with_the_ema_weights():
    policy = _new_policy(vision_encoder="resnet18", encoder_regime="scratch")
    train_steps(policy, steps=3)
    with_ema = _actions(policy)
    policy.ema = None  # same trained weights, no average
    assert not torch.equal(with_ema, _actions(policy))


@pytest.mark.parametrize("use_ema", [True, False])
@pytest.mark.parametrize("encoder", ["dinov3_vits16", "resnet18"])
def test_save_load_gives_bit_identical_actions(tmp_path, pretrained_dirs, encoder, use_ema):
    from lerobot_dinov3.policy.modeling_diffusion_dinov3 import DiffusionDinov3Policy

    source = tmp_path / "encoder-copy"
    import shutil

    shutil.copytree(pretrained_dirs[encoder], source)
    policy = _new_policy(vision_encoder=encoder, encoder_regime="finetune", pretrained_encoder=str(source),
                         use_ema=use_ema)  # fmt: skip
    train_steps(policy, steps=2)
    before = _actions(policy)
    policy.save_pretrained(tmp_path / "saved")
    shutil.rmtree(source)  # loading a saved policy must not need the pretrained encoder any more
    loaded = DiffusionDinov3Policy.from_pretrained(tmp_path / "saved")
    assert torch.equal(before, _actions(loaded))
    original, reloaded = policy.state_dict(), loaded.state_dict()
    assert original.keys() == reloaded.keys()
    assert all(torch.equal(original[k], reloaded[k]) for k in original)


@pytest.mark.parametrize(("scheduler", "steps"), [("DDPM", 100), ("DDIM", 10)])
def test_ddpm_and_ddim_give_finite_actions(scheduler, steps):
    policy = _new_policy(vision_encoder="resnet18", encoder_regime="scratch", noise_scheduler_type=scheduler,
                         num_inference_steps=steps)  # fmt: skip
    assert policy.diffusion.num_inference_steps == steps
    policy.eval()
    action = policy.select_action(observation(batch_size=2))
    assert action.shape == (2, 10) and torch.isfinite(action).all()
    assert len(policy._queues["action"]) == policy.config.n_action_steps - 1


def test_gated_dinov3_without_hub_access_says_how_to_fix(monkeypatch):
    from lerobot_dinov3.policy.pretrained_encoders import PretrainedEncoderError

    monkeypatch.setenv("HF_HUB_OFFLINE", "1")
    with pytest.raises(PretrainedEncoderError) as err:
        _new_policy(encoder_regime="frozen")
    message = str(err.value)
    assert "facebook/dinov3-vits16-pretrain-lvd1689m" in message
    assert "HF_TOKEN" in message and "--policy.pretrained_encoder=/path/to/dir" in message
    assert "encoder_regime=scratch" in message
    assert err.value.__cause__ is None and err.value.__suppress_context__


def test_missing_local_dinov3_directory(tmp_path):
    from lerobot_dinov3.policy.pretrained_encoders import PretrainedEncoderError

    with pytest.raises(PretrainedEncoderError, match="neither an existing directory nor a Hub repo id"):
        _new_policy(encoder_regime="finetune", pretrained_encoder=str(tmp_path / "nope" / "dinov3"))


def test_torchvision_weights_offline_say_where_to_put_them(monkeypatch, tmp_path):
    from lerobot_dinov3.policy.pretrained_encoders import PretrainedEncoderError

    def offline(*args, **kwargs):
        raise urllib.error.URLError("no network")

    monkeypatch.setattr(torch.hub, "load_state_dict_from_url", offline)
    monkeypatch.setenv("TORCH_HOME", str(tmp_path))
    with pytest.raises(PretrainedEncoderError, match=r"resnet18-f37072fd\.pth .*pretrained_encoder=/path/to/dir"):
        _new_policy(vision_encoder="resnet18", encoder_regime="frozen")


def test_resnet_directory_without_weights(tmp_path):
    from lerobot_dinov3.policy.pretrained_encoders import PretrainedEncoderError

    with pytest.raises(PretrainedEncoderError, match="has no model.safetensors"):
        _new_policy(vision_encoder="resnet18", encoder_regime="frozen", pretrained_encoder=str(tmp_path))
