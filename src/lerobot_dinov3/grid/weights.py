"""Can a cell's pretrained encoder weights be loaded here? Asked before a frozen/finetune cell trains.

The check loads the weights exactly the way the policy will (same functions, same environment), so a
gated DINOv3 repo without a token, an offline machine, or a missing torchvision cache file is found in
seconds, before any training starts, and the cell is recorded as `weights_unavailable` with the
policy's own actionable message instead of failing later or being skipped silently.
"""

from __future__ import annotations

from functools import cache


@cache
def pretrained_weights_problem(encoder: str, source: str) -> str | None:
    """None if `source` loads for `encoder`, otherwise the one-paragraph reason (no traceback)."""
    from lerobot_dinov3.policy.encoder_choices import RESNET_ENCODERS
    from lerobot_dinov3.policy.pretrained_encoders import PretrainedEncoderError, load_dinov3, read_resnet_state_dict

    try:
        if encoder in RESNET_ENCODERS:
            read_resnet_state_dict(source)
        else:
            load_dinov3(source)
    except PretrainedEncoderError as err:
        return str(err)
    except Exception as err:  # anything else the loaders did not anticipate is still "cannot load"
        return f"Could not load the pretrained {encoder} weights from {source!r} ({type(err).__name__}: {err})"
    return None


def weights_failure(log_lines: list[str]) -> str | None:
    """Why a lerobot-train run could not load its encoder after all (e.g. the check passed on a cached file
    that the training process cannot read), or None: found by the exception's type, which Python prints
    qualified at the end of the traceback, so the policy's wording can change freely."""
    from lerobot_dinov3.policy.pretrained_encoders import PretrainedEncoderError

    prefix = f"{PretrainedEncoderError.__module__}.{PretrainedEncoderError.__qualname__}: "
    for line in reversed(log_lines):
        if line.startswith(prefix):
            return line[len(prefix) :].strip()
    return None
