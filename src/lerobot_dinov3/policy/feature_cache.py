"""Frozen-encoder feature cache: a frozen backbone sees each dataset frame once, not once per step.

With `encoder_regime=frozen` the backbone is a fixed function, so its output for a given frame and crop
never changes; recomputing it every step is most of a frozen training step (benchmarks/train_step.py times the step
with and without the cache). The cache
stores, per camera and per dataset frame, the backbone output for `crops` crop positions: the centre crop
plus `crops - 1` random offsets drawn when the frame is first seen. A training sample then uses one of
the frame's cached crops at random. So the augmentation is a fixed bank of crops per frame instead of a
fresh offset every step (with `crops=1`, or `crop_is_random=false`, it is the centre crop only). The
trainable head (SpatialSoftmax + Linear for ResNet-18) still runs every step, on the cached backbone
output, and evaluation always runs the encoder live on the images.

Frames are identified by LeRobot's `index` batch key and the `observation.state_is_pad` flags: observation
step `d` (<= 0) of a sample is frame `index + d`, except that steps before the episode start are padded by
LeRobot with copies of the episode's first frame, so they map to that frame.
Entries are stored in 16 bits to halve memory: in bf16 when the backbone computed them under bf16 autocast
(which `precision=auto` only uses where bf16 is native), so they are kept exactly as computed, and in float16
otherwise (an fp32 backbone's features keep more mantissa bits in float16, and every x86-64 CPU with AVX2
converts float16 in hardware).
"""

from __future__ import annotations

import torch
from torch import Tensor


class FrozenFeatureCache:
    def __init__(self, crop_hw: tuple[int, int], crops: int, random_crops: bool):
        self.crop_hw = crop_hw
        self.crops = crops if random_crops else 1
        self.features: Tensor | None = None  # (frames, crops, *feature_shape), float16 or bfloat16
        self.filled = torch.zeros(0, dtype=torch.bool)

    @staticmethod
    def frame_keys(index: Tensor, is_pad: Tensor) -> Tensor:
        """(B,) current-frame indices and (B, S) padding flags -> (B, S) indices of the frames shown."""
        n_obs_steps = is_pad.shape[1]
        steps = torch.arange(n_obs_steps, device=index.device)[None, :]
        first_real = is_pad.sum(dim=1, keepdim=True)  # padding only ever precedes the episode's first frame
        return (index[:, None] + torch.maximum(steps, first_real) - (n_obs_steps - 1)).long()

    def _grow(self, size: int, feature_shape: tuple[int, ...], dtype: torch.dtype) -> None:
        old = 0 if self.features is None else self.features.shape[0]
        if size <= old:
            return
        size = max(size, 2 * old)
        grown = torch.zeros(size, self.crops, *feature_shape, dtype=dtype)
        filled = torch.zeros(size, dtype=torch.bool)
        if self.features is not None:
            grown[:old] = self.features
            filled[:old] = self.filled
        self.features, self.filled = grown, filled

    def _crop_offsets(self, n: int, height: int, width: int, device) -> Tensor:
        h, w = self.crop_hw
        centre = torch.tensor([(height - h) // 2, (width - w) // 2], device=device)
        offsets = centre.expand(n, self.crops, 2).clone()
        if self.crops > 1:
            offsets[:, 1:, 0] = torch.randint(0, height - h + 1, (n, self.crops - 1), device=device)
            offsets[:, 1:, 1] = torch.randint(0, width - w + 1, (n, self.crops - 1), device=device)
        return offsets

    @torch.no_grad()
    def _fill(self, keys: Tensor, images: Tensor, backbone) -> None:
        """Compute and store the crops of the frames in `keys` (unique), whose images are `images`."""
        (n, _, height, width), device = images.shape, images.device
        h, w = self.crop_hw
        offsets = self._crop_offsets(n, height, width, device)
        rows = offsets[..., 0, None] + torch.arange(h, device=device)  # (n, crops, h)
        cols = offsets[..., 1, None] + torch.arange(w, device=device)
        batch = torch.arange(n, device=device)[:, None, None, None, None]
        channels = torch.arange(images.shape[1], device=device)[None, None, :, None, None]
        crops = images[batch, channels, rows[:, :, None, :, None], cols[:, :, None, None, :]]  # (n, K, C, h, w)
        out = backbone(crops.flatten(0, 1))
        out = out.reshape(n, self.crops, *out.shape[1:])
        dtype = self.features.dtype if self.features is not None else _storage_dtype(out.dtype)
        self._grow(int(keys.max()) + 1, tuple(out.shape[2:]), dtype)
        self.features[keys] = out.to("cpu", dtype)
        self.filled[keys] = True

    def lookup(self, keys: Tensor, images: Tensor, backbone) -> Tensor:
        """Backbone outputs for (B, S) frame `keys` whose images are `images` (B, S, C, H, W), one random
        cached crop per entry, filling the cache for frames not seen before."""
        flat_keys = keys.flatten().cpu()
        flat_images = images.flatten(0, 1)
        known = torch.zeros_like(flat_keys, dtype=torch.bool)
        in_range = flat_keys < self.filled.shape[0]
        known[in_range] = self.filled[flat_keys[in_range]]
        missing = ~known
        if missing.any():
            unique, first = _first_occurrence(flat_keys[missing])
            positions = missing.nonzero().squeeze(1)[first].to(flat_images.device)
            self._fill(unique, flat_images[positions], backbone)
        choice = torch.randint(0, self.crops, (flat_keys.shape[0],))
        out = self.features[flat_keys, choice].to(device=images.device, dtype=torch.float32)
        return out.reshape(*keys.shape, *out.shape[1:])


def _storage_dtype(computed: torch.dtype) -> torch.dtype:
    return torch.bfloat16 if computed == torch.bfloat16 else torch.float16


def _first_occurrence(keys: Tensor) -> tuple[Tensor, Tensor]:
    """Unique values of `keys` and the position of each one's first occurrence."""
    unique, inverse = torch.unique(keys, return_inverse=True)
    positions = torch.arange(keys.shape[0])
    first = torch.full((unique.shape[0],), keys.shape[0], dtype=torch.long).scatter_reduce(
        0, inverse, positions, reduce="amin"
    )
    return unique, first
