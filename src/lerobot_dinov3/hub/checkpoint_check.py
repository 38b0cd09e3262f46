"""Is a saved policy whole? Checked before anything is uploaded, so a torn or corrupt checkpoint (a run
killed mid-save, a truncated copy) is refused with one message naming the file, instead of being published.

A `pretrained_model` directory is whole when: `config.json` parses as a policy config; `model.safetensors`
has a readable header and every tensor in it loads, finite, and they are exactly the tensors the config's
policy expects, with the expected shapes (a tensor shared under several names counts once); and both processor pipelines (`policy_preprocessor.json`,
`policy_postprocessor.json`) parse, with every state file they name present and loadable.
"""

from __future__ import annotations

import json
from pathlib import Path

from lerobot_dinov3.errors import UserError

PROCESSOR_FILES = ("policy_preprocessor.json", "policy_postprocessor.json")


def verify_pretrained_model(model_dir: Path) -> None:
    """Raise UserError naming the first problem found in `model_dir`."""
    from safetensors import SafetensorError, safe_open

    model_dir = Path(model_dir)
    config = _load_config(model_dir)
    weights = model_dir / "model.safetensors"
    tensors = {}
    try:
        with safe_open(str(weights), framework="pt") as f:
            for key in f.keys():
                tensor = f.get_tensor(key)
                if tensor.is_floating_point() and not tensor.isfinite().all():
                    raise UserError(f"{weights}: tensor {key!r} holds NaN or inf values; expected finite weights")
                tensors[key] = tuple(tensor.shape)
    except (SafetensorError, OSError) as err:
        raise UserError(
            f"{weights}: not a readable safetensors file ({err}); the checkpoint is torn or corrupt"
        ) from None
    _check_against_policy(config, tensors, weights)
    for name in PROCESSOR_FILES:
        _check_processor(model_dir / name)


def _load_config(model_dir: Path):
    from lerobot.configs import PreTrainedConfig

    import lerobot_policy_dinov3  # noqa: F401  (registers the policy type)

    path = model_dir / "config.json"
    try:
        json.loads(path.read_text())
        return PreTrainedConfig.from_pretrained(model_dir)
    except (OSError, ValueError, TypeError, KeyError) as err:
        raise UserError(f"{path}: not a valid policy config ({type(err).__name__}: {err})") from None


def _check_against_policy(config, tensors: dict[str, tuple], weights: Path) -> None:
    """The policy the config describes must expect exactly these tensors (names and shapes)."""
    from lerobot.policies.factory import get_policy_class

    # A freshly built policy of the same config: the encoder weights come from the checkpoint, never the Hub.
    kwargs = {"load_encoder_weights": False} if config.type == "diffusion_dinov3" else {}
    policy = get_policy_class(config.type)(config, **kwargs)
    state = policy.state_dict(keep_vars=True)
    expected = {k: tuple(v.shape) for k, v in state.items()}
    # A tensor the model holds under several names (the EMA copy shares its frozen parameters with the
    # model) is saved once, under one of them (safetensors' save_model drops the aliases) and restored to
    # all of them on load: a name is only missing when none of its aliases is in the file.
    aliases: dict[object, set[str]] = {}
    for name, tensor in state.items():
        aliases.setdefault(_storage(tensor, name), set()).add(name)
    missing = sorted(k for k in expected.keys() - tensors.keys() if not aliases[_storage(state[k], k)] & tensors.keys())
    if missing:
        raise UserError(
            f"{weights}: missing tensor {missing[0]!r} ({len(missing)} missing) that config.json's policy expects"
        )
    unexpected = sorted(tensors.keys() - expected.keys())
    if unexpected:
        raise UserError(f"{weights}: unexpected tensor {unexpected[0]!r}, not part of config.json's policy")
    for key, shape in tensors.items():
        if shape != expected[key]:
            raise UserError(
                f"{weights}: tensor {key!r} has shape {list(shape)}; config.json's policy expects {list(expected[key])}"
            )


def _storage(tensor, name: str) -> object:
    """What safetensors deduplicates by: the memory a tensor lives in (an empty tensor shares nothing)."""
    storage = tensor.untyped_storage()
    return (storage.data_ptr(), storage.nbytes()) if storage.nbytes() else name


def _check_processor(path: Path) -> None:
    from safetensors import SafetensorError
    from safetensors.torch import load_file

    try:
        pipeline = json.loads(path.read_text())
    except (OSError, ValueError) as err:
        raise UserError(f"{path}: missing or not valid JSON ({type(err).__name__}); lerobot-eval needs it") from None
    for step in pipeline.get("steps", []):
        state_file = step.get("state_file")
        if state_file:
            try:
                load_file(str(path.parent / state_file))
            except (SafetensorError, OSError) as err:
                raise UserError(
                    f"{path.parent / state_file}: processor state named by {path.name} does not load ({err})"
                ) from None


def checkpoint_problem(checkpoint: Path) -> str | None:
    """Why a lerobot-train checkpoint directory (`checkpoints/<step>/`) cannot be resumed from or
    published, or None when it is whole: its policy as in `verify_pretrained_model`, and every file of its
    `training_state/` (optimizer, scheduler, RNG state, step) loads."""
    from safetensors import SafetensorError
    from safetensors.torch import load_file

    try:
        verify_pretrained_model(checkpoint / "pretrained_model")
    except UserError as err:
        return str(err)
    for path in sorted((checkpoint / "training_state").iterdir()):
        try:
            if path.suffix == ".safetensors":
                load_file(str(path))
            elif path.suffix == ".json":
                json.loads(path.read_text())
        except (SafetensorError, OSError, ValueError) as err:
            return f"{path}: does not load ({type(err).__name__}: {err})"
    return None
