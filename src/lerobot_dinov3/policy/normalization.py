"""Diffusion Policy's per-dimension normalization, around LeRobot's own normalizer.

LeRobot picks one normalization mode per feature, so on `observation.state` and `action` it min-max scales
every dimension. Diffusion Policy does that only for positions and the gripper qpos and leaves rotations
(the eef quaternion, the action's rotation_6d) and the gripper command as they are. Min-max on such a
near-constant dimension stretches it: a test-time pose slightly outside the demos' narrow range lands far
outside [-1, 1].

So the pipelines keep LeRobot's normalizer with the dataset's own stats and bracket it: `KeepUnscaledDims`
copies those dimensions aside before it, `RestoreUnscaledDims` writes them back after it (and likewise
around the unnormalizer for predicted actions). Leaving the stats untouched is what makes it hold on every
path LeRobot builds the normalizer: from the dataset (a fresh `lerobot-train`), from the saved processors
(`lerobot-eval`, `from_pretrained`), and from a saved pipeline with the new dataset's stats substituted
(`lerobot-train --policy.path=...` on a dataset, which replaces the normalizer's stats by the raw ones).
The steps are registered by name and saved with their dimensions, so a loaded pipeline needs nothing else.

Which dimensions: the dataset's feature names (written by our converters, see features.py), read when
LeRobot's `make_policy` hands the dataset's features to the config. Policies saved before the steps existed
carry the identity in their stats instead (min -1, max 1 on those dimensions) and load as they were.

Images: with `image_range=symmetric` (the appendix's pipeline) `SymmetricImageRange` maps the cameras' [0, 1]
pixels to [-1, 1] just before the normalizer, as Diffusion Policy's image datasets do (its range normalizer)
before its obs encoder's ImageNet normalization, so the encoders see (2x - 1 - mean) / std. It is saved with
the preprocessor like the steps above, so `lerobot-eval` applies it as training did.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field

import torch
from lerobot.processor import EnvTransition, ProcessorStep, ProcessorStepRegistry, TransitionKey

from lerobot_dinov3.features import ACTION_KEY, DP_IDENTITY_NORMALIZED_NAMES, STATE_KEY

logger = logging.getLogger("lerobot_dinov3")


def identity_dims_from_names(features: dict[str, dict]) -> dict[str, list[int]]:
    """Per feature (`observation.state`, `action`), the indices whose names Diffusion Policy leaves unscaled."""
    dims = {}
    for key in (STATE_KEY, ACTION_KEY):
        names = (features.get(key) or {}).get("names")
        if isinstance(names, dict):  # LeRobot also allows {"axes": [...]}
            names = next(iter(names.values()), None)
        if not names:
            logger.warning(
                "The dataset's %r has no per-dimension names, so Diffusion Policy's normalization cannot tell "
                "rotations from positions there and min-max scales all of it. Re-convert the dataset with "
                "`lerobot-dinov3 convert` to record the names.",
                key,
            )
            continue
        found = [i for i, name in enumerate(names) if name in DP_IDENTITY_NORMALIZED_NAMES]
        if found:
            dims[key] = found
    return dims


_KEPT = "diffusion_dinov3.unscaled_dims"  # where the kept values ride through the normalizer


def _value(transition: EnvTransition, key: str):
    if key == ACTION_KEY:
        return transition.get(TransitionKey.ACTION)
    return (transition.get(TransitionKey.OBSERVATION) or {}).get(key)


def _with_value(transition: EnvTransition, key: str, value: torch.Tensor) -> EnvTransition:
    transition = dict(transition)
    if key == ACTION_KEY:
        transition[TransitionKey.ACTION] = value
    else:
        transition[TransitionKey.OBSERVATION] = {**transition[TransitionKey.OBSERVATION], key: value}
    return transition


@ProcessorStepRegistry.register(name="diffusion_dinov3_keep_unscaled_dims")
@dataclass
class KeepUnscaledDims(ProcessorStep):
    """Before the (un)normalizer: copy `dims` of each feature aside, for `RestoreUnscaledDims` to put back."""

    dims: dict[str, list[int]] = field(default_factory=dict)

    def __call__(self, transition: EnvTransition) -> EnvTransition:
        kept = {}
        for key, dims in self.dims.items():
            value = _value(transition, key)
            if isinstance(value, torch.Tensor):
                kept[key] = (dims, value[..., dims].clone())
        transition = dict(transition)
        transition[TransitionKey.COMPLEMENTARY_DATA] = {
            **(transition.get(TransitionKey.COMPLEMENTARY_DATA) or {}),
            _KEPT: kept,
        }
        return transition

    def get_config(self) -> dict:
        return {"dims": self.dims}

    def transform_features(self, features):
        return features


@ProcessorStepRegistry.register(name="diffusion_dinov3_restore_unscaled_dims")
@dataclass
class RestoreUnscaledDims(ProcessorStep):
    """After the (un)normalizer: write back what `KeepUnscaledDims` kept, so those dims pass unchanged."""

    def __call__(self, transition: EnvTransition) -> EnvTransition:
        complementary = dict(transition.get(TransitionKey.COMPLEMENTARY_DATA) or {})
        if _KEPT not in complementary:
            raise RuntimeError(f"{type(self).__name__} runs after a KeepUnscaledDims step, and none ran before it")
        kept = complementary.pop(_KEPT)
        transition = dict(transition)
        transition[TransitionKey.COMPLEMENTARY_DATA] = complementary
        for key, (dims, original) in kept.items():
            value = _value(transition, key).clone()
            value[..., dims] = original.to(device=value.device, dtype=value.dtype)
            transition = _with_value(transition, key, value)
        return transition

    def transform_features(self, features):
        return features


@ProcessorStepRegistry.register(name="diffusion_dinov3_symmetric_image_range")
@dataclass
class SymmetricImageRange(ProcessorStep):
    """Before the normalizer: camera images `keys` from [0, 1] to [-1, 1] (2x - 1), Diffusion Policy's
    `get_image_range_normalizer`, which its ImageNet normalization (`imagenet_norm`) then follows."""

    keys: list[str] = field(default_factory=list)

    def __call__(self, transition: EnvTransition) -> EnvTransition:
        observation = transition.get(TransitionKey.OBSERVATION)
        if not observation:
            return transition
        scaled = {key: observation[key] * 2 - 1 for key in self.keys if isinstance(observation.get(key), torch.Tensor)}
        transition = dict(transition)
        transition[TransitionKey.OBSERVATION] = {**observation, **scaled}
        return transition

    def get_config(self) -> dict:
        return {"keys": self.keys}

    def transform_features(self, features):
        return features
