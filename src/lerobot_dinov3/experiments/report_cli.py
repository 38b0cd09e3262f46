"""`lerobot-dinov3 report RUNS_DIR`: the grid's results in the layout of the paper's Table I.

Writes into --out (default RUNS_DIR/report):
    report.md     Table I layout (Task, Architecture, Split, No Pretrained, Dataset, Parameters, Frozen,
                  Finetuning); each cell is our success rate with its 95% Wilson interval and count, the
                  coverage score on Push-T, and the paper's number beside it; then plots and video links
    table_i.csv   the same table, one column per regime for ours and one for the paper's
    cells.csv     one row per (cell, split, evaluated checkpoint): the numbers behind the table and plots
    plots/        success against training steps per cell, and overview.png with all cells

A cell that was not run, failed, or whose pretrained weights were unavailable says so in its place.
"""

from __future__ import annotations

import csv
import io
import json
import os
from pathlib import Path

from lerobot_dinov3.errors import UserError
from lerobot_dinov3.experiments import cells as C
from lerobot_dinov3.experiments import study
from lerobot_dinov3.experiments.paper_table import (
    ARCHITECTURES,
    PAPER_ROLLOUTS,
    REGIME_LABELS,
    SPLIT_LABELS,
    TASK_LABELS,
    paper_value,
)
from lerobot_dinov3.experiments.results import SELECTIONS, CellResults, ci, collect
from lerobot_dinov3.stats import format_rate

TABLE_COLUMNS = ["Task", "Architecture", "Split", "No Pretrained", "Dataset", "Parameters", "Frozen", "Finetuning"]
STATE_TEXT = {C.NOT_RUN: "not run", C.FAILED: "failed", C.WEIGHTS_UNAVAILABLE: "weights unavailable",
              C.RUNNING: "in progress or interrupted", C.PENDING: "pending", C.DONE: "no result"}  # fmt: skip


def add_arguments(parser) -> None:
    parser.add_argument("runs_dir", type=Path, metavar="RUNS_DIR", help="the --out of `lerobot-dinov3 grid`")
    parser.add_argument("--out", type=Path, help="where to write the report (default RUNS_DIR/report)")
    parser.add_argument("--select", choices=SELECTIONS, default="last",
                        help="checkpoint per cell: the last evaluated (default) or the best one")  # fmt: skip
    parser.add_argument("--no-plots", action="store_true", help="tables only")


# ---- cell text -----------------------------------------------------------------------------------------


def measured_text(res: CellResults | None, split: str, select: str) -> str:
    """Our number for one Table I cell: '0.80 [0.49, 0.94] (8/10)', plus coverage on Push-T, or the state."""
    if res is None:
        return STATE_TEXT[C.NOT_RUN]
    chosen = res.selected(split, select)
    if chosen is None:
        return STATE_TEXT.get(res.state, res.state)
    _, result = chosen
    text = format_rate(result.successes, result.n_episodes)
    if res.cell.task == "pusht":
        text += f"; coverage {result.avg_max_reward:.2f}"
    if res.state != C.DONE:
        text += f" ({STATE_TEXT.get(res.state, res.state)})"
    return text


def paper_text(task: str, encoder: str, split: str, regime: str) -> str:
    value = paper_value(task, encoder, split, regime)
    return "" if value is None else f"{value:.2f}"


# ---- tables --------------------------------------------------------------------------------------------


def table_rows(results: dict) -> list[tuple[str, str]]:
    """(task, encoder) pairs to show: every pair with a cell, in the paper's order."""
    present = {(t, e) for t, e, _ in results}
    return [(t, e) for t in study.TASKS for e in ARCHITECTURES if (t, e) in present]


def table_i(results: dict, select: str) -> list[dict[str, str]]:
    rows = []
    for task, encoder in table_rows(results):
        arch, dataset, params = ARCHITECTURES[encoder]
        for split in ("train", "test"):
            row = {"Task": TASK_LABELS[task], "Architecture": arch, "Split": SPLIT_LABELS[split],
                   "Dataset": dataset, "Parameters": params}  # fmt: skip
            for regime in study.REGIMES:
                row[REGIME_LABELS[regime]] = measured_text(results.get((task, encoder, regime)), split, select)
                row[f"{REGIME_LABELS[regime]} (paper)"] = paper_text(task, encoder, split, regime)
            rows.append(row)
    return rows


def _md_escape(text: str) -> str:
    return text.replace("|", "\\|")


