"""PNG plots of success against training steps: one per cell, plus an overview of all cells.

Success rates are drawn with their 95% Wilson intervals (a 2/10 and a 20/100 are not the same evidence);
Push-T cells add the coverage score; the paper's Table I value is a dotted line per split; a cell trained
with several seeds draws one curve per seed in the overview. matplotlib's
Agg backend is selected explicitly, so plotting works on headless machines and in CI.
"""

from __future__ import annotations

from pathlib import Path

from lerobot_dinov3.report.paper_table import ARCHITECTURES, REGIME_LABELS, TASK_LABELS, paper_value
from lerobot_dinov3.report.results import CellResults, ci

SPLIT_COLORS = {"test": "tab:blue", "train": "tab:orange"}
SEED_MARKERS = ("o", "^", "s", "v", "D", "P")


def _pyplot():
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    return plt


def _title(res: CellResults) -> str:
    cell = res.cell
    return f"{TASK_LABELS[cell.task]} · {ARCHITECTURES[cell.encoder][0]} · {REGIME_LABELS[cell.regime]}"


def _draw(ax, runs: list[CellResults], splits: tuple[str, ...] = ("test", "train"), legend: bool = True) -> None:
    res = runs[0]
    pusht = res.cell.task == "pusht"
    for split in splits:
        color = SPLIT_COLORS[split]
        for i, run in enumerate(runs):  # seeds of a cell: one marker each
            suffix = f" seed {run.seed_label}" if len(runs) > 1 else ""
            _draw_run(ax, run, split, color, pusht, suffix, SEED_MARKERS[i % len(SEED_MARKERS)])
        paper = paper_value(res.cell.task, res.cell.encoder, split, res.cell.regime)
        if paper is not None:
            ax.axhline(paper, color=color, linestyle=":", linewidth=1, label=f"paper {split}")
    ax.set_ylim(-0.05, 1.05)
    ax.set_xlabel("training step")
    ax.set_ylabel("coverage / success" if pusht else "success rate")
    ax.grid(alpha=0.3)
    if not any(run.evals for run in runs):
        ax.text(0.5, 0.5, res.state.replace("_", " "), ha="center", va="center", transform=ax.transAxes)
    if legend:
        ax.legend(fontsize=7, loc="best")


def _draw_run(ax, res: CellResults, split: str, color: str, pusht: bool, suffix: str, marker: str) -> None:
    curve = res.curve(split)
    if not curve:
        return
    steps = [s for s, _ in curve]
    rates = [r.success_rate for _, r in curve]
    lows = [max(0.0, rate - ci(r)[0]) for (_, r), rate in zip(curve, rates, strict=True)]
    highs = [max(0.0, ci(r)[1] - rate) for (_, r), rate in zip(curve, rates, strict=True)]
    ax.errorbar(
        steps,
        rates,
        yerr=[lows, highs],
        color=color,
        marker=marker,
        capsize=3,
        label=f"{split}{suffix} success (95% CI)",
    )
    if pusht:
        ax.plot(
            steps,
            [r.avg_max_reward for _, r in curve],
            color=color,
            linestyle="--",
            marker=marker,
            mfc="none",
            label=f"{split}{suffix} coverage",
        )


def plot_cell(res: CellResults, path: Path) -> Path:
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(5, 3.4), dpi=110)
    _draw(ax, [res])
    ax.set_title(_title(res) + ("" if res.cell.seed is None else f" · seed {res.cell.seed}"), fontsize=10)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    plt.close(fig)
    return path


def plot_overview(rows: list[tuple[str, str]], regimes: list[str], results: dict, path: Path) -> Path:
    """One panel per cell: rows are (task, encoder), columns the regimes, as in Table I."""
    plt = _pyplot()
    fig, axes = plt.subplots(
        len(rows), len(regimes), figsize=(3.6 * len(regimes), 2.6 * len(rows)), dpi=100, squeeze=False, sharey=True
    )
    for i, (task, encoder) in enumerate(rows):
        for j, regime in enumerate(regimes):
            ax = axes[i][j]
            runs = results.get((task, encoder, regime))
            if not runs:
                ax.text(0.5, 0.5, "not run", ha="center", va="center", transform=ax.transAxes)
                ax.set_xticks([])
            else:
                _draw(ax, runs, legend=(i == 0 and j == 0))
            ax.set_title(f"{TASK_LABELS[task]} · {ARCHITECTURES[encoder][0]} · {REGIME_LABELS[regime]}", fontsize=8)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    plt.close(fig)
    return path
