"""Diffusion Policy's EMA of the weights, kept as a second copy of the model that inference uses.

The averaging itself is diffusers' `EMAModel` (decay = 1 - (1 + step/inv_gamma)^-power, clamped to
[min, max], i.e. Diffusion Policy's schedule); its shadow tensors *are* the parameters of `model`, so the
average lives in the policy's state dict: checkpoints hold both copies and resume exactly, and
`from_pretrained` + eval() gives the EMA weights. Frozen parameters are shared, not copied.
"""

from __future__ import annotations

import copy

import torch
from torch import nn


class EmaCopy(nn.Module):
    def __init__(self, source: nn.Module, config):
        """`config`: the policy config, whose `ema_*` fields are diffusers' EMA warm-up settings."""
        super().__init__()
        from diffusers.training_utils import EMAModel

        self.model = copy.deepcopy(source)
        self.model.requires_grad_(False)
        self.model.eval()
        _share_frozen_parameters(self.model, source)
        self.register_buffer("step", torch.zeros((), dtype=torch.long))
        self._trainable = [name for name, p in source.named_parameters() if p.requires_grad]
        self._ema = EMAModel(
            [p for _, p in self._source_params(source)],
            decay=config.ema_max_decay,
            min_decay=config.ema_min_decay,
            update_after_step=config.ema_update_after_step,
            use_ema_warmup=True,
            inv_gamma=config.ema_inv_gamma,
            power=config.ema_power,
            foreach=True,
        )
        self._bind_shadow()  # drop EMAModel's own clones: the copy's parameters are the shadow

    def _bind_shadow(self) -> None:
        # Re-bound before every step as well: `load_state_dict` and `.to()` may replace the tensors.
        shadow = dict(self.model.named_parameters())
        self._ema.shadow_params = [shadow[name].data for name in self._trainable]

    def _source_params(self, source: nn.Module):
        params = dict(source.named_parameters())
        return [(name, params[name]) for name in self._trainable]

    def train(self, mode: bool = True) -> EmaCopy:
        # The average is never trained and never runs in train mode (no crop randomness, no augmentation).
        return super().train(False)

    @property
    def decay(self) -> float:
        return self._ema.get_decay(int(self.step))

    @torch.no_grad()
    def update(self, source: nn.Module) -> None:
        self._bind_shadow()
        self._ema.optimization_step = int(self.step)
        self._ema.step([p for _, p in self._source_params(source)])
        self.step.fill_(self._ema.optimization_step)
        for own, theirs in zip(self.model.buffers(), source.buffers(), strict=True):
            own.copy_(theirs)  # BatchNorm statistics, if any, are copied as Diffusion Policy does


def _share_frozen_parameters(copy_: nn.Module, source: nn.Module) -> None:
    """Point the copy's frozen parameters at the source's: they never change, so one tensor serves both."""
    source_params = dict(source.named_parameters())
    for name, _ in list(copy_.named_parameters()):
        original = source_params[name]
        if original.requires_grad:
            continue
        owner_name, _, attr = name.rpartition(".")
        owner = copy_.get_submodule(owner_name) if owner_name else copy_
        setattr(owner, attr, original)
