"""`--policy.pipeline=paper|package`: the appendix's pipeline (Diffusion Policy's DiffusionUnetImagePolicy +
MultiImageObsEncoder) as a whole, against torchvision and Diffusion Policy's own formulas, and the package's,
which the defaults and every policy saved before the option keep."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import torch
from torch import nn

from policy_helpers import CAMERAS, make_config, pretrained_policy

MEAN = torch.tensor([0.485, 0.456, 0.406]).view(3, 1, 1)  # lerobot's IMAGENET_STATS, DP's imagenet_norm
STD = torch.tensor([0.229, 0.224, 0.225]).view(3, 1, 1)
EARLIER_MAIN_POLICY = Path(__file__).parent / "data" / "written_by_c89249e" / "policy"


def _policy(**overrides):
    from lerobot_dinov3.policy.modeling_diffusion_dinov3 import DiffusionDinov3Policy

    torch.manual_seed(0)
    return DiffusionDinov3Policy(make_config(**overrides))


# ---- what `pipeline` resolves ------------------------------------------------------------------------------


def test_the_defaults_are_the_package_pipeline():
    vit, resnet = make_config(), make_config(vision_encoder="resnet18")
    assert vit.pipeline == resnet.pipeline == "package"
    assert (vit.dinov3_crop_fit, vit.dinov3_rope_rescale, vit.resnet_pooling) == ("resize", None, None)
    assert resnet.resnet_pooling == "spatial_softmax" and resnet.dinov3_crop_fit is resnet.dinov3_rope_rescale is None
    for config in (vit, resnet):
        assert (config.image_range, config.precision) == ("unit", "auto")


def test_the_paper_pipeline_resolves_each_field_and_an_explicit_one_wins():
    vit, resnet = make_config(pipeline="paper"), make_config(pipeline="paper", vision_encoder="resnet18")
    assert (vit.dinov3_crop_fit, vit.dinov3_rope_rescale, vit.resnet_pooling) == ("truncate", 2.0, None)
    assert (resnet.resnet_pooling, resnet.dinov3_crop_fit, resnet.dinov3_rope_rescale) == ("avg", None, None)
    for config in (vit, resnet):
        assert (config.image_range, config.precision, config.use_amp) == ("symmetric", "fp32", False)
    assert make_config(pipeline="paper", image_range="unit").image_range == "unit"
    assert make_config(
        pipeline="paper", vision_encoder="resnet18", resnet_pooling="spatial_softmax"
    ).resnet_pooling == ("spatial_softmax")
    assert make_config(pipeline="paper", precision="bf16").precision == "bf16"
    assert make_config(pipeline="package", dinov3_crop_fit="truncate").dinov3_crop_fit == "truncate"
    # an explicit input size is the ViT's input: the preset's truncation gives way to resizing
    assert make_config(pipeline="paper", encoder_input_size=64).dinov3_crop_fit == "resize"


@pytest.mark.parametrize(
    ("overrides", "expected"),
    [
        ({"pipeline": "robomimic"}, "Choose one of: package, paper (e.g. --policy.pipeline=paper)"),
        ({"resnet_pooling": "avg"}, "resnet_pooling applies to the ResNet-18 encoder only, but vision_encoder="),
        ({"vision_encoder": "resnet18", "dinov3_rope_rescale": 2.0}, "dinov3_rope_rescale applies to the DINOv3 ViT"),
        ({"vision_encoder": "resnet18", "resnet_pooling": "max"}, "Unknown resnet_pooling 'max'"),
        ({"image_range": "imagenet"}, "Unknown image_range 'imagenet'. Choose one of: unit, symmetric"),
        ({"dinov3_rope_rescale": 0.5}, "dinov3_rope_rescale must be >= 1"),
        ({"pipeline": "paper", "encoder_input_size": 64, "dinov3_crop_fit": "truncate"},
         "set --policy.encoder_input_size=null"),
    ],
)  # fmt: skip
def test_conflicting_settings_name_the_fix(overrides, expected):
    import re

    with pytest.raises(ValueError, match=re.escape(expected)):
        make_config(**overrides)


def test_paper_precision_is_fp32_where_auto_would_pick_bf16(monkeypatch):
    from lerobot_dinov3.policy import precision

    amx = precision.CpuBf16(capability="AVX512", amx=True, avx512_bf16=True, onednn_cap=None)
    monkeypatch.setattr(precision, "cpu_bf16", lambda: amx)
    assert make_config().use_amp  # the package's `auto`: bf16 here
    paper = make_config(pipeline="paper")
    assert paper.precision == "fp32" and not paper.use_amp


# ---- ResNet-18: Diffusion Policy's get_resnet head ---------------------------------------------------------


def _dp_resnet18(trunk: nn.Module, group_norm: bool) -> nn.Module:
    """Diffusion Policy's rgb model, `get_resnet("resnet18")` (torchvision's, fc = Identity), with
    MultiImageObsEncoder's `use_group_norm` replacement, holding `trunk`'s weights."""
    import torchvision

    resnet = torchvision.models.resnet18()
    resnet.fc = nn.Identity()
    if group_norm:
        for parent in list(resnet.modules()):
            for name, child in list(parent.named_children()):
                if isinstance(child, nn.BatchNorm2d):
                    setattr(parent, name, nn.GroupNorm(child.num_features // 16, child.num_features))
    names = {0: "conv1", 1: "bn1", 4: "layer1", 5: "layer2", 6: "layer3", 7: "layer4"}
    state = {}
    for key, value in trunk.state_dict().items():
        index, _, rest = key.partition(".")
        state[f"{names[int(index)]}.{rest}"] = value
    resnet.load_state_dict(state, strict=True)
    return resnet.eval()


@pytest.mark.parametrize("regime", ["scratch", "frozen"])
def test_paper_resnet_feature_reaching_the_unet_is_torchvisions_512d_average_pool(regime, pretrained_dirs):
    """The U-Net's global conditioning holds, per observation step and camera, what torchvision's ResNet-18
    with `fc = Identity` gives for the same weights and the same (centre-cropped) pixels."""
    overrides = {"pipeline": "paper", "use_ema": False, "noise_scheduler_type": "DDIM", "num_inference_steps": 1}
    if regime == "frozen":
        policy = pretrained_policy("resnet18", "frozen", pretrained_dirs, **overrides)
    else:
        policy = _policy(vision_encoder="resnet18", encoder_regime="scratch", **overrides)
    policy.eval()
    conditioning = []
    policy.diffusion.unet.register_forward_pre_hook(
        lambda module, args, kwargs: conditioning.append(kwargs["global_cond"]), with_kwargs=True
    )
    g = torch.Generator().manual_seed(3)
    images = torch.randn(2, 2, len(CAMERAS), 3, 84, 84, generator=g)  # (B, steps, cameras, C, H, W)
    state = torch.randn(2, 2, 9, generator=g)
    policy.diffusion.generate_actions({"observation.state": state, "observation.images": images})
    cond = conditioning[0].view(2, 2, 9 + 512 * len(CAMERAS))  # LeRobot's layout: per step, state then cameras
    torch.testing.assert_close(cond[..., :9], state)
    for n, encoder in enumerate(policy.diffusion.camera_encoders()):
        reference = _dp_resnet18(encoder.features.pretrained_module, group_norm=regime != "frozen")
        with torch.no_grad():
            expected = reference(images[:, :, n, :, 4:80, 4:80].flatten(0, 1)).view(2, 2, 512)
        torch.testing.assert_close(cond[..., 9 + 512 * n : 9 + 512 * (n + 1)], expected, rtol=1e-5, atol=1e-5)
    # no SpatialSoftmax or Linear left over: nothing in the encoder that would never train
    assert not any(".pool." in k or ".out." in k for k in policy.diffusion.state_dict())


def test_the_package_resnet_head_stays_spatial_softmax():
    encoder = _policy(vision_encoder="resnet18", encoder_regime="scratch").diffusion.camera_encoders()[0]
    assert encoder.feature_dim == 64 and isinstance(encoder.features.encoder.out, nn.Linear)


def test_frozen_cache_with_the_average_pool_matches_the_live_encoder(pretrained_dirs):
    from policy_helpers import training_batch

    policy = pretrained_policy("resnet18", "frozen", pretrained_dirs, pipeline="paper", crop_is_random=False,
                               frozen_cache_crops=1)  # fmt: skip
    model = policy.diffusion
    batch = training_batch(batch_size=3)
    batch["index"] = torch.tensor([5, 9, 30])
    batch["observation.state_is_pad"] = torch.tensor([[False, False], [False, False], [True, False]])
    for key in CAMERAS:
        batch[key][2, 0] = batch[key][2, 1]  # padded: a copy of the episode's first frame, as LeRobot pads
    batch["observation.images"] = torch.stack([batch[k] for k in CAMERAS], dim=-4)
    model.train()
    cached = model._prepare_global_conditioning(batch)
    cache = model.camera_encoders()[0].feature_cache
    assert tuple(cache.features.shape[1:]) == (1, 512)  # the pooled vector is what is stored
    model.eval()
    live = model._prepare_global_conditioning(batch)
    assert cached.shape == live.shape == (3, 2 * (9 + 2 * 512))
    assert torch.allclose(cached, live, atol=2e-3, rtol=2e-3)


# ---- the image range, in training and in lerobot-eval ------------------------------------------------------


def _with_imagenet_stats(dataset) -> dict:
    """The dataset's stats as lerobot-train hands them to the processors (`dataset.use_imagenet_stats=true`)."""
    import copy

    from lerobot.utils.constants import IMAGENET_STATS

    stats = copy.deepcopy(dataset.meta.stats)
    for key in dataset.meta.camera_keys:
        for name, value in IMAGENET_STATS.items():
            stats[key][name] = torch.tensor(value, dtype=torch.float32)
    return stats


