"""`lerobot-dinov3 report RUNS_DIR`: the grid's results in the layout of the paper's Table I.

Writes into --out (default RUNS_DIR/report):
    report.md     Table I layout (Task, Architecture, Split, No Pretrained, Dataset, Parameters, Frozen,
                  Finetuning); each cell is our success rate with its 95% Wilson interval and count, the
                  coverage score on Push-T, and the paper's number beside it; then plots and video links
    table_i.csv   the same table, one column per regime for ours and one for the paper's
    cells.csv     one row per (cell, seed, split, evaluated checkpoint): the numbers behind the table and plots,
                  with each evaluation's seeds, sampler, code revision and machine from its provenance.json
    seeds.csv     per cell, split and metric: each training seed's final checkpoint, max over checkpoints and
                  mean of the last k (--last-k), and over 2+ seeds their mean, sd and 95% interval
    plots/        success against training steps per cell (per seed), and overview.png with all cells

A cell that was not run, failed, or whose pretrained weights were unavailable says so in its place.
"""

from __future__ import annotations

import os
from pathlib import Path

from lerobot_dinov3.errors import UserError
from lerobot_dinov3.extras import require_extra
from lerobot_dinov3.report.render import csv_text, markdown_report
from lerobot_dinov3.report.results import LAST_K, SELECTIONS, collect
from lerobot_dinov3.report.tables import (
    CELL_COLUMNS,
    PAPER_COLUMNS,
    SEED_COLUMNS,
    TABLE_COLUMNS,
    cell_rows,
    seed_rows,
    table_i,
    table_rows,
)
from lerobot_dinov3.study import settings


def add_arguments(parser) -> None:
    parser.add_argument("runs_dir", type=Path, metavar="RUNS_DIR", help="the --out of `lerobot-dinov3 grid`")
    parser.add_argument("--out", type=Path, help="where to write the report (default RUNS_DIR/report)")
    parser.add_argument(
        "--select",
        choices=SELECTIONS,
        default="last",
        help="checkpoint per cell: the last evaluated (default) or the best one",
    )
    parser.add_argument(
        "--last-k",
        type=int,
        default=LAST_K,
        metavar="K",
        help="Diffusion Policy's second aggregate: the mean over the last K evaluated checkpoints (default %(default)s)",
    )
    parser.add_argument("--no-plots", action="store_true", help="tables only")
    parser.add_argument(
        "--readme",
        type=Path,
        metavar="README",
        help="RUNS_DIR is a results archive (docs/results/<run>/run.json): write its current runs' table into "
        "README between its results markers (results_archive.py)",
    )
    parser.add_argument("--check", action="store_true", help="with --readme: only compare; exit 1 if it differs")


def write_report(
    runs_dir: Path, out: Path | None = None, select: str = "last", plots: bool = True, last_k: int = LAST_K
) -> Path:
    runs_dir = Path(runs_dir).resolve()
    if not runs_dir.is_dir():
        raise UserError(f"{runs_dir} is not a directory")
    if last_k < 1:
        raise UserError(f"--last-k must be a positive number of checkpoints, got {last_k}")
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
        from lerobot_dinov3.report.plots import plot_cell, plot_overview

        for key, runs in sorted(results.items()):
            for res in runs:
                if res.evals:  # a cell without results is shown by its state in the table and the overview
                    name = key if res.cell.seed is None else (*key, f"seed{res.cell.seed}")
                    plot_paths[name] = plot_cell(res, out / "plots" / f"{'_'.join(name)}.png")
        regimes = [r for r in settings.REGIMES if any(k[2] == r for k in results)]
        plot_paths["overview"] = plot_overview(table_rows(results), regimes, results, out / "plots" / "overview.png")
    rows = table_i(results, select)
    (out / "table_i.csv").write_text(csv_text(rows, TABLE_COLUMNS + PAPER_COLUMNS))
    (out / "cells.csv").write_text(csv_text(cell_rows(results, select), CELL_COLUMNS))
    seeds = seed_rows(results, last_k)
    (out / "seeds.csv").write_text(csv_text(seeds, SEED_COLUMNS))
    report = out / "report.md"
    report.write_text(markdown_report(runs_dir, out, results, rows, select, plot_paths, seeds, last_k))
    return report


def run(args) -> int:
    require_extra("study", "the study report", ("scipy",) if args.no_plots else ("scipy", "matplotlib"))
    if args.readme is not None:
        from lerobot_dinov3.report.results_archive import results_table, update_readme

        prefix = Path(os.path.relpath(args.runs_dir.resolve(), args.readme.resolve().parent)).as_posix() + "/"
        fresh = update_readme(args.readme, results_table(args.runs_dir, prefix), check=args.check)
        if not fresh:
            print(f"{args.readme}: its results table differs from {args.runs_dir}; run without --check", flush=True)
            return 1
        print(f"{args.readme}: results table {'matches' if args.check else 'written from'} {args.runs_dir}")
        if not args.check and not args.no_plots:
            from lerobot_dinov3.report.results_archive import plot_curves

            for path in plot_curves(args.runs_dir):
                print(f"curve: {path}")
        return 0
    report = write_report(args.runs_dir, args.out, args.select, plots=not args.no_plots, last_k=args.last_k)
    print(
        f"Report: {report} (tables: {report.parent / 'table_i.csv'}, {report.parent / 'cells.csv'}, "
        f"{report.parent / 'seeds.csv'}" + ("" if args.no_plots else f"; plots: {report.parent / 'plots'}") + ")"
    )
    return 0
