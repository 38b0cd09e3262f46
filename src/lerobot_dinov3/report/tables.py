"""Table I and the per-checkpoint rows as plain data (lists of dicts of text), from the collected results
(results.py); the renderers (render.py) only lay them out."""

from __future__ import annotations

import json
from pathlib import Path

from lerobot_dinov3.grid.cells import DONE, FAILED, NOT_RUN, PENDING, RUNNING, WEIGHTS_UNAVAILABLE, read_manifest
from lerobot_dinov3.report.paper_table import ARCHITECTURES, REGIME_LABELS, SPLIT_LABELS, TASK_LABELS, paper_value
from lerobot_dinov3.report.results import (
    LAST_K,
    CellResults,
    Spread,
    ci,
    final_over_seeds,
    metrics,
    over_seeds,
    summarize,
)
from lerobot_dinov3.stats import format_rate, wilson_interval
from lerobot_dinov3.study import settings

TABLE_COLUMNS = ["Task", "Architecture", "Split", "No Pretrained", "Dataset", "Parameters", "Frozen", "Finetuning"]
STATE_TEXT = {
    NOT_RUN: "not run",
    FAILED: "failed",
    WEIGHTS_UNAVAILABLE: "weights unavailable",
    RUNNING: "in progress or interrupted",
    PENDING: "pending",
    DONE: "no result",
}
PAPER_COLUMNS = [f"{REGIME_LABELS[r]} (paper)" for r in settings.REGIMES]


def measured_text(runs: list[CellResults] | None, split: str, select: str) -> str:
    """Our number for one Table I cell: '0.80 [0.49, 0.94] (8/10)', plus coverage on Push-T, or the state. Over
    several training seeds, the chosen checkpoints' episodes pooled: '0.80 [0.71, 0.87] (80/100, 2 seeds)',
    with the runs that are not done named."""
    if not runs:
        return STATE_TEXT[NOT_RUN]
    chosen = [c[1] for c in (run.selected(split, select) for run in runs) if c is not None]
    if not chosen:
        return STATE_TEXT.get(runs[0].state, runs[0].state)
    successes, n = sum(r.successes for r in chosen), sum(r.n_episodes for r in chosen)
    if len(runs) == 1:
        text = format_rate(successes, n)
    else:
        low, high = wilson_interval(successes, n)
        text = f"{successes / n:.2f} [{low:.2f}, {high:.2f}] ({successes}/{n}, {len(chosen)} seeds)"
    if runs[0].cell.task == "pusht":
        text += f"; coverage {sum(r.avg_max_reward for r in chosen) / len(chosen):.2f}"
    unfinished = [run for run in runs if run.state != DONE]
    if len(runs) == 1 and unfinished:
        text += f" ({STATE_TEXT.get(runs[0].state, runs[0].state)})"
    elif unfinished:
        text += " (" + ", ".join(f"seed {r.seed_label}: {STATE_TEXT.get(r.state, r.state)}" for r in unfinished) + ")"
    return text


def paper_text(task: str, encoder: str, split: str, regime: str) -> str:
    value = paper_value(task, encoder, split, regime)
    return "" if value is None else f"{value:.2f}"


def table_rows(results: dict) -> list[tuple[str, str]]:
    """(task, encoder) pairs to show: every pair with a cell, in the paper's order."""
    present = {(t, e) for t, e, _ in results}
    return [(t, e) for t in settings.TASKS for e in ARCHITECTURES if (t, e) in present]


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
            for regime in settings.REGIMES:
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
    "seed",
    "eval_seeds",
    "sampler",
    "code_revision",
    "machine",
]


def eval_seeds_text(result) -> str:
    """'100000-100049' from the evaluation's provenance; '' without one."""
    seeds = result.seed_range
    return "" if seeds is None else f"{seeds[0]}-{seeds[1]}"


