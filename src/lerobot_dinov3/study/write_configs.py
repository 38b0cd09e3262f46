"""Write the `lerobot-train --config_path` files: the study's 24 into `study/configs/`, and the CPU
recipe's 8 (`settings.CPU_*`, one per task and encoder, from scratch) into `study/configs/cpu/`.

    python -m lerobot_dinov3.study.write_configs          # (re)write them
    python -m lerobot_dinov3.study.write_configs --check  # exit 1 if a committed file differs

The files are generated from `settings.py` (never edited by hand) so they cannot drift from what the grid
runs; a test checks the committed files equal the generated ones and parse with lerobot-train's parser.

JSON, not YAML: `TrainPipelineConfig.from_pretrained`, which lerobot-train uses for --config_path, parses
the file under `draccus.config_type("json")`.

Each file leaves the dataset location open (`dataset.root: null`). Use one with a converted dataset:

    lerobot-train --config_path=.../configs/lift_dinov3_vits16_finetune.json \\
        --dataset.root=data/lift_ph_abs --output_dir=outputs/lift_dinov3_finetune
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from lerobot_dinov3.study import settings

CONFIG_DIR = Path(__file__).resolve().parent / "configs"


def train_config(task: str, encoder: str, regime: str) -> dict:
    spec = settings.TASKS[task]
    steps = settings.reference_steps(task)
    policy = settings.policy_settings()
    policy.update(vision_encoder=encoder, encoder_regime=regime, crop_shape=[spec.crop, spec.crop])
    if encoder == "resnet18":
        policy["use_group_norm"] = settings.USE_GROUP_NORM[regime]
    if regime != "scratch":
        policy["pretrained_encoder"] = settings.PRETRAINED_SOURCES[encoder]
    env: dict = {"type": spec.env_type}
    if spec.env_task is not None:
        env["task"] = spec.env_task
    if spec.action_mode is not None:
        env["action_space"] = spec.action_mode
    return {
        # The converted dataset: pass --dataset.root=<dir written by `lerobot-dinov3 convert`>.
        "dataset": {"repo_id": f"local/{task}", "root": None, "video_backend": "pyav", "use_imagenet_stats": True},
        # Recorded for `lerobot-eval` and for users who want lerobot-train's periodic sim eval
        # (--env_eval_freq=N); the grid evaluates checkpoints with lerobot-eval instead.
        "env": env,
        "policy": policy,
        "output_dir": None,
        "job_name": f"{task}_{encoder}_{regime}",
        "seed": settings.SEED,
        "batch_size": settings.BATCH_SIZE,
        "num_workers": settings.NUM_WORKERS,
        "steps": steps,
        "save_freq": max(1, steps * settings.CHECKPOINT_EVERY_EPOCHS // settings.EPOCHS),
        "env_eval_freq": 0,
        "log_freq": 100,
        "wandb": {"enable": False},
    }


def cpu_train_config(task: str, encoder: str) -> dict:
    """The CPU recipe: the study's scratch config with the departures of `settings.CPU_*`."""
    config = train_config(task, encoder, "scratch")
    config["policy"].update(settings.CPU_POLICY_OVERRIDES, **settings.CPU_ENCODER_OVERRIDES[encoder])
    steps = settings.CPU_STEPS[(task, encoder)]
    config.update(
        job_name=f"{task}_{encoder}_scratch",  # the name the grid gives the cell
        num_workers=settings.CPU_NUM_WORKERS,
        steps=steps,
        save_freq=steps // settings.CPU_SAVE_EVERY_FRACTION,
    )
    return config


def render(config: dict) -> str:
    return json.dumps(config, indent=2) + "\n"


def expected_files() -> dict[str, str]:
    """Every generated file, by its path relative to the config directory."""
    files = {
        settings.config_name(task, encoder, regime): render(train_config(task, encoder, regime))
        for task in settings.TASKS
        for encoder in settings.ENCODERS
        for regime in settings.REGIMES
    }
    files.update(
        {
            f"{settings.CPU_RECIPE_DIR}/{settings.cpu_config_name(task, encoder)}": render(
                cpu_train_config(task, encoder)
            )
            for task in settings.TASKS
            for encoder in settings.ENCODERS
        }
    )
    return files


def config_path(task: str, encoder: str, regime: str) -> Path:
    return CONFIG_DIR / settings.config_name(task, encoder, regime)


def cpu_config_path(task: str, encoder: str) -> Path:
    return CONFIG_DIR / settings.CPU_RECIPE_DIR / settings.cpu_config_name(task, encoder)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="only compare; exit 1 if a file is missing or differs")
    parser.add_argument("--out", type=Path, default=CONFIG_DIR)
    args = parser.parse_args(argv)
    files = expected_files()
    if args.check:
        stale = [n for n, text in files.items() if not (args.out / n).is_file() or (args.out / n).read_text() != text]
        found = [*args.out.glob("*.json"), *args.out.glob(f"{settings.CPU_RECIPE_DIR}/*.json")]
        extra = sorted(str(p.relative_to(args.out)) for p in found if str(p.relative_to(args.out)) not in files)
        for name in stale:
            print(f"out of date: {args.out / name}", file=sys.stderr)
        for name in extra:
            print(f"not generated: {args.out / name}", file=sys.stderr)
        return 1 if stale or extra else 0
    (args.out / settings.CPU_RECIPE_DIR).mkdir(parents=True, exist_ok=True)
    for name, text in files.items():
        (args.out / name).write_text(text)
    print(f"wrote {len(files)} configs to {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