def _backbone_inputs(policy) -> list[torch.Tensor]:
    """What the camera backbones are handed at inference, where the EMA copy stands in for the model."""
    seen = []
    for encoder in policy.ema.model.camera_encoders():
        encoder.features.pretrained_module.register_forward_pre_hook(lambda m, args: seen.append(args[0].detach()))
    return seen


@pytest.mark.parametrize("pipeline", ["paper", "package"])
def test_the_encoder_receives_the_pipelines_image_range(pipeline, tiny_dataset, tmp_path):
    """paper: (2x - 1 - mean) / std for a pixel x in [0, 1], Diffusion Policy's range normalizer then its
    imagenet_norm; package: (x - mean) / std. Through lerobot-train's processors, and through the saved ones
    with the saved policy, as lerobot-eval loads them."""
    from lerobot.datasets.lerobot_dataset import LeRobotDataset
    from lerobot.policies.factory import make_policy, make_pre_post_processors

    from lerobot_dinov3.policy.configuration_diffusion_dinov3 import DiffusionDinov3Config
    from lerobot_dinov3.policy.modeling_diffusion_dinov3 import DiffusionDinov3Policy
    from lerobot_dinov3.policy.normalization import SymmetricImageRange

    dataset = LeRobotDataset("test/tiny_robomimic", root=tiny_dataset)
    config = DiffusionDinov3Config(vision_encoder="resnet18", encoder_regime="scratch", device="cpu",
                                   down_dims=(32, 64, 128), pipeline=pipeline, noise_scheduler_type="DDIM",
                                   num_inference_steps=1)  # fmt: skip
    policy = make_policy(config, ds_meta=dataset.meta)
    preprocessor, postprocessor = make_pre_post_processors(config, dataset_stats=_with_imagenet_stats(dataset))
    raw = {k: v.unsqueeze(0) for k, v in dataset[5].items() if isinstance(v, torch.Tensor)}
    x = {key: raw[key][0] for key in CAMERAS}
    assert all(0 <= v.min() and v.max() <= 1 and v.max() > 0.9 for v in x.values())  # LeRobot's [0, 1] pixels
    expected = [((2 * x[k] - 1 if pipeline == "paper" else x[k]) - MEAN) / STD for k in CAMERAS]

    for saved, processors in ((None, (preprocessor, postprocessor)), (tmp_path / "policy", None)):
        if saved is not None:  # lerobot-eval's path: the saved policy and its saved processors
            for item in (preprocessor, postprocessor, policy):
                item.save_pretrained(saved)
            policy = DiffusionDinov3Policy.from_pretrained(saved)
            processors = make_pre_post_processors(policy.config, pretrained_path=str(saved))
        pre, post = processors
        assert any(isinstance(step, SymmetricImageRange) for step in pre.steps) == (pipeline == "paper")
        seen = _backbone_inputs(policy)
        policy.eval()
        policy.reset()
        with torch.no_grad():
            post(policy.select_action(pre(dict(raw))))
        assert len(seen) == len(CAMERAS)
        for inputs, want in zip(seen, expected, strict=True):
            assert inputs.shape[-2:] == (76, 76)  # the centre crop of the 84 px image
            for step in inputs:  # the two observation steps: the same first frame
                torch.testing.assert_close(step, want[:, 4:80, 4:80], rtol=1e-5, atol=1e-5)


