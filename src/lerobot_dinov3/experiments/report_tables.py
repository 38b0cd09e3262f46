"""Table I and the per-checkpoint rows as plain data (lists of dicts of text), from the collected results
(results.py); the renderers (report_render.py) only lay them out."""

from __future__ import annotations

import json
from pathlib import Path

from lerobot_dinov3.experiments import study
from lerobot_dinov3.experiments.cells import DONE, FAILED, NOT_RUN, PENDING, RUNNING, WEIGHTS_UNAVAILABLE, read_manifest
from lerobot_dinov3.experiments.paper_table import ARCHITECTURES, REGIME_LABELS, SPLIT_LABELS, TASK_LABELS, paper_value
from lerobot_dinov3.experiments.results import CellResults, ci
from lerobot_dinov3.stats import format_rate

TABLE_COLUMNS = ["Task", "Architecture", "Split", "No Pretrained", "Dataset", "Parameters", "Frozen", "Finetuning"]
STATE_TEXT = {
    NOT_RUN: "not run",
    FAILED: "failed",
    WEIGHTS_UNAVAILABLE: "weights unavailable",
    RUNNING: "in progress or interrupted",
    PENDING: "pending",
    DONE: "no result",
}
PAPER_COLUMNS = [f"{REGIME_LABELS[r]} (paper)" for r in study.REGIMES]


def measured_text(res: CellResults | None, split: str, select: str) -> str:
    """Our number for one Table I cell: '0.80 [0.49, 0.94] (8/10)', plus coverage on Push-T, or the state."""
    if res is None:
        return STATE_TEXT[NOT_RUN]
    chosen = res.selected(split, select)
    if chosen is None:
        return STATE_TEXT.get(res.state, res.state)
    _, result = chosen
    text = format_rate(result.successes, result.n_episodes)
    if res.cell.task == "pusht":
        text += f"; coverage {result.avg_max_reward:.2f}"
    if res.state != DONE:
        text += f" ({STATE_TEXT.get(res.state, res.state)})"
    return text


def paper_text(task: str, encoder: str, split: str, regime: str) -> str:
    value = paper_value(task, encoder, split, regime)
    return "" if value is None else f"{value:.2f}"


def table_rows(results: dict) -> list[tuple[str, str]]:
    """(task, encoder) pairs to show: every pair with a cell, in the paper's order."""
    present = {(t, e) for t, e, _ in results}
    return [(t, e) for t in study.TASKS for e in ARCHITECTURES if (t, e) in present]


def table_i(results: dict, select: str) -> list[dict[str, str]]:
    rows = []
    for task, encoder in table_rows(results):
        arch, dataset, params = ARCHITECTURES[encoder]
        for split in ("train", "test"):
            row = {
                "Task": TASK_LABELS[task],
                "Architecture": arch,
                "Split": SPLIT_LABELS[split],
                "Dataset": dataset,
                "Parameters": params,
            }
            for regime in study.REGIMES:
                row[REGIME_LABELS[regime]] = measured_text(results.get((task, encoder, regime)), split, select)
                row[f"{REGIME_LABELS[regime]} (paper)"] = paper_text(task, encoder, split, regime)
            rows.append(row)
    return rows


CELL_COLUMNS = [
    "task",
    "encoder",
    "regime",
    "split",
    "status",
    "step",
    "selected",
    "n_episodes",
    "successes",
    "success_rate",
    "ci_low",
    "ci_high",
    "coverage",
    "paper",
    "eval_dir",
]


def cell_rows(results: dict, select: str) -> list[dict[str, str]]:
    rows = []
    for (task, encoder, regime), res in sorted(results.items()):
        for split in ("train", "test"):
            chosen = res.selected(split, select)
            paper = paper_text(task, encoder, split, regime)
            base = {
                "task": task,
                "encoder": encoder,
                "regime": regime,
                "split": split,
                "status": res.state,
                "paper": paper,
            }
            curve = res.curve(split)
            if not curve:
                rows.append(base)
            for step, r in curve:
                low, high = ci(r)
                rows.append(
                    {
                        **base,
                        "step": step,
                        "selected": "yes" if chosen and chosen[0] == step else "",
                        "n_episodes": r.n_episodes,
                        "successes": r.successes,
                        "success_rate": f"{r.success_rate:.4f}",
                        "ci_low": f"{low:.4f}",
                        "ci_high": f"{high:.4f}",
                        "coverage": f"{r.avg_max_reward:.4f}",
                        "eval_dir": r.path.parent.as_posix(),
                    }
                )
    return rows


def budget_lines(runs_dir: Path, results: dict) -> list[str]:
    lines = []
    done = [r for r in results.values() if r.state == DONE]
    by_task: dict[str, set] = {}
    for res in done:
        s = res.status
        episodes = ", ".join(f"{k} {v}" for k, v in sorted(s.get("episodes", {}).items()))
        by_task.setdefault(res.cell.task, set()).add(f"{s.get('steps')} steps, rollouts per checkpoint: {episodes}")
    for task in study.TASKS:
        for text in sorted(by_task.get(task, ())):
            lines.append(f"- {TASK_LABELS[task]}: {text}")
    # The Dataset/Parameters columns describe the study's default weights; say so when cells used others.
    sources = sorted({(r.cell.encoder, r.status.get("pretrained")) for r in done if r.status.get("pretrained")})
    for encoder, source in sources:
        if source != study.PRETRAINED_SOURCES.get(encoder):
            lines.append(
                f"- {ARCHITECTURES[encoder][0]} frozen/finetune cells used weights from `{source}` "
                f"(not the study's `{study.PRETRAINED_SOURCES.get(encoder)}`)"
            )
    lines += policy_setting_lines(done)
    runs = read_manifest(runs_dir).get("runs", [])
    if runs:
        last = runs[-1]
        device = last.get("device") or "LeRobot's default device"
        lines.append(f"- batch size {last.get('batch_size')}, device: {device}")
    return lines


def policy_setting_lines(done: list) -> list[str]:
    """Where the cells' saved policies depart from the paper's literal settings, say how (read from each
    cell's final checkpoint config)."""
    seen: dict[str, set[str]] = {}
    for res in done:
        config_file = res.cell.train_dir / "checkpoints" / "last" / "pretrained_model" / "config.json"
        if not config_file.is_file():
            continue
        config = json.loads(config_file.read_text())
        label = f"{ARCHITECTURES[res.cell.encoder][0]} {res.cell.regime}"
        if res.cell.encoder == "resnet18" and res.cell.regime == "frozen":
            norm = (
                "the paper's fresh GroupNorm (never trained when frozen)"
                if config.get("use_group_norm")
                else "torchvision's pretrained BatchNorm, held in eval mode (the paper: fresh GroupNorm)"
            )
            seen.setdefault(f"{label}: {norm}", set())
        if config.get("dinov3_crop_fit") and res.cell.encoder != "resnet18":
            seen.setdefault(f"DINOv3 crops fed as `{config['dinov3_crop_fit']}` (paper: `truncate`)", set()).add(label)
        if config.get("normalization"):
            seen.setdefault(f"state/action normalization `{config['normalization']}`", set()).add(label)
    return [f"- {text}" + (f" ({', '.join(sorted(cells))})" if cells else "") for text, cells in seen.items()]