def sampler_text(result) -> str:
    """'DDIM, 10 steps' from the evaluation's provenance; '' without one."""
    sampler = (result.provenance or {}).get("sampler") or {}
    kind, steps = sampler.get("noise_scheduler_type"), sampler.get("num_inference_steps")
    return f"{kind}, {steps} steps" if kind else ""


def machine_text(provenance: dict | None) -> str:
    machine = (provenance or {}).get("machine") or {}
    if not machine:
        return ""
    gpus = machine.get("gpus") or []
    return machine.get("cpu", "") + (f"; GPU: {', '.join(gpus)}" if gpus else "; no GPU")


def cell_rows(results: dict, select: str) -> list[dict[str, str]]:
    rows = []
    for (task, encoder, regime), res in ((key, run) for key, runs in sorted(results.items()) for run in runs):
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
                "seed": "" if res.cell.seed is None else res.cell.seed,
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
                        "eval_seeds": eval_seeds_text(r),
                        "sampler": sampler_text(r),
                        "code_revision": (r.provenance or {}).get("code_revision", ""),
                        "machine": machine_text(r.provenance),
                    }
                )
    return rows


def budget_lines(runs_dir: Path, results: dict) -> list[str]:
    lines = []
    done = [r for runs in results.values() for r in runs if r.state == DONE]
    by_task: dict[str, set] = {}
    for res in done:
        s = res.status
        episodes = ", ".join(f"{k} {v}" for k, v in sorted(s.get("episodes", {}).items()))
        by_task.setdefault(res.cell.task, set()).add(f"{s.get('steps')} steps, rollouts per checkpoint: {episodes}")
    for task in settings.TASKS:
        for text in sorted(by_task.get(task, ())):
            lines.append(f"- {TASK_LABELS[task]}: {text}")
    # The Dataset/Parameters columns describe the study's default weights; say so when cells used others.
    sources = sorted({(r.cell.encoder, r.status.get("pretrained")) for r in done if r.status.get("pretrained")})
    for encoder, source in sources:
        if source != settings.PRETRAINED_SOURCES.get(encoder):
            lines.append(
                f"- {ARCHITECTURES[encoder][0]} frozen/finetune cells used weights from `{source}` "
                f"(not the study's `{settings.PRETRAINED_SOURCES.get(encoder)}`)"
            )
    lines += policy_setting_lines(done)
    runs = read_manifest(runs_dir).get("runs", [])
    if runs:
        last = runs[-1]
        device = last.get("device") or "LeRobot's default device"
        processes = last.get("processes") or 1
        split = f" ({processes} processes x {last['batch_size'] // processes})" if processes > 1 else ""
        seeds = f", training seeds {', '.join(map(str, last['seeds']))}" if last.get("seeds") else ""
        lines.append(f"- batch size {last.get('batch_size')}{split}, device: {device}{seeds}")
    return lines


ASSUMED_PROTOCOL = "test rows from seeds 100000.., train rows from the dataset's initial states"


def protocol_lines(results: dict) -> list[str]:
    """How the evaluations ran, read from their provenance.json: per task and split the seeds, episodes, initial
    states and sampler, then the code revisions and machines. Evaluations without one (run before the grid
    wrote it) are said to be assumed to follow the protocol, as the report did before."""
    seen: dict[tuple[str, str], set[str]] = {}
    revisions, machines, without = set(), set(), 0
    for runs in results.values():
        for run in runs:
            for (split, _), r in run.evals.items():
                if r.provenance is None:
                    without += 1
                    continue
                p = r.provenance
                states = p.get("initial_states") or {}
                start = (
                    "from seeds"
                    if states.get("kind") != "dataset initial states"
                    else (
                        f"from the dataset's {states.get('stored')} stored initial states (state s mod "
                        f"{states.get('stored')} for seed s), seeds"
                    )
                )
                seen.setdefault((run.cell.task, split), set()).add(
                    f"{p.get('n_episodes')} episodes {start} {eval_seeds_text(r)}; sampler {sampler_text(r) or '?'}"
                )
                revisions.add(p.get("code_revision", "?"))
                machines.add(machine_text(p))
    lines = []
    for task in settings.TASKS:
        for split in ("test", "train"):
            for text in sorted(seen.get((task, split), ())):
                lines.append(f"- {TASK_LABELS[task]} {split} rows: {text}")
    if revisions:
        lines.append(f"- code: {', '.join(sorted(revisions))}; machine: {'; '.join(sorted(m for m in machines if m))}")
    if without:
        lines.append(f"- {without} evaluation(s) have no provenance.json (run before the grid wrote it): assumed "
                     f"{ASSUMED_PROTOCOL}")  # fmt: skip
    return lines


