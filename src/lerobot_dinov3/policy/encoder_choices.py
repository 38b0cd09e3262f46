"""The vision encoders and regimes the policy accepts, and where each encoder's pretrained weights live.

Plain constants, so the light parts of the package (the grid's argument parser, `lerobot-dinov3 --help`)
read the same lists the policy config validates against.
"""

from __future__ import annotations

from lerobot_dinov3.policy.dinov3_architectures import DINOV3_ARCHITECTURES

RESNET_ENCODERS = ("resnet18",)
VISION_ENCODERS = (*DINOV3_ARCHITECTURES, *RESNET_ENCODERS)
ENCODER_REGIMES = ("scratch", "frozen", "finetune")

# torchvision's ImageNet-1k weights, fetched by torchvision itself (into $TORCH_HOME).
TORCHVISION_IMAGENET = "torchvision:IMAGENET1K_V1"


def default_pretrained_encoder(vision_encoder: str) -> str:
    if vision_encoder in DINOV3_ARCHITECTURES:
        return DINOV3_ARCHITECTURES[vision_encoder]["hub_id"]
    return TORCHVISION_IMAGENET