def markdown_table(rows: list[dict[str, str]]) -> str:
    lines = ["| " + " | ".join(TABLE_COLUMNS) + " |", "|" + "---|" * len(TABLE_COLUMNS)]
    for row in rows:
        cells = []
        for col in TABLE_COLUMNS:
            value = row[col]
            if col in REGIME_LABELS.values() and row.get(f"{col} (paper)"):
                value = f"{value} · paper {row[f'{col} (paper)']}"
            cells.append(_md_escape(value))
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def csv_text(rows: list[dict[str, str]], columns: list[str]) -> str:
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=columns, lineterminator="\n")
    writer.writeheader()
    for row in rows:
        writer.writerow({c: row.get(c, "") for c in columns})
    return buf.getvalue()


CELL_COLUMNS = ["task", "encoder", "regime", "split", "status", "step", "selected", "n_episodes", "successes",
                "success_rate", "ci_low", "ci_high", "coverage", "paper", "eval_dir"]  # fmt: skip


def cell_rows(results: dict, select: str) -> list[dict[str, str]]:
    rows = []
    for (task, encoder, regime), res in sorted(results.items()):
        for split in ("train", "test"):
            chosen = res.selected(split, select)
            paper = paper_text(task, encoder, split, regime)
            base = {"task": task, "encoder": encoder, "regime": regime, "split": split, "status": res.state,
                    "paper": paper}  # fmt: skip
            curve = res.curve(split)
            if not curve:
                rows.append(base)
            for step, r in curve:
                low, high = ci(r)
                rows.append({**base, "step": step, "selected": "yes" if chosen and chosen[0] == step else "",
                             "n_episodes": r.n_episodes, "successes": r.successes,
                             "success_rate": f"{r.success_rate:.4f}", "ci_low": f"{low:.4f}", "ci_high": f"{high:.4f}",
                             "coverage": f"{r.avg_max_reward:.4f}", "eval_dir": r.path.parent.as_posix()})  # fmt: skip
    return rows


# ---- the Markdown report -------------------------------------------------------------------------------


def _budget_lines(runs_dir: Path, results: dict) -> list[str]:
    lines = []
    done = [r for r in results.values() if r.state == C.DONE]
    by_task: dict[str, set] = {}
    for res in done:
        s = res.status
        episodes = ", ".join(f"{k} {v}" for k, v in sorted(s.get("episodes", {}).items()))
        by_task.setdefault(res.cell.task, set()).add(f"{s.get('steps')} steps, rollouts per checkpoint: {episodes}")
    for task in study.TASKS:
        for text in sorted(by_task.get(task, ())):
            lines.append(f"- {TASK_LABELS[task]}: {text}")
    # The Dataset/Parameters columns describe the study's default weights; say so when cells used others.
    from lerobot_dinov3.experiments.study import PRETRAINED_SOURCES

    sources = sorted({(r.cell.encoder, r.status.get("pretrained")) for r in done if r.status.get("pretrained")})
    for encoder, source in sources:
        if source != PRETRAINED_SOURCES.get(encoder):
            lines.append(f"- {ARCHITECTURES[encoder][0]} frozen/finetune cells used weights from `{source}` "
                         f"(not the study's `{PRETRAINED_SOURCES.get(encoder)}`)")  # fmt: skip
    lines += _policy_setting_lines(done)
    runs = C.read_manifest(runs_dir).get("runs", [])
    if runs:
        last = runs[-1]
        device = last.get("device") or "LeRobot's default device"
        lines.append(f"- batch size {last.get('batch_size')}, device: {device}")
    return lines


def _policy_setting_lines(done: list) -> list[str]:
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
            norm = ("the paper's fresh GroupNorm (never trained when frozen)" if config.get("use_group_norm")
                    else "torchvision's pretrained BatchNorm, held in eval mode (the paper: fresh GroupNorm)")  # fmt: skip
            seen.setdefault(f"{label}: {norm}", set())
        if config.get("dinov3_crop_fit") and res.cell.encoder != "resnet18":
            seen.setdefault(f"DINOv3 crops fed as `{config['dinov3_crop_fit']}` (paper: `truncate`)", set()).add(label)
        if config.get("normalization"):
            seen.setdefault(f"state/action normalization `{config['normalization']}`", set()).add(label)
    return [f"- {text}" + (f" ({', '.join(sorted(cells))})" if cells else "") for text, cells in seen.items()]


