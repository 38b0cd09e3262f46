"""The model card pushed with a `diffusion_dinov3` policy.

LeRobot's card plus what a reader needs to judge the checkpoint: encoder, regime, pretrained source,
dataset, training steps and the measured success table (with 95% Wilson intervals). Built without
`ModelCard.validate()`, which POSTs to huggingface.co whatever HF_ENDPOINT says and so fails on self-hosted
Hubs and offline machines; the front matter is LeRobot's own, which the Hub accepts.
"""

from __future__ import annotations

from importlib.resources import files
from pathlib import Path

from lerobot_dinov3.eval_results import EvalResult, find_eval_results
from lerobot_dinov3.stats import format_rate


def summary_section(config, steps: int | None, dataset: str | None, results: list[EvalResult]) -> str:
    pretrained = "none (trained from scratch)" if config.encoder_regime == "scratch" else config.pretrained_encoder
    lines = [
        "## diffusion_dinov3 summary",
        "",
        "| setting | value |",
        "|---|---|",
        f"| vision encoder | `{config.vision_encoder}` |",
        f"| encoder regime | `{config.encoder_regime}` |",
        f"| pretrained weights | {pretrained} |",
        f"| dataset | {dataset or 'unknown'} |",
        f"| training steps | {steps if steps is not None else 'unknown'} |",
        f"| EMA weights | {'yes (these are the weights used in eval mode)' if config.use_ema else 'no'} |",
        f"| inference | {config.noise_scheduler_type}, {config.num_inference_steps or config.num_train_timesteps} steps |",
        "",
        "### Measured success",
        "",
    ]
    if not results:
        lines.append("No `lerobot-eval` results were found with this checkpoint; none are claimed.")
        return "\n".join(lines) + "\n"
    lines += ["| evaluation | episodes | success rate [95% Wilson CI] | avg max reward |", "|---|---|---|---|"]
    for r in results:
        rate = format_rate(r.successes, r.n_episodes)
        lines.append(f"| {r.name} | {r.n_episodes} | {rate} | {r.avg_max_reward:.3f} |")
    return "\n".join(lines) + "\n"


def build_model_card(
    config,
    dataset_repo_id: str,
    license: str | None,
    tags: list[str] | None,
    cfg=None,
    dataset_meta=None,
    results: list[EvalResult] | None = None,
    steps: int | None = None,
):
    from huggingface_hub import ModelCard, ModelCardData
    from lerobot.policies.pretrained import _build_card_context

    model_type = config.type
    card_data = ModelCardData(
        license=license or "apache-2.0",
        library_name="lerobot",
        pipeline_tag="robotics",
        tags=sorted(set(tags or []).union({"robotics", "lerobot", model_type, config.vision_encoder})),
        model_name=model_type,
        datasets=dataset_repo_id,
    )
    context = _build_card_context(cfg, dataset_meta, config.input_features, config.output_features)
    context["policy_repo_id"] = getattr(config, "repo_id", None)
    context["base_model"] = None
    template = files("lerobot.templates").joinpath("lerobot_modelcard_template.md").read_text(encoding="utf-8")
    card = ModelCard.from_template(card_data, template_str=template, **context)
    if results is None and cfg is not None and getattr(cfg, "output_dir", None):
        results = find_eval_results(Path(cfg.output_dir)) if Path(cfg.output_dir).is_dir() else []
    if steps is None and cfg is not None:
        steps = getattr(cfg, "steps", None)
    card.text = card.text.rstrip() + "\n\n" + summary_section(config, steps, dataset_repo_id, results or [])
    return card
