"""The report's renderers: Markdown and CSV from the table data of tables.py."""

from __future__ import annotations

import csv
import io
import os
from pathlib import Path

from lerobot_dinov3.grid.cells import DONE
from lerobot_dinov3.report.paper_table import ARCHITECTURES, PAPER_ROLLOUTS, REGIME_LABELS, TASK_LABELS
from lerobot_dinov3.report.tables import STATE_TEXT, TABLE_COLUMNS, budget_lines, protocol_lines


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


def _rel(path: Path, start: Path) -> str:
    return Path(os.path.relpath(path, start)).as_posix()


def _value(row: dict, key: str) -> str:
    return f"{float(row[key]):.2f}" if row.get(key) else "n/a"


def _spread(row: dict, key: str, interval: str) -> str:
    """'0.85 ± 0.07 [0.21, 1.00] (t over seeds)' from a seeds row's fields."""
    text = _value(row, key)
    if row.get(f"{key}_sd"):
        text += f" ± {float(row[f'{key}_sd']):.2f}"
    if row.get(f"{key}_ci_low"):
        text += f" [{float(row[f'{key}_ci_low']):.2f}, {float(row[f'{key}_ci_high']):.2f}]"
    return text + (f" ({interval})" if interval else "")


def _checkpoints(count: str) -> str:
    return f"{count} checkpoint" + ("" if count == "1" else "s")


SEED_TABLE = ["Task", "Architecture", "Regime", "Split", "Metric", "Seed", "Final checkpoint", "Max over checkpoints",
              "Mean of the last k", "Paper"]  # fmt: skip


def seed_table(rows: list[dict[str, str]]) -> str:
    """The seeds rows (tables.seed_rows) as Markdown: one row per seed, then their aggregate."""
    lines = ["| " + " | ".join(SEED_TABLE) + " |", "|" + "---|" * len(SEED_TABLE)]
    for row in rows:
        label = ARCHITECTURES[row["encoder"]][0]
        if row["seed"] == "all":
            seed = f"**all {row['runs']}**"
            final = _spread(row, "final", row["final_interval"])
            best = _spread(row, "max", "t over seeds")
            last = _spread(row, "mean_last_k", "t over seeds") + f", {_checkpoints(row['last_k_checkpoints'])} each"
        else:
            seed = row["seed"]
            final = _spread(row, "final", row["final_interval"]) + f" @ {row['final_step']}"
            best = f"{_value(row, 'max')} @ {row['max_step']}"
            last = f"{_value(row, 'mean_last_k')} over {_checkpoints(row['last_k_checkpoints'])}"
        cells = [TASK_LABELS[row["task"]], label, REGIME_LABELS[row["regime"]], row["split"], row["metric"], seed,
                 final, best, last, row.get("paper", "")]  # fmt: skip
        lines.append("| " + " | ".join(_md_escape(c) for c in cells) + " |")
    return "\n".join(lines) + "\n"


def markdown_report(
    runs_dir: Path,
    out: Path,
    results: dict,
    rows: list[dict],
    select: str,
    plots: dict,
    seeds: list[dict] | None = None,
    last_k: int = 10,
) -> str:
    protocol = protocol_lines(results)
    parts = [
        "# Results in the layout of Table I",
        "",
        f"Runs: `{runs_dir}`. Each cell: our success rate with its 95% Wilson interval and (successes/rollouts) "
        f"at the {'last evaluated' if select == 'last' else 'best evaluated'} checkpoint, then the paper's value. "
        "Push-T cells add the coverage score (LeRobot's `avg_max_reward`, Diffusion Policy's Push-T `mean_score`): "
        "the paper's Push-T numbers are most likely that score, so compare them with our coverage. "
        f"The paper's values come from {PAPER_ROLLOUTS['test']} test and {PAPER_ROLLOUTS['train']} train rollouts "
        "per cell after 100 epochs. Over several training seeds (`grid --seeds`) a cell pools its seeds' episodes.",
        "",
        "**Budget of these runs**" if results else "",
        *budget_lines(runs_dir, results),
        "",
        "**How they were evaluated** (each evaluation's provenance.json)" if protocol else "",
        *protocol,
        "",
        markdown_table(rows),
    ]
    if seeds:
        parts += [
            f"## Per training seed: the final checkpoint, and Diffusion Policy's max and mean of the last {last_k}",
            "",
            "Per cell, split and metric: each seed's final checkpoint, its max over the evaluated checkpoints and "
            f"the mean of its last {last_k} evaluated ones (Diffusion Policy's Table 2 reports max / mean of the "
            "last 10, over 3 seeds); then, over two or more seeds, each as mean ± sd over seeds with a 95% interval. "
            "The final success's interval is Wilson's on the seeds' episodes pooled (rollout noise only; the sd shows "
            "how far the seeds differ); the others' are Student-t over seeds (mean ± t·sd/√n, clipped to [0, 1]), "
            "wide for few seeds. The paper's value stands on the metric it reports (Push-T: coverage).",
            "",
            seed_table(seeds),
        ]
    every_run = [run for runs in results.values() for run in runs]
    problems = [r for r in sorted(every_run, key=lambda r: r.cell.name) if r.state != DONE]
    if problems:
        parts += ["## Cells without a complete result", ""]
        for res in problems:
            message = (res.status.get("message") or "").strip().replace("\n", " ")
            parts.append(
                f"- `{res.cell.name}`: {STATE_TEXT.get(res.state, res.state)}"
                + (f": {message[:400]}" if message else "")
            )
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
    for res in sorted(every_run, key=lambda r: r.cell.name):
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
