"""What each encoder regime trains, where its weights come from, and the optimizer groups it produces."""

from __future__ import annotations

import pytest
import torch

from policy_helpers import make_config, pretrained_policy, train_steps

ENCODERS = ("dinov3_vits16", "resnet18")


def _backbone_state(policy) -> dict[str, torch.Tensor]:
    return {
        f"{i}.{k}": v.detach().clone()
        for i, enc in enumerate(policy.diffusion.camera_encoders())
        for k, v in enc.features.pretrained_module.state_dict().items()
    }


def _saved_dinov3(path) -> dict[str, torch.Tensor]:
    from transformers import DINOv3ViTModel

    return DINOv3ViTModel.from_pretrained(path).state_dict()


@pytest.mark.parametrize("encoder", ENCODERS)
def test_frozen_weights_stay_bit_identical_and_out_of_the_optimizer(encoder, pretrained_dirs):
    policy = pretrained_policy(encoder, "frozen", pretrained_dirs)
    before = _backbone_state(policy)
    train_steps(policy, steps=2)
    after = _backbone_state(policy)
    assert before.keys() == after.keys()
    assert all(torch.equal(before[k], after[k]) for k in before)
    optimized = {id(p) for g in policy.get_optim_params() for p in g["params"]}
    for encoder_module in policy.diffusion.camera_encoders():
        assert not any(id(p) in optimized for p in encoder_module.pretrained_parameters())
        # lerobot-train calls policy.train() every step: the frozen backbone must stay in eval mode.
        policy.train()
        assert not encoder_module.features.pretrained_module.training


def test_frozen_weights_are_the_pretrained_ones(pretrained_dirs):
    policy = pretrained_policy("dinov3_vits16", "frozen", pretrained_dirs)
    saved = _saved_dinov3(pretrained_dirs["dinov3_vits16"])
    vit = policy.diffusion.camera_encoders()[0].features.vit.state_dict()
    assert saved.keys() == vit.keys()
    assert all(torch.equal(saved[k], vit[k]) for k in saved)


def test_frozen_resnet_keeps_its_pretrained_batchnorm_in_eval_mode(pretrained_dirs):
    from safetensors.torch import load_file

    saved = load_file(pretrained_dirs["resnet18"] / "model.safetensors")
    policy = pretrained_policy("resnet18", "frozen", pretrained_dirs)
    trunk = policy.diffusion.camera_encoders()[1].features.pretrained_module
    assert torch.equal(trunk[0].weight, saved["conv1.weight"])
    assert torch.equal(trunk[7][1].conv2.weight, saved["layer4.1.conv2.weight"])
    # torchvision's BatchNorm with its pretrained statistics (fresh GroupNorms would never be trained here).
    assert isinstance(trunk[1], torch.nn.BatchNorm2d)
    assert torch.equal(trunk[1].running_mean, saved["bn1.running_mean"])
    train_steps(policy, steps=2)
    assert not any(m.training for m in trunk.modules() if isinstance(m, torch.nn.BatchNorm2d))
    assert torch.equal(trunk[1].running_mean, saved["bn1.running_mean"])  # no statistic drift
    assert torch.equal(trunk[7][1].bn2.running_var, saved["layer4.1.bn2.running_var"])
    # The paper-literal variant: robomimic's GroupNorm (channels // 16 groups) in place of BatchNorm.
    literal = pretrained_policy("resnet18", "frozen", pretrained_dirs, use_group_norm=True)
    gn_trunk = literal.diffusion.camera_encoders()[1].features.pretrained_module
    assert isinstance(gn_trunk[1], torch.nn.GroupNorm) and gn_trunk[1].num_groups == 64 // 16
    assert torch.equal(gn_trunk[0].weight, saved["conv1.weight"])


