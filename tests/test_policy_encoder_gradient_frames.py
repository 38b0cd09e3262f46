"""`encoder_gradient_frames=last`: the same conditioning and loss as Diffusion Policy's, with the encoders
back-propagated through the newest observation step only."""

from __future__ import annotations

import pytest
import torch

from policy_helpers import CAMERAS, make_config, observation, training_batch


def _policy(frames: str):
    from lerobot_dinov3.policy.modeling_diffusion_dinov3 import DiffusionDinov3Policy

    torch.manual_seed(0)
    # A fixed (centre) crop: the encoder draws no random numbers, so both settings see the same pixels.
    config = make_config(vision_encoder="resnet18", encoder_regime="scratch", crop_is_random=False,
                         num_inference_steps=10, encoder_gradient_frames=frames)  # fmt: skip
    policy = DiffusionDinov3Policy(config)
    policy.train()
    return policy


def _backward(policy):
    """The loss, and the gradients it leaves on each camera's input images and on the U-Net."""
    batch = training_batch(batch_size=3)
    for key in CAMERAS:
        batch[key].requires_grad_(True)
    torch.manual_seed(7)  # the loss's noise and timesteps
    loss, _ = policy.forward(batch)
    loss.backward()
    unet = {name: p.grad for name, p in policy.diffusion.unet.named_parameters()}
    return loss, {key: batch[key].grad for key in CAMERAS}, unet


def test_only_the_newest_step_trains_the_encoders_and_the_loss_is_unchanged():
    last, reference = _policy("last"), _policy("all")
    reference.load_state_dict(last.state_dict())

    loss, image_grads, unet_grads = _backward(last)
    expected, expected_image_grads, expected_unet_grads = _backward(reference)

    torch.testing.assert_close(loss, expected)
    for key in CAMERAS:
        earlier, newest = image_grads[key][:, 0], image_grads[key][:, 1]
        assert torch.count_nonzero(earlier) == 0, f"{key}: the earlier step's images must not get a gradient"
        assert torch.count_nonzero(expected_image_grads[key][:, 0]) > 0, "with `all` every step does"
        torch.testing.assert_close(newest, expected_image_grads[key][:, 1], rtol=1e-4, atol=1e-7)
    # The U-Net is conditioned on, and learns from, every step's features either way.
    for name, grad in unet_grads.items():
        torch.testing.assert_close(grad, expected_unet_grads[name], rtol=1e-4, atol=1e-6, msg=name)


def test_the_earlier_steps_are_encoded_without_autograd():
    policy = _policy("last")
    recorded = []
    for encoder in policy.diffusion.camera_encoders():
        encoder.register_forward_hook(lambda module, args, out: recorded.append((args[0].shape[0], out.requires_grad)))

    policy.forward(training_batch(batch_size=5))

    # Per camera: the 5 windows' earlier step without autograd, then their newest step with it.
    assert recorded == [(5, False), (5, False), (5, True), (5, True)]


def test_inference_is_the_same_with_either_setting():
    policy, reference = _policy("last"), _policy("all")
    reference.load_state_dict(policy.state_dict())
    policy.eval(), reference.eval()
    obs = observation(batch_size=2)
    obs_steps = {key: torch.stack([value, value * 0.5], dim=1) for key, value in obs.items()}

    def chunk(p):
        torch.manual_seed(3)
        return p.predict_action_chunk(obs_steps)

    torch.testing.assert_close(chunk(policy), chunk(reference))


def test_bad_settings_are_refused():
    with pytest.raises(ValueError, match="Unknown encoder_gradient_frames 'first'"):
        make_config(vision_encoder="resnet18", encoder_regime="scratch", encoder_gradient_frames="first")
    with pytest.raises(ValueError, match="encoder_regime='frozen' trains none"):
        make_config(vision_encoder="resnet18", encoder_regime="frozen", encoder_gradient_frames="last")
