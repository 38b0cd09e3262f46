"""`compile_model=true`: the U-Net and the camera backbones run torch.compile'd, with unchanged results."""

from __future__ import annotations

import uuid

import pytest
import torch

from policy_helpers import needs_native_bf16, observation, pretrained_policy, training_batch

pytestmark = pytest.mark.slow


def _policy(pretrained_dirs, encoder_regime: str = "finetune", **overrides):
    """A tiny DINOv3 policy (2 DDIM steps) with seeded heads: equal weights every call. One U-Net level: each
    channel width adds its own C++ kernels, which a cold inductor cache (a new machine) compiles one by one."""
    torch.manual_seed(0)
    return pretrained_policy("dinov3_vits16", encoder_regime, pretrained_dirs, down_dims=(16,),
                             diffusion_step_embed_dim=16, noise_scheduler_type="DDIM", num_train_timesteps=20,
                             num_inference_steps=2, **overrides)  # fmt: skip


def _compiled(module: torch.nn.Module) -> bool:
    return module._compiled_call_impl is not None


def _loss_and_grads(policy, seed: int):
    policy.train()
    torch.manual_seed(seed)  # the same noise and timesteps for both policies
    loss, _ = policy.forward(training_batch(seed=seed))
    policy.zero_grad()
    loss.backward()
    grads = {name: p.grad.clone() for name, p in policy.named_parameters() if p.grad is not None}
    return loss.detach(), grads


def _actions(policy) -> torch.Tensor:
    """One DDIM action chunk in eval mode (the EMA copy), from fixed observations and noise."""
    policy.eval()
    policy.reset()
    batch = {k: v.unsqueeze(1).expand(-1, 2, *v.shape[1:]) for k, v in observation().items()}
    noise = torch.randn(1, 16, 10, generator=torch.Generator().manual_seed(2))
    return policy.predict_action_chunk(batch, noise=noise)


def test_compile_model_compiles_unet_and_backbones_of_both_copies_with_unchanged_results(pretrained_dirs):
    """Compiled and plain policies from the same weights: equal actions, losses and gradients, before and
    after two optimizer steps, and the EMA copy's compiled forward runs the averaged weights."""
    from torch._dynamo.utils import counters

    # One encoder for both cameras: fewer graphs to compile, the same code paths.
    shared = {"use_separate_rgb_encoder_per_camera": False}
    plain = _policy(pretrained_dirs, **shared)
    compiled = _policy(pretrained_dirs, compile_model=True, compile_mode="default", **shared)
    # In place: parameter names (and so checkpoints) are the same compiled or not.
    assert compiled.state_dict().keys() == plain.state_dict().keys()
    for model in (compiled.diffusion, compiled.ema.model):
        assert _compiled(model.unet)
        assert all(_compiled(e.features.pretrained_module) for e in model.camera_encoders())
    assert not any(_compiled(e.features.pretrained_module) for e in plain.diffusion.camera_encoders())

    counters.clear()
    # Inference first, so that its graphs exist before training changes the weights they must keep reading.
    torch.testing.assert_close(_actions(compiled), _actions(plain), rtol=1e-4, atol=1e-4)
    optimizers = {id(p): torch.optim.SGD(p.get_optim_params(), lr=0.1) for p in (plain, compiled)}
    for seed in (0, 1):
        loss, grads = _loss_and_grads(compiled, seed)
        expected_loss, expected_grads = _loss_and_grads(plain, seed)
        torch.testing.assert_close(loss, expected_loss, rtol=1e-4, atol=1e-5)
        assert grads.keys() == expected_grads.keys()
        for name, grad in grads.items():
            # Inductor reorders fp32 sums: compare each gradient as a whole, not element by element.
            assert (grad - expected_grads[name]).norm() <= 1e-3 * expected_grads[name].norm() + 1e-8, name
        for policy in (plain, compiled):
            _loss_and_grads(policy, seed)  # the same gradients again, this time kept for the optimizer
            optimizers[id(policy)].step()
            policy.update()
    assert counters["stats"]["unique_graphs"] > 0  # dynamo really compiled something
    # The EMA copy's compiled graphs read its updated weights, not the ones they were compiled with.
    actions = _actions(compiled)
    torch.testing.assert_close(actions, _actions(plain), rtol=1e-4, atol=1e-4)
    assert not torch.allclose(actions, _actions(_policy(pretrained_dirs, **shared)), rtol=1e-3, atol=1e-3)