def test_scratch_and_finetune_resnets_use_group_norm(pretrained_dirs):
    for regime in ("scratch", "finetune"):
        trunk = pretrained_policy("resnet18", regime, pretrained_dirs).diffusion.camera_encoders()[0].features
        assert isinstance(trunk.pretrained_module[1], torch.nn.GroupNorm), regime


@pytest.mark.parametrize("encoder", ENCODERS)
def test_finetune_changes_pretrained_weights_at_the_scaled_lr(encoder, pretrained_dirs):
    policy = pretrained_policy(encoder, "finetune", pretrained_dirs, encoder_lr_scale=0.1)
    before = _backbone_state(policy)
    groups = policy.get_optim_params()
    assert [g.get("lr") for g in groups] == [None, pytest.approx(1e-5)]
    backbone_ids = {id(p) for enc in policy.diffusion.camera_encoders() for p in enc.pretrained_parameters()}
    assert {id(p) for p in groups[1]["params"]} == {
        i for i in backbone_ids if any(id(p) == i and p.requires_grad for p in policy.parameters())
    }
    train_steps(policy, steps=2)
    after = _backbone_state(policy)
    changed = [k for k in before if not torch.equal(before[k], after[k])]
    assert len(changed) > len(before) // 3


@pytest.mark.parametrize("encoder", ENCODERS)
def test_trainable_parameter_counts_match_each_regime(encoder, pretrained_dirs):
    counts = {}
    for regime in ("scratch", "frozen", "finetune"):
        policy = pretrained_policy(encoder, regime, pretrained_dirs)
        trainable = sum(p.numel() for g in policy.get_optim_params() for p in g["params"])
        backbone = sum(
            p.numel() for enc in policy.diffusion.camera_encoders() for p in enc.features.pretrained_module.parameters()
        )
        total = sum(p.numel() for p in policy.diffusion.parameters())
        counts[regime] = (trainable, backbone, total)
    frozen_trainable, frozen_backbone, frozen_total = counts["frozen"]
    assert frozen_trainable == frozen_total - frozen_backbone
    finetune_trainable, _, finetune_total = counts["finetune"]
    # Only DINOv3's mask token (a pretraining-only parameter, never used here) is left out.
    mask_tokens = 2 * 32 if encoder == "dinov3_vits16" else 0
    assert finetune_trainable == finetune_total - mask_tokens
    if encoder == "resnet18":
        assert counts["scratch"][0] == finetune_trainable


def test_scratch_never_reads_pretrained_weights(tmp_path):
    from lerobot_dinov3.policy.modeling_diffusion_dinov3 import DiffusionDinov3Policy

    missing = tmp_path / "does-not-exist"
    for encoder in ENCODERS:
        policy = DiffusionDinov3Policy(make_config(vision_encoder=encoder, encoder_regime="scratch",
                                                   pretrained_encoder=str(missing)))  # fmt: skip
        assert sum(p.numel() for g in policy.get_optim_params() for p in g["params"]) > 0
    # Scratch builds the shipped ViT-S/16 geometry (12 blocks of width 384, 4 registers).
    encoder = DiffusionDinov3Policy(make_config(encoder_regime="scratch")).diffusion.rgb_encoder[0]
    vit = encoder.features.vit
    assert (vit.config.hidden_size, vit.config.num_hidden_layers, vit.config.num_register_tokens) == (384, 12, 4)


def test_finetune_last_n_blocks_trains_only_those_blocks(pretrained_dirs):
    policy = pretrained_policy("dinov3_vits16", "finetune", pretrained_dirs, finetune_last_n_blocks=1)
    vit = policy.diffusion.camera_encoders()[0].features.vit
    trainable = {n for n, p in vit.named_parameters() if p.requires_grad}
    assert trainable and all(n.startswith(("model.layer.2.", "norm.")) for n in trainable)
    before = vit.model.layer[0].mlp.up_proj.weight.clone()
    train_steps(policy, steps=2)
    assert torch.equal(before, vit.model.layer[0].mlp.up_proj.weight)