SEED_COLUMNS = [
    "task",
    "encoder",
    "regime",
    "split",
    "metric",
    "seed",
    "runs",
    "final",
    "final_sd",
    "final_ci_low",
    "final_ci_high",
    "final_interval",
    "final_step",
    "max",
    "max_sd",
    "max_ci_low",
    "max_ci_high",
    "max_step",
    "mean_last_k",
    "mean_last_k_sd",
    "mean_last_k_ci_low",
    "mean_last_k_ci_high",
    "last_k_checkpoints",
    "paper",
]


def _number(x: float) -> str:
    return "" if x != x else f"{x:.4f}"


def _spread_fields(prefix: str, spread: Spread) -> dict[str, str]:
    return {
        prefix: _number(spread.mean),
        f"{prefix}_sd": _number(spread.sd),
        f"{prefix}_ci_low": _number(spread.low),
        f"{prefix}_ci_high": _number(spread.high),
    }


def seed_rows(results: dict, last_k: int = LAST_K) -> list[dict[str, str]]:
    """Per cell, split and metric: one row per training seed (final checkpoint, max over checkpoints, mean of
    the last `last_k`), then, over two or more seeds, a row `seed=all` with each as mean, sd and 95% interval.
    The paper's value stands on the metric it reports (Push-T: coverage; the rest: success)."""
    rows = []
    for task, encoder, regime in sorted(results):
        runs = results[(task, encoder, regime)]
        for split in ("train", "test"):
            for metric in metrics(task):
                summaries = [s for s in (summarize(run, split, metric, last_k) for run in runs) if s is not None]
                if not summaries:
                    continue
                paper_metric = "coverage" if task == "pusht" else "success"
                base = {"task": task, "encoder": encoder, "regime": regime, "split": split, "metric": metric,
                        "paper": paper_text(task, encoder, split, regime) if metric == paper_metric else ""}  # fmt: skip
                for s in summaries:
                    low, high = ci(s.final) if metric == "success" else (float("nan"), float("nan"))
                    rows.append(
                        {
                            **base,
                            "seed": s.run.seed_label,
                            "runs": "1",
                            "final": _number(s.final_value),
                            "final_ci_low": _number(low),
                            "final_ci_high": _number(high),
                            "final_interval": f"Wilson, {s.final.successes}/{s.final.n_episodes}"
                            if metric == "success"
                            else "",
                            "final_step": str(s.final_step),
                            "max": _number(s.max_value),
                            "max_step": str(s.max_step),
                            "mean_last_k": _number(s.last_k_value),
                            "last_k_checkpoints": str(s.last_k_count),
                        }
                    )
                if len(summaries) < 2:
                    continue
                final = final_over_seeds(summaries, metric)
                rows.append(
                    {
                        **base,
                        "seed": "all",
                        "runs": str(len(summaries)),
                        **_spread_fields("final", final),
                        "final_interval": final.interval,
                        "final_step": ",".join(sorted({str(s.final_step) for s in summaries})),
                        **_spread_fields("max", over_seeds([s.max_value for s in summaries])),
                        **_spread_fields("mean_last_k", over_seeds([s.last_k_value for s in summaries])),
                        "last_k_checkpoints": ",".join(sorted({str(s.last_k_count) for s in summaries})),
                    }
                )
    return rows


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
