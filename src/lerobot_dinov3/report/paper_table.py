"""Table I of the DINOv3-Diffusion-Policy paper (arXiv 2509.17684), transcribed from its LaTeX source.

Each value is the paper's success rate for (task, encoder, split, regime), from 10 test and 6 train
rollouts per cell after 100 epochs (appendix: n_test 10, n_train 6). For Push-T the paper reports
Diffusion Policy's `test/mean_score`, which for Push-T is the coverage score (max clip(coverage/0.95)),
not a success rate; the report therefore sets our coverage score beside the Push-T numbers.
"""

from __future__ import annotations

# encoder -> (Architecture, pretraining Dataset, Parameters) as printed in Table I
ARCHITECTURES = {
    "resnet18": ("ResNet18", "Imagenet-1k", "11.7M"),
    "dinov3_vits16": ("ViT-Small/16", "LVD-1689M", "21M"),
}
TASK_LABELS = {"pusht": "PushT", "lift": "Lift", "can": "Can", "square": "Square"}
SPLIT_LABELS = {"train": "Train", "test": "Test"}
REGIME_LABELS = {"scratch": "No Pretrained", "frozen": "Frozen", "finetune": "Finetuning"}

# (task, encoder, split) -> (No Pretrained, Frozen, Finetuning)
_ROWS = {
    ("pusht", "resnet18", "train"): (0.81, 0.65, 0.79),
    ("pusht", "resnet18", "test"): (0.78, 0.53, 0.89),
    ("pusht", "dinov3_vits16", "train"): (0.72, 0.53, 0.85),
    ("pusht", "dinov3_vits16", "test"): (0.67, 0.39, 0.84),
    ("lift", "resnet18", "train"): (1.00, 1.00, 1.00),
    ("lift", "resnet18", "test"): (1.00, 1.00, 1.00),
    ("lift", "dinov3_vits16", "train"): (1.00, 1.00, 1.00),
    ("lift", "dinov3_vits16", "test"): (1.00, 1.00, 1.00),
    ("can", "resnet18", "train"): (1.00, 0.66, 0.83),
    ("can", "resnet18", "test"): (0.90, 0.70, 0.80),
    ("can", "dinov3_vits16", "train"): (0.33, 0.50, 1.00),
    ("can", "dinov3_vits16", "test"): (0.50, 0.50, 0.90),
    ("square", "resnet18", "train"): (0.83, 0.33, 1.00),
    ("square", "resnet18", "test"): (1.00, 0.10, 1.00),
    ("square", "dinov3_vits16", "train"): (0.83, 0.33, 0.83),
    ("square", "dinov3_vits16", "test"): (0.50, 0.60, 0.90),
}
_REGIME_ORDER = ("scratch", "frozen", "finetune")

PAPER_TABLE_I: dict[tuple[str, str, str, str], float] = {
    (task, encoder, split, regime): value
    for (task, encoder, split), values in _ROWS.items()
    for regime, value in zip(_REGIME_ORDER, values, strict=True)
}

PAPER_ROLLOUTS = {"train": 6, "test": 10}


def paper_value(task: str, encoder: str, split: str, regime: str) -> float | None:
    return PAPER_TABLE_I.get((task, encoder, split, regime))
