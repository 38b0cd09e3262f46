"""The DINOv3 ViT architectures we ship, so `scratch` builds the exact pretrained geometry with no download.

Values follow Meta's LVD-1689M checkpoints as converted to transformers (patch 16, 4 register tokens,
layer scale 1.0, RoPE base 100, no key bias, SwiGLU for the "plus" sizes). Plain dicts of
`DINOv3ViTConfig` kwargs keep this module import-light.
"""

from __future__ import annotations

_COMMON = {
    "patch_size": 16,
    "num_register_tokens": 4,
    "layerscale_value": 1.0,
    "layer_norm_eps": 1e-5,
    "rope_theta": 100.0,
    "query_bias": True,
    "key_bias": False,
    "value_bias": True,
    "proj_bias": True,
    "mlp_bias": True,
    "pos_embed_rescale": 2.0,
    "image_size": 224,
}


def _arch(hub_id: str, hidden: int, layers: int, heads: int, mlp_ratio: int, gated: bool) -> dict:
    config = {
        **_COMMON,
        "hidden_size": hidden,
        "num_hidden_layers": layers,
        "num_attention_heads": heads,
        "intermediate_size": hidden * mlp_ratio,
        "use_gated_mlp": gated,
    }
    return {"hub_id": hub_id, "config": config}


DINOV3_ARCHITECTURES = {
    "dinov3_vits16": _arch("facebook/dinov3-vits16-pretrain-lvd1689m", 384, 12, 6, 4, False),
    "dinov3_vits16plus": _arch("facebook/dinov3-vits16plus-pretrain-lvd1689m", 384, 12, 6, 6, True),
    "dinov3_vitb16": _arch("facebook/dinov3-vitb16-pretrain-lvd1689m", 768, 12, 12, 4, False),
    "dinov3_vitl16": _arch("facebook/dinov3-vitl16-pretrain-lvd1689m", 1024, 24, 16, 4, False),
}
