"""Several noise draws per encoded observation: the same loss as repeating the whole batch, for the price of
one encoder pass."""

from __future__ import annotations

import pytest
import torch

from policy_helpers import make_config, training_batch


def _policy(draws: int):
    from lerobot_dinov3.policy.modeling_diffusion_dinov3 import DiffusionDinov3Policy

    torch.manual_seed(0)
    # A fixed (centre) crop, so the encoder itself draws no random numbers and the two losses below can be
    # compared draw for draw.
    config = make_config(vision_encoder="resnet18", encoder_regime="scratch", crop_is_random=False, num_inference_steps=10,
                         noise_draws_per_observation=draws)  # fmt: skip
    policy = DiffusionDinov3Policy(config)
    policy.train()
    return policy


def _seeded_loss(policy, batch, seed: int = 7) -> torch.Tensor:
    torch.manual_seed(seed)
    loss, _ = policy.forward(batch)
    return loss


def test_k_draws_equal_the_loss_of_the_batch_repeated_k_times():
    draws = 3
    policy = _policy(draws)
    reference = _policy(1)
    reference.load_state_dict(policy.state_dict())
    batch = training_batch(batch_size=4)
    batch["action_is_pad"][1, 10:] = True  # the padding mask must follow its window
    repeated = {key: value.repeat_interleave(draws, dim=0) for key, value in batch.items()}

    loss = _seeded_loss(policy, batch)
    expected = _seeded_loss(reference, repeated)
    torch.testing.assert_close(loss, expected)
    assert not torch.allclose(loss, _seeded_loss(reference, batch)), "K draws must differ from one draw"

    loss.backward()
    expected.backward()
    for (name, p), q in zip(policy.diffusion.named_parameters(), reference.diffusion.parameters(), strict=True):
        torch.testing.assert_close(p.grad, q.grad, rtol=1e-4, atol=1e-6, msg=name)


def test_encoders_run_once_per_window_and_the_unet_sees_every_draw():
    draws = 4
    policy = _policy(draws)
    encoder_batches, unet_batches = [], []
    for encoder in policy.diffusion.camera_encoders():
        encoder.register_forward_hook(lambda module, args, out: encoder_batches.append(args[0].shape[0]))
    policy.diffusion.unet.register_forward_hook(lambda module, args, out: unet_batches.append(args[0].shape[0]))

    policy.forward(training_batch(batch_size=5))

    # Two cameras, each encoding 5 windows x 2 observation steps once.
    assert encoder_batches == [10, 10]
    assert unet_batches == [5 * draws]


def test_inference_is_unchanged_by_the_number_of_draws():
    from policy_helpers import observation

    policy, reference = _policy(3), _policy(1)
    reference.load_state_dict(policy.state_dict())
    policy.eval(), reference.eval()
    obs = observation(batch_size=2)
    obs_steps = {key: torch.stack([value, value], dim=1) for key, value in obs.items()}

    def chunk(p):
        torch.manual_seed(3)  # the initial noise and DDPM's per-step noise
        return p.predict_action_chunk(obs_steps)

    torch.testing.assert_close(chunk(policy), chunk(reference))


def test_zero_draws_are_refused():
    with pytest.raises(ValueError, match="noise_draws_per_observation must be >= 1"):
        make_config(vision_encoder="resnet18", encoder_regime="scratch", noise_draws_per_observation=0)