def test_fitted_truncated_and_resized_vit_inputs(pretrained_dirs):
    fitted = pretrained_policy("dinov3_vits16", "frozen", pretrained_dirs, dinov3_pooling="spatial_softmax")
    assert fitted.diffusion.camera_encoders()[0].features.grid == (5, 5)  # 76 px crop -> 80 px -> 5x5 patches
    truncated = pretrained_policy("dinov3_vits16", "frozen", pretrained_dirs, dinov3_pooling="spatial_softmax",
                                  dinov3_crop_fit="truncate")  # fmt: skip
    assert truncated.diffusion.camera_encoders()[0].features.grid == (4, 4)  # the paper's 4x4 of 76 px
    resized = pretrained_policy("dinov3_vits16", "frozen", pretrained_dirs, encoder_input_size=96)
    assert resized.diffusion.camera_encoders()[0].features.grid == (6, 6)
    for policy in (fitted, truncated, resized):
        train_steps(policy, steps=1)


def test_random_crop_is_per_sample_in_train_and_centred_in_eval():
    from lerobot_dinov3.policy.vision_encoders import RandomOrCenterCrop

    crop = RandomOrCenterCrop((76, 76), random=True)
    images = torch.arange(84 * 84, dtype=torch.float32).reshape(1, 1, 84, 84).repeat(64, 3, 1, 1)
    crop.train()
    corners = crop(images)[:, 0, 0, 0]
    assert corners.unique().numel() > 10  # independent offsets per image
    crop.eval()
    assert torch.equal(crop(images), images[..., 4:80, 4:80])


def test_frame_keys_follow_lerobot_padding():
    from lerobot_dinov3.policy.feature_cache import FrozenFeatureCache

    index = torch.tensor([10, 20, 30])
    is_pad = torch.tensor([[False, False], [True, False], [False, False]])
    assert FrozenFeatureCache.frame_keys(index, is_pad).tolist() == [[9, 10], [20, 20], [29, 30]]
    three = torch.tensor([[True, True, False], [True, False, False], [False, False, False]])
    assert FrozenFeatureCache.frame_keys(index, three).tolist() == [[10, 10, 10], [19, 19, 20], [28, 29, 30]]


@pytest.mark.parametrize("encoder", ENCODERS)
def test_frozen_cache_matches_the_live_encoder_and_computes_each_frame_once(encoder, pretrained_dirs):
    from policy_helpers import training_batch

    policy = pretrained_policy(encoder, "frozen", pretrained_dirs, crop_is_random=False, frozen_cache_crops=1)
    model = policy.diffusion
    batch = training_batch(batch_size=4)
    batch["index"] = torch.tensor([5, 6, 7, 40])
    batch["observation.state_is_pad"] = torch.tensor([[False, False]] * 3 + [[True, False]])
    for key in ("observation.images.agentview", "observation.images.robot0_eye_in_hand"):
        batch[key][1, 0] = batch[key][0, 1]  # frame 5 appears twice: current frame of 0, previous of 1
        batch[key][2, 0] = batch[key][1, 1]
        batch[key][3, 0] = batch[key][3, 1]  # padded: a copy of the episode's first frame
    batch["observation.images"] = torch.stack(
        [batch[k] for k in ("observation.images.agentview", "observation.images.robot0_eye_in_hand")], dim=-4
    )
    calls = []
    for encoder_module in model.camera_encoders():
        backbone = encoder_module.features.backbone_features
        encoder_module.features.backbone_features = lambda x, f=backbone: calls.append(x.shape[0]) or f(x)
    model.train()
    cached = model._prepare_global_conditioning(batch)
    assert calls == [5, 5]  # frames 4, 5, 6, 7, 40 once per camera
    again = model._prepare_global_conditioning(batch)
    assert calls == [5, 5] and torch.equal(cached, again)
    model.eval()  # evaluation runs the encoder live
    live = model._prepare_global_conditioning(batch)
    assert torch.allclose(cached, live, atol=2e-3, rtol=2e-3)