def test_compiled_frozen_backbone_fills_the_feature_cache_with_the_live_features(pretrained_dirs):
    """The frozen regime's training path: cache misses run the compiled backbone without gradients."""
    policies = [_policy(pretrained_dirs, encoder_regime="frozen", use_ema=False, crop_is_random=False,
                        use_separate_rgb_encoder_per_camera=True, **compiled)
                for compiled in ({}, {"compile_model": True, "compile_mode": "default"})]  # fmt: skip
    batch = training_batch(batch_size=2)
    batch["index"] = torch.tensor([3, 9])
    batch["observation.state_is_pad"] = torch.zeros(2, 2, dtype=torch.bool)
    batch["observation.images"] = torch.stack([batch[k] for k in sorted(batch) if k.startswith("observation.images.")],
                                              dim=-4)  # fmt: skip
    assert _compiled(policies[1].diffusion.camera_encoders()[0].features.pretrained_module)
    conditioning = []
    for policy in policies:
        policy.train()
        assert policy.diffusion.camera_encoders()[0].feature_cache is not None
        conditioning.append(policy.diffusion._prepare_global_conditioning(batch))
    torch.testing.assert_close(conditioning[1], conditioning[0], rtol=2e-3, atol=1e-4)  # the cache holds float16

    # Evaluation runs the compiled frozen backbone live, with the plain policy's actions.
    torch.testing.assert_close(_actions(policies[1]), _actions(policies[0]), rtol=1e-4, atol=1e-4)


@pytest.mark.parametrize("precision", ["fp32", pytest.param("bf16", marks=needs_native_bf16)])
def test_compiled_frozen_backbone_folds_its_weights_into_the_graph(pretrained_dirs, precision):
    """A compiled frozen backbone is traced with inductor's freezing: its weights are folded into the graph
    as constants, so a weight changed behind its back after the first call is not seen, while the plain one
    sees it. That is right only because frozen weights never change, which is why nothing else is compiled
    this way (the first test shows the rest re-read theirs)."""
    # SpatialSoftmax pooling: the backbone's output is the patch-token grid, which depends on every weight
    # (a tiny random ViT's CLS token hardly depends on the patches).
    policies = [_policy(pretrained_dirs, encoder_regime="frozen", use_ema=False, precision=precision,
                        dinov3_pooling="spatial_softmax", **compiled)
                for compiled in ({}, {"compile_model": True, "compile_mode": "default"})]  # fmt: skip
    encoders = [policy.diffusion.camera_encoders()[0] for policy in policies]
    assert encoders[1].compiled and not encoders[0].compiled
    images = torch.rand(2, 3, 32, 32, generator=torch.Generator().manual_seed(3))
    autocast = torch.autocast("cpu", dtype=torch.bfloat16, enabled=precision == "bf16")
    outputs = []
    for encoder in encoders:
        with autocast:
            before = encoder._frozen_backbone(images)
            with torch.no_grad():  # flips the patch embeddings, which the patch tokens follow
                encoder.features.pretrained_module.embeddings.patch_embeddings.weight.neg_()
            outputs.append((before.float(), encoder._frozen_backbone(images).float()))
    (plain_before, plain_after), (compiled_before, compiled_after) = outputs
    tolerance = 3e-2 if precision == "bf16" else 1e-4
    torch.testing.assert_close(compiled_before, plain_before, rtol=tolerance, atol=tolerance)
    assert (plain_after - plain_before).abs().max() > 0.5
    torch.testing.assert_close(compiled_after, compiled_before)


def test_compile_caches_are_keyed_by_the_vector_isa_and_thread_count(pretrained_dirs, monkeypatch):
    """torch's on-disk graph cache does not key a CPU graph by the vector ISA its kernels were generated for
    (nor by the thread count): an AVX-512 graph was served under ATEN_CPU_CAPABILITY=avx2 and crashed its
    process. Compiling a policy puts both into the key: a graph cached under one ISA is not reused under
    another, and is reused under the same one."""
    import torch.compiler.config
    from torch._dynamo.utils import counters

    from lerobot_dinov3.policy import compiled_modules

    monkeypatch.setattr(torch.compiler.config, "cache_key_tag", "users-own-tag")  # restored after the test
    _policy(pretrained_dirs, compile_model=True, compile_mode="default")
    assert torch.compiler.config.cache_key_tag == (
        f"users-own-tag|lerobot_dinov3:isa={compiled_modules.vector_isa()},threads={torch.get_num_threads()}"
    )
    # The ISA is the one inductor generates for, which ATEN_CPU_CAPABILITY lowers.
    native = compiled_modules.vector_isa()
    with monkeypatch.context() as env:  # whatever the variable was (a capped run sets it) is back after this
        env.setenv("ATEN_CPU_CAPABILITY", "default")
        lowered = compiled_modules.vector_isa()
    assert lowered != native or native == "INVALID_VEC_ISA"

    def compile_once() -> dict:
        torch._dynamo.reset()
        counters.clear()
        torch.compile(lambda x: (x * 3).cos() + 1)(torch.ones(3))
        return dict(counters["inductor"])

    compile_once()  # cached under this machine's tag, if it was not already
    assert compile_once() == {"fxgraph_cache_hit": 1}
    monkeypatch.setattr(compiled_modules, "vector_isa", lambda: f"another-isa-{uuid.uuid4().hex}")
    compiled_modules.tag_compile_caches()
    assert compile_once() == {"fxgraph_cache_miss": 1}
    torch._dynamo.reset()