def _rel(path: Path, start: Path) -> str:
    return Path(os.path.relpath(path, start)).as_posix()


def markdown_report(runs_dir: Path, out: Path, results: dict, select: str, plots: dict) -> str:
    rows = table_i(results, select)
    parts = [
        "# Results in the layout of Table I",
        "",
        f"Runs: `{runs_dir}`. Each cell: our success rate with its 95% Wilson interval and (successes/rollouts) "
        f"at the {'last evaluated' if select == 'last' else 'best evaluated'} checkpoint, then the paper's value. "
        "Push-T cells add the coverage score (LeRobot's `avg_max_reward`, Diffusion Policy's Push-T `mean_score`): "
        "the paper's Push-T numbers are most likely that score, so compare them with our coverage. "
        f"The paper's values come from {PAPER_ROLLOUTS['test']} test and {PAPER_ROLLOUTS['train']} train rollouts "
        "per cell after 100 epochs. Test rows start from seeds 100000.., train rows from the dataset's initial states.",
        "",
        "**Budget of these runs**" if results else "",
        *_budget_lines(runs_dir, results),
        "",
        markdown_table(rows),
    ]
    problems = [r for r in sorted(results.values(), key=lambda r: r.cell.name) if r.state != C.DONE]
    if problems:
        parts += ["## Cells without a complete result", ""]
        for res in problems:
            message = (res.status.get("message") or "").strip().replace("\n", " ")
            parts.append(f"- `{res.cell.name}`: {STATE_TEXT.get(res.state, res.state)}"
                         + (f": {message[:400]}" if message else ""))  # fmt: skip
        parts.append("")
    if plots:
        parts += ["## Success against training steps", ""]
        if "overview" in plots:
            parts += [f"![all cells]({_rel(plots['overview'], out)})", ""]
        for key, path in plots.items():
            if key != "overview":
                parts.append(f"![{'/'.join(key)}]({_rel(path, out)})")
        parts.append("")
    video_lines = []
    for _, res in sorted(results.items()):
        for split in ("test", "train"):
            chosen = res.selected(split, select)
            if chosen is None:
                continue
            videos = res.videos(split, chosen[0])
            if videos:
                links = " ".join(f"[{i}]({_rel(v, out)})" for i, v in enumerate(videos))
                video_lines.append(f"- `{res.cell.name}` {split} @ step {chosen[0]}: {links}")
    if video_lines:
        parts += ["## Rollout videos", "", *video_lines, ""]
    return "\n".join(parts).rstrip() + "\n"


def write_report(runs_dir: Path, out: Path | None = None, select: str = "last", plots: bool = True) -> Path:
    runs_dir = Path(runs_dir).resolve()
    if not runs_dir.is_dir():
        raise UserError(f"{runs_dir} is not a directory")
    results = collect(runs_dir)
    if not results:
        raise UserError(f"{runs_dir} holds no grid cells (expected <task>/<encoder>/<regime>/status.json "
                        "written by `lerobot-dinov3 grid --out`)")  # fmt: skip
    out = (Path(out) if out else runs_dir / "report").resolve()
    out.mkdir(parents=True, exist_ok=True)
    plot_paths: dict = {}
    if plots:
        from lerobot_dinov3.experiments.plots import plot_cell, plot_overview

        for key, res in sorted(results.items()):
            if res.evals:  # a cell without results is shown by its state in the table and the overview
                plot_paths[key] = plot_cell(res, out / "plots" / f"{'_'.join(key)}.png")
        regimes = [r for r in study.REGIMES if any(k[2] == r for k in results)]
        plot_paths["overview"] = plot_overview(table_rows(results), regimes, results, out / "plots" / "overview.png")
    rows = table_i(results, select)
    columns = TABLE_COLUMNS + [f"{REGIME_LABELS[r]} (paper)" for r in study.REGIMES]
    (out / "table_i.csv").write_text(csv_text(rows, columns))
    (out / "cells.csv").write_text(csv_text(cell_rows(results, select), CELL_COLUMNS))
    report = out / "report.md"
    report.write_text(markdown_report(runs_dir, out, results, select, plot_paths))
    return report


def run(args) -> int:
    report = write_report(args.runs_dir, args.out, args.select, plots=not args.no_plots)
    print(f"Report: {report} (tables: {report.parent / 'table_i.csv'}, {report.parent / 'cells.csv'}"
          + ("" if args.no_plots else f"; plots: {report.parent / 'plots'}") + ")")  # fmt: skip
    return 0
