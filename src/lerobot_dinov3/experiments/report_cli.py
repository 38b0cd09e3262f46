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

from pathlib import Path

from lerobot_dinov3.errors import UserError
from lerobot_dinov3.experiments import study
from lerobot_dinov3.experiments.report_render import csv_text, markdown_report
from lerobot_dinov3.experiments.report_tables import (
    CELL_COLUMNS,
    PAPER_COLUMNS,
    TABLE_COLUMNS,
    cell_rows,
    table_i,
    table_rows,
)
from lerobot_dinov3.experiments.results import SELECTIONS, collect


def add_arguments(parser) -> None:
    parser.add_argument("runs_dir", type=Path, metavar="RUNS_DIR", help="the --out of `lerobot-dinov3 grid`")
    parser.add_argument("--out", type=Path, help="where to write the report (default RUNS_DIR/report)")
    parser.add_argument(
        "--select",
        choices=SELECTIONS,
        default="last",
        help="checkpoint per cell: the last evaluated (default) or the best one",
    )
    parser.add_argument("--no-plots", action="store_true", help="tables only")


def write_report(runs_dir: Path, out: Path | None = None, select: str = "last", plots: bool = True) -> Path:
    runs_dir = Path(runs_dir).resolve()
    if not runs_dir.is_dir():
        raise UserError(f"{runs_dir} is not a directory")
    results = collect(runs_dir)
    if not results:
        raise UserError(
            f"{runs_dir} holds no grid cells (expected <task>/<encoder>/<regime>/status.json "
            "written by `lerobot-dinov3 grid --out`)"
        )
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
    (out / "table_i.csv").write_text(csv_text(rows, TABLE_COLUMNS + PAPER_COLUMNS))
    (out / "cells.csv").write_text(csv_text(cell_rows(results, select), CELL_COLUMNS))
    report = out / "report.md"
    report.write_text(markdown_report(runs_dir, out, results, rows, select, plot_paths))
    return report


def run(args) -> int:
    report = write_report(args.runs_dir, args.out, args.select, plots=not args.no_plots)
    print(
        f"Report: {report} (tables: {report.parent / 'table_i.csv'}, {report.parent / 'cells.csv'}"
        + ("" if args.no_plots else f"; plots: {report.parent / 'plots'}")
        + ")"
    )
    return 0
