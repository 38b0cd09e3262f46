"""The report's renderers: Markdown and CSV from the table data of report_tables.py."""

from __future__ import annotations

import csv
import io
import os
from pathlib import Path

from lerobot_dinov3.experiments.cells import DONE
from lerobot_dinov3.experiments.paper_table import PAPER_ROLLOUTS, REGIME_LABELS
from lerobot_dinov3.experiments.report_tables import STATE_TEXT, TABLE_COLUMNS, budget_lines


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


def markdown_report(runs_dir: Path, out: Path, results: dict, rows: list[dict], select: str, plots: dict) -> str:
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
        *budget_lines(runs_dir, results),
        "",
        markdown_table(rows),
    ]
    problems = [r for r in sorted(results.values(), key=lambda r: r.cell.name) if r.state != DONE]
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
