"""Test success against training compute, one line per recipe: `docs/results/budget_curve.csv` -> PNG.

Each CSV row is one evaluated checkpoint: recipe, steps, training minutes, successes, episodes, cpu. The
minutes are steps x the recipe's uncontended seconds per step on the CPU named in the row (the runs shared
their machine with other work at times, so wall-clock would overstate them). Success is drawn with its 95%
Wilson interval, and the 0.90 target as a dashed line.

    .venv/bin/python examples/plot_budget_curve.py docs/results/budget_curve.csv docs/results/budget_curve.png
"""

from __future__ import annotations

import csv
import sys
from pathlib import Path


def main(csv_path: Path, png_path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    from lerobot_dinov3.stats import wilson_interval

    rows = list(csv.DictReader(csv_path.open()))
    recipes: dict[str, list[dict]] = {}
    for row in rows:
        recipes.setdefault(row["recipe"], []).append(row)
    fig, ax = plt.subplots(figsize=(12, 6.5))
    # More recipes than the default cycle's 10 colours: one colour and marker each, so no two lines look alike.
    # tab20 lists its colours in dark/light pairs: the first 10 recipes take the dark ones, the next 10 the light.
    palette, markers = plt.get_cmap("tab20").colors, "osD^v<>Ph*X"
    colours = palette[0::2] + palette[1::2]
    for i, (recipe, points) in enumerate(recipes.items()):
        points.sort(key=lambda r: float(r["train_minutes"]))
        hours = [float(r["train_minutes"]) / 60 for r in points]
        rates = [int(r["successes"]) / int(r["episodes"]) for r in points]
        bounds = [wilson_interval(int(r["successes"]), int(r["episodes"])) for r in points]
        errors = [[rate - low for rate, (low, _) in zip(rates, bounds, strict=True)],
                  [high - rate for rate, (_, high) in zip(rates, bounds, strict=True)]]  # fmt: skip
        ax.errorbar(hours, rates, yerr=errors, marker=markers[i % len(markers)], color=colours[i % len(colours)],
                    capsize=3, label=recipe)  # fmt: skip
        for h, rate, r in zip(hours, rates, points, strict=True):
            ax.annotate(f"{r['steps']} steps", (h, rate), textcoords="offset points", xytext=(5, -12), fontsize=7)
    ax.axhline(0.9, color="gray", linestyle="--", linewidth=1, label="target 0.90")
    cpus = sorted({r["cpu"] for r in rows})
    ax.set_xlabel(f"training CPU-hours (2 cores; {'; '.join(cpus)})")
    ax.set_ylabel("test success (50 episodes, 95% Wilson)")
    ax.set_ylim(0, 1.05)
    ax.set_title("Lift from scratch: success against training compute")
    # Below the axes: with a dozen recipes, a legend inside covers points. No tight_layout: it would shrink the
    # axes to make room for a legend wider than they are; savefig's tight bounding box takes the legend in.
    ax.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.1), ncol=2)
    ax.grid(alpha=0.3)
    fig.savefig(png_path, dpi=120, bbox_inches="tight")
    print(f"wrote {png_path}")


if __name__ == "__main__":
    if len(sys.argv) != 3:
        sys.exit(f"usage: {sys.argv[0]} CSV PNG")
    main(Path(sys.argv[1]), Path(sys.argv[2]))