# ---- DINOv3: the truncated 64 px input and the RoPE rescale ------------------------------------------------


def test_the_paper_dinov3_input_is_the_crop_truncated_to_64_px():
    """The ViT is handed the 76 px crop as it is, its patch convolution sees a 4 x 4 grid (64 px), and the
    crop's last 12 rows and columns reach no feature."""
    policy = _policy(pipeline="paper", encoder_regime="scratch", dinov3_pooling="spatial_softmax")
    encoder = policy.diffusion.camera_encoders()[0].eval()
    vit = encoder.features.vit
    shapes = {}
    vit.register_forward_pre_hook(lambda m, a, kw: shapes.update(input=kw["pixel_values"].shape), with_kwargs=True)
    vit.embeddings.patch_embeddings.register_forward_hook(lambda m, a, out: shapes.update(patches=out.shape))
    image = torch.rand(1, 3, 84, 84, requires_grad=True)
    encoder(image).square().sum().backward()
    assert shapes["input"][-2:] == (76, 76) and shapes["patches"][-2:] == (4, 4)
    influence = image.grad.abs().sum(dim=(0, 1))
    assert (influence[4:68, 4:68] > 0).all()
    assert (influence[68:80] == 0).all() and (influence[:, 68:80] == 0).all()


def _rope_draws_differ(vit, training: bool) -> bool:
    vit.train(training)
    pixels = torch.zeros(1, 3, 64, 64)
    (cos_a, _), (cos_b, _) = vit.rope_embeddings(pixels), vit.rope_embeddings(pixels)
    return not torch.equal(cos_a, cos_b)


