"""Where encoder weights come from: the normal Hub / local-directory paths, with errors a user can act on.

A DINOv3 encoder goes through `DINOv3ViTModel.from_pretrained` (Hub id or local directory) or, for
`scratch`, through the architecture we ship or the one recorded in a saved policy's config. ResNet-18
weights come from torchvision's own ImageNet download, or from a `model.safetensors` in torchvision's key
layout found in a local directory or a Hub repo (e.g. a copy of torchvision's weights on the Hub).
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import torch

SAFETENSORS_FILE = "model.safetensors"


class PretrainedEncoderError(RuntimeError):
    """The pretrained encoder weights could not be loaded; the message says what to do."""


def _first_line(err: BaseException) -> str:
    text = str(err).strip().splitlines()
    return f"{type(err).__name__}: {text[0] if text else ''}"


def _unreachable(what: str, source: str, err: BaseException, hub: bool) -> PretrainedEncoderError:
    hints = []
    if hub:
        hints.append(
            f"If {source!r} is a gated Hub repo (all facebook/dinov3-* repos are), accept its licence on the "
            "Hub with your account and log in (`hf auth login`) or export HF_TOKEN; "
            "check that the Hub is reachable and HF_HUB_OFFLINE is not set."
        )
    hints.append("Or download the weights once and pass the local directory: --policy.pretrained_encoder=/path/to/dir.")
    hints.append("To train without pretrained weights use --policy.encoder_regime=scratch.")
    return PretrainedEncoderError(
        f"Could not load the pretrained {what} from {source!r} ({_first_line(err)}). " + " ".join(hints)
    )


# ---------------------------------------------------------------------------------------------- DINOv3


def dinov3_config(architecture: dict):
    from transformers import DINOv3ViTConfig

    config = DINOv3ViTConfig(**architecture)
    # SDPA to start with; Dinov3Features picks the kernel per forward (`dinov3_attention`).
    config._attn_implementation = "sdpa"
    return config


def load_dinov3(source: str):
    """`DINOv3ViTModel.from_pretrained(source)`, with hub failures turned into one actionable message."""
    from transformers import DINOv3ViTModel

    is_dir = os.path.isdir(source)
    if not is_dir and (source.startswith((".", "/", "~")) or source.count("/") > 1):
        raise PretrainedEncoderError(
            f"pretrained_encoder {source!r} is neither an existing directory nor a Hub repo id "
            "('owner/name'). Pass the directory that holds the DINOv3 config.json and model.safetensors."
        )
    try:
        return DINOv3ViTModel.from_pretrained(source, attn_implementation="sdpa")
    except (OSError, ValueError) as err:  # transformers wraps most hub failures in OSError
        raise _unreachable("DINOv3 encoder", source, err, hub=not is_dir) from None
    except Exception as err:  # huggingface_hub raises its own error tree (gated, offline, HTTP)
        if type(err).__module__.startswith(("huggingface_hub", "requests", "httpx", "urllib3")):
            raise _unreachable("DINOv3 encoder", source, err, hub=not is_dir) from None
        raise


def architecture_to_json(vit_config) -> str:
    """The checkpoint's geometry, stored in the policy config so reloading never needs the Hub."""
    keys = (
        "patch_size",
        "hidden_size",
        "intermediate_size",
        "num_hidden_layers",
        "num_attention_heads",
        "hidden_act",
        "layer_norm_eps",
        "rope_theta",
        "image_size",
        "num_channels",
        "query_bias",
        "key_bias",
        "value_bias",
        "proj_bias",
        "mlp_bias",
        "layerscale_value",
        "use_gated_mlp",
        "num_register_tokens",
        "pos_embed_shift",
        "pos_embed_jitter",
        "pos_embed_rescale",
    )
    return json.dumps({k: getattr(vit_config, k) for k in keys}, sort_keys=True)


# -------------------------------------------------------------------------------------------- ResNet-18

# torchvision resnet18 child name -> index in the `nn.Sequential(children[:-2])` trunk LeRobot builds.
_TRUNK_INDEX = {"conv1": 0, "bn1": 1, "layer1": 4, "layer2": 5, "layer3": 6, "layer4": 7}


def read_resnet_state_dict(source: str) -> dict[str, torch.Tensor]:
    if source.startswith("torchvision:"):
        import torchvision

        name = source.split(":", 1)[1]
        try:
            weights = torchvision.models.ResNet18_Weights[name]
        except KeyError:
            valid = ", ".join(f"torchvision:{w.name}" for w in torchvision.models.ResNet18_Weights)
            raise PretrainedEncoderError(f"Unknown torchvision weights {source!r}; valid: {valid}.") from None
        try:
            return weights.get_state_dict(progress=False)
        except Exception as err:  # URLError / OSError when offline
            cache = Path(torch.hub.get_dir()) / "checkpoints" / Path(weights.url).name
            raise PretrainedEncoderError(
                f"Could not download torchvision's ResNet-18 weights {source!r} ({_first_line(err)}). "
                f"Place the file at {cache} (torchvision's cache, $TORCH_HOME), or pass a directory holding a "
                "torchvision-layout model.safetensors: --policy.pretrained_encoder=/path/to/dir. "
                "To train without pretrained weights use --policy.encoder_regime=scratch."
            ) from None

    from safetensors.torch import load_file

    if os.path.isdir(source):
        path = Path(source) / SAFETENSORS_FILE
        if not path.is_file():
            raise PretrainedEncoderError(
                f"pretrained_encoder directory {source!r} has no {SAFETENSORS_FILE}; expected a ResNet-18 "
                "state dict in torchvision's key layout (conv1.weight, layer1.0.conv1.weight, ...)."
            )
        return load_file(path)
    try:
        from huggingface_hub import hf_hub_download

        return load_file(hf_hub_download(source, SAFETENSORS_FILE))
    except Exception as err:
        raise _unreachable("ResNet-18 encoder", source, err, hub=True) from None


def load_resnet18_trunk(trunk: torch.nn.Module, source: str, keep_batchnorm: bool) -> None:
    """Copy pretrained ResNet-18 weights into LeRobot's `backbone` trunk (conv1 ... layer4).

    With GroupNorm (robomimic / Diffusion Policy), only the convolutions are pretrained: the BatchNorm
    statistics and affines have no GroupNorm counterpart, so the new GroupNorms start at identity.
    """
    state = read_resnet_state_dict(source)
    mapped = {}
    for key, value in state.items():
        head, _, rest = key.partition(".")
        if head not in _TRUNK_INDEX:
            continue  # fc.* (the classifier) is not part of the trunk
        is_norm = head == "bn1" or ".bn" in f".{rest}" or ".downsample.1." in f".{rest}"
        if is_norm and not keep_batchnorm:
            continue
        mapped[f"{_TRUNK_INDEX[head]}.{rest}"] = value
    conv_keys = {k for k, v in trunk.state_dict().items() if v.ndim == 4}
    missing_convs = sorted(conv_keys - mapped.keys())
    if missing_convs:
        raise PretrainedEncoderError(
            f"{source!r} is not a ResNet-18 state dict in torchvision's layout: "
            f"{len(missing_convs)} convolution weights are missing (e.g. {missing_convs[0]!r})."
        )
    try:
        trunk.load_state_dict(mapped, strict=keep_batchnorm)
    except RuntimeError as err:
        raise PretrainedEncoderError(f"{source!r} does not fit ResNet-18: {_first_line(err)}") from None