def test_resnet_runs_channels_last_only_under_bf16():
    """`encoder_channels_last` hands the ResNet trunk NHWC inputs under bf16 autocast (oneDNN's fast path)
    and the default layout in fp32, and the layout does not change the features."""
    from lerobot_dinov3.policy.vision_encoders import make_camera_encoders

    torch.manual_seed(0)
    encoder = make_camera_encoders(make_config(vision_encoder="resnet18", encoder_regime="scratch"), 1, False)[0]
    encoder.eval()
    seen = []
    encoder.features.encoder.backbone[0].register_forward_pre_hook(
        lambda module, args: seen.append(args[0].is_contiguous(memory_format=torch.channels_last))
    )
    x = torch.rand(3, 3, 84, 84)
    with torch.no_grad():
        fp32 = encoder(x)
        with torch.autocast("cpu", dtype=torch.bfloat16):
            nhwc = encoder(x)
        encoder.features.channels_last = False
        with torch.autocast("cpu", dtype=torch.bfloat16):
            nchw = encoder(x)
    assert seen == [False, True, False]
    torch.testing.assert_close(nhwc.float(), nchw.float(), rtol=0.05, atol=0.05)
    torch.testing.assert_close(nhwc.float(), fp32, rtol=0.1, atol=0.1)


def test_dinov3_attention_auto_picks_eager_only_for_cpu_bf16_training(pretrained_dirs, monkeypatch):
    """`dinov3_attention=auto` trains under bf16 with transformers' eager attention (SDPA's CPU backward is
    the slow part there) and uses SDPA everywhere else; both kernels give the same features and gradients."""
    from lerobot_dinov3.policy.vision_encoders import make_camera_encoders

    sdpa_calls = []
    sdpa = torch.nn.functional.scaled_dot_product_attention
    monkeypatch.setattr(torch.nn.functional, "scaled_dot_product_attention",
                        lambda *a, **k: sdpa_calls.append(1) or sdpa(*a, **k))  # fmt: skip
    torch.manual_seed(0)
    x = torch.rand(2, 3, 76, 76)

    def kernel(features, bf16: bool, grad: bool) -> str:
        """The kernel the forward really ran: SDPA was called, or not at all."""
        sdpa_calls.clear()
        with torch.set_grad_enabled(grad), torch.autocast("cpu", dtype=torch.bfloat16, enabled=bf16):
            features.backbone_features(x)
        return "sdpa" if sdpa_calls else "eager"

    def encoder(regime: str):
        config = make_config(vision_encoder="dinov3_vits16", encoder_regime=regime,
                             pretrained_encoder=str(pretrained_dirs["dinov3_vits16"]))  # fmt: skip
        return make_camera_encoders(config, 1, True)[0]

    finetune = encoder("finetune")
    assert kernel(finetune.features, bf16=True, grad=True) == "eager"
    assert kernel(finetune.features, bf16=True, grad=False) == "sdpa"
    assert kernel(finetune.features, bf16=False, grad=True) == "sdpa"
    assert kernel(encoder("frozen").features, bf16=True, grad=True) == "sdpa"  # nothing to differentiate
    finetune.features.attention = "sdpa"
    assert kernel(finetune.features, bf16=True, grad=True) == "sdpa"

    outputs, grads = {}, {}
    for attention in ("sdpa", "eager"):
        finetune.zero_grad()
        finetune.features.attention = attention
        out = finetune.features.backbone_features(x)
        out.square().sum().backward()
        outputs[attention] = out.detach()
        grads[attention] = finetune.features.vit.model.layer[0].attention.q_proj.weight.grad.clone()
    torch.testing.assert_close(outputs["eager"], outputs["sdpa"], rtol=1e-4, atol=1e-5)
    torch.testing.assert_close(grads["eager"], grads["sdpa"], rtol=1e-3, atol=1e-5)