def test_the_rope_rescale_is_the_paper_pipelines_in_training_only():
    paper = _policy(pipeline="paper", encoder_regime="scratch")
    assert paper.config.dinov3_rope_rescale == 2.0
    for encoder in paper.diffusion.camera_encoders():
        vit = encoder.features.vit
        assert vit.config.pos_embed_rescale == 2.0 and vit.rope_embeddings.config is vit.config
        assert _rope_draws_differ(vit, training=True) and not _rope_draws_differ(vit, training=False)
    off = _policy(encoder_regime="scratch", dinov3_rope_rescale=1.0).diffusion.camera_encoders()[0].features.vit
    assert off.config.pos_embed_rescale is None and not _rope_draws_differ(off, training=True)


def test_the_paper_pipeline_states_the_rope_rescale_the_package_inherits(tmp_path):
    """With a checkpoint that has no rescale, `paper` still trains with the appendix's 2.0, the package keeps
    the checkpoint's none, and the recorded architecture stays the checkpoint's either way."""
    from transformers import DINOv3ViTConfig, DINOv3ViTModel

    torch.manual_seed(0)
    config = DINOv3ViTConfig(hidden_size=32, intermediate_size=64, num_hidden_layers=1, num_attention_heads=2,
                             num_register_tokens=4, pos_embed_rescale=None)  # fmt: skip
    DINOv3ViTModel(config).save_pretrained(tmp_path / "no-rescale")
    dirs = {"dinov3_vits16": tmp_path / "no-rescale"}
    for pipeline, rescale in (("paper", 2.0), ("package", None)):
        policy = pretrained_policy("dinov3_vits16", "finetune", dirs, pipeline=pipeline, use_ema=False)
        vit = policy.diffusion.camera_encoders()[0].features.vit
        assert vit.config.pos_embed_rescale == rescale
        assert _rope_draws_differ(vit, training=True) == (rescale is not None)
        assert json.loads(policy.config.encoder_architecture)["pos_embed_rescale"] is None
    explicit = pretrained_policy("dinov3_vits16", "finetune", dirs, pipeline="paper", dinov3_rope_rescale=3.0)
    assert explicit.diffusion.camera_encoders()[0].features.vit.config.pos_embed_rescale == 3.0


