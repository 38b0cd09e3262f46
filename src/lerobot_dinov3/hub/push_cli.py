"""`lerobot-dinov3 push RUN_DIR --repo-id ID`: publish a trained policy with its model card and results.

Works against the Hub or any Hub-compatible endpoint (`HF_ENDPOINT`, e.g. our local registry). The token
comes from HF_TOKEN or `hf auth login` as usual and is never printed. The checkpoint is verified first
(hub/checkpoint_check.py): a torn or corrupt one is refused before anything is uploaded.
"""

from __future__ import annotations

import json
import shutil
import tempfile
from pathlib import Path

from lerobot_dinov3.errors import UserError


def add_arguments(parser) -> None:
    parser.add_argument("run_dir", type=Path, help="a lerobot-train output dir, a grid cell, or a pretrained_model dir")
    parser.add_argument("--repo-id", required=True, help="target repo, e.g. my-lab/diffusion_dinov3_lift")
    parser.add_argument("--checkpoint", default="last", help="checkpoint step or 'last' (default)")
    parser.add_argument("--private", action="store_true")


def find_pretrained_model(run_dir: Path, checkpoint: str = "last") -> Path:
    """The `pretrained_model` directory of a run (lerobot-train layout), a grid cell (`train/`), or itself."""
    step = checkpoint if checkpoint == "last" else f"{int(checkpoint):06d}"
    for candidate in (
        run_dir,
        run_dir / "checkpoints" / step / "pretrained_model",
        run_dir / "train" / "checkpoints" / step / "pretrained_model",
    ):
        if (candidate / "config.json").is_file() and (candidate / "model.safetensors").is_file():
            return candidate
    raise UserError(
        f"{run_dir}: no saved policy found (looked for config.json + model.safetensors in the directory itself, "
        f"in checkpoints/{step}/pretrained_model and in train/checkpoints/{step}/pretrained_model)."
    )


def _training_facts(model_dir: Path) -> tuple[int | None, str | None]:
    step_file = model_dir.parent / "training_state" / "training_step.json"
    steps = json.loads(step_file.read_text())["step"] if step_file.is_file() else None
    train_config = model_dir / "train_config.json"
    dataset = json.loads(train_config.read_text()).get("dataset", {}).get("repo_id") if train_config.is_file() else None
    return steps, dataset


def push(run_dir: Path, repo_id: str, checkpoint: str = "last", private: bool = False) -> str:
    run_dir = Path(run_dir)
    model_dir = find_pretrained_model(run_dir, checkpoint)  # a wrong path is told before LeRobot is imported

    import httpx
    from huggingface_hub import HfApi
    from huggingface_hub.errors import HfHubHTTPError
    from lerobot.configs import PreTrainedConfig

    import lerobot_policy_dinov3  # noqa: F401  (registers the config type)
    from lerobot_dinov3.eval_results import find_eval_results
    from lerobot_dinov3.hub.checkpoint_check import verify_pretrained_model
    from lerobot_dinov3.policy.model_card import build_model_card

    verify_pretrained_model(model_dir)  # before anything is uploaded
    config = PreTrainedConfig.from_pretrained(model_dir)
    steps, dataset = _training_facts(model_dir)
    results = find_eval_results(run_dir) if model_dir != run_dir else []
    card = build_model_card(config, dataset or "unknown", None, None, results=results, steps=steps)
    api = HfApi()
    try:
        url = api.create_repo(repo_id, private=private, exist_ok=True)
        with tempfile.TemporaryDirectory() as tmp:
            staged = Path(tmp) / "policy"
            shutil.copytree(model_dir, staged)
            card.save(str(staged / "README.md"))
            api.upload_folder(
                repo_id=url.repo_id,
                folder_path=staged,
                repo_type="model",
                commit_message=f"Upload diffusion_dinov3 policy ({steps} steps)",
            )
    except HfHubHTTPError as err:
        status = err.response.status_code if err.response is not None else "?"
        raise UserError(f"push to {repo_id!r} failed: HTTP {status} from {api.endpoint}") from None
    except (OSError, httpx.HTTPError) as err:  # connection refused, DNS, dropped connection ...
        raise UserError(f"push to {repo_id!r} failed: cannot reach {api.endpoint} ({type(err).__name__})") from None
    return f"{api.endpoint}/{url.repo_id}"


def run(args) -> int:
    url = push(args.run_dir, args.repo_id, args.checkpoint, args.private)
    print(f"Pushed {args.run_dir} to {url}")
    return 0