# ---- saved and loaded ----------------------------------------------------------------------------------------


@pytest.mark.parametrize("encoder", ["resnet18", "dinov3_vits16"])
def test_a_policy_saved_with_the_paper_pipeline_reloads_with_it(encoder, tmp_path):
    from lerobot_dinov3.policy.modeling_diffusion_dinov3 import DiffusionDinov3Policy

    policy = _policy(pipeline="paper", vision_encoder=encoder, encoder_regime="scratch")
    policy.save_pretrained(tmp_path)
    saved = json.loads((tmp_path / "config.json").read_text())
    fields = ("pipeline", "image_range", "precision", "resnet_pooling", "dinov3_crop_fit", "dinov3_rope_rescale")
    paper = {"pipeline": "paper", "image_range": "symmetric", "precision": "fp32"}
    paper.update({"resnet_pooling": "avg"} if encoder == "resnet18" else {"dinov3_crop_fit": "truncate",
                                                                          "dinov3_rope_rescale": 2.0})  # fmt: skip
    assert {k: saved[k] for k in fields if saved[k] is not None} == paper
    loaded = DiffusionDinov3Policy.from_pretrained(tmp_path)
    assert {k: getattr(loaded.config, k) for k in fields if getattr(loaded.config, k) is not None} == paper
    image = torch.randn(2, 3, 84, 84)
    for before, after in zip(policy.diffusion.camera_encoders(), loaded.diffusion.camera_encoders(), strict=True):
        with torch.no_grad():
            torch.testing.assert_close(after.eval()(image), before.eval()(image))
    features = loaded.diffusion.camera_encoders()[0].features
    if encoder == "resnet18":
        assert features.feature_dim == 512
    else:
        assert features.grid == (4, 4) and features.vit.config.pos_embed_rescale == 2.0


def test_a_policy_written_by_earlier_main_loads_with_the_package_pipeline():
    from lerobot.policies.factory import make_pre_post_processors

    from lerobot_dinov3.policy.modeling_diffusion_dinov3 import DiffusionDinov3Policy
    from lerobot_dinov3.policy.normalization import SymmetricImageRange

    saved = json.loads((EARLIER_MAIN_POLICY / "config.json").read_text())
    assert not {"pipeline", "image_range", "resnet_pooling", "dinov3_rope_rescale"} & saved.keys()
    policy = DiffusionDinov3Policy.from_pretrained(EARLIER_MAIN_POLICY)
    config = policy.config
    assert (config.pipeline, config.image_range, config.precision, config.dinov3_crop_fit) == (
        "package", "unit", "auto", "resize"
    )  # fmt: skip
    assert config.dinov3_rope_rescale is None and config.resnet_pooling is None
    assert policy.diffusion.camera_encoders()[0].features.vit.config.pos_embed_rescale == 2.0  # its architecture's
    pre, _ = make_pre_post_processors(config, pretrained_path=str(EARLIER_MAIN_POLICY))
    assert not any(isinstance(step, SymmetricImageRange) for step in pre.steps)


def test_a_resnet_policy_saved_before_the_pipeline_loads_with_its_spatial_softmax_head(tmp_path):
    from lerobot_dinov3.policy.modeling_diffusion_dinov3 import DiffusionDinov3Policy

    policy = _policy(vision_encoder="resnet18", encoder_regime="scratch")
    policy.save_pretrained(tmp_path)
    saved = json.loads((tmp_path / "config.json").read_text())
    for key in ("pipeline", "image_range", "resnet_pooling", "dinov3_rope_rescale"):
        del saved[key]  # what a policy written before the option looks like
    saved.update(precision="auto", dinov3_crop_fit="resize")  # as such configs carry them
    (tmp_path / "config.json").write_text(json.dumps(saved))
    loaded = DiffusionDinov3Policy.from_pretrained(tmp_path)
    assert (loaded.config.pipeline, loaded.config.resnet_pooling, loaded.config.image_range) == (
        "package", "spatial_softmax", "unit"
    )  # fmt: skip
    image = torch.randn(2, 3, 84, 84)
    before, after = policy.diffusion.camera_encoders()[0].eval(), loaded.diffusion.camera_encoders()[0].eval()
    with torch.no_grad():
        torch.testing.assert_close(after(image), before(image))
    assert after.feature_dim == 64
