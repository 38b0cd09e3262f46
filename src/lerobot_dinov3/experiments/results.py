"""A grid's measured results, gathered per cell from the `eval_info.json` files lerobot-eval wrote.

One number per (cell, split) goes into the table: by default the LAST evaluated checkpoint, because
picking the best of several checkpoints on the same rollouts overstates success (Diffusion Policy's
"max over checkpoints" does). `--select best` is there for comparing with numbers reported that way.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from lerobot_dinov3.eval_results import EvalResult, read_eval_info
from lerobot_dinov3.experiments import study
from lerobot_dinov3.experiments.cells import NOT_RUN, Cell, cells_under, read_manifest
from lerobot_dinov3.stats import wilson_interval

SELECTIONS = ("last", "best")


@dataclass
class CellResults:
    cell: Cell
    status: dict
    evals: dict[tuple[str, int], EvalResult] = field(default_factory=dict)

    @property
    def state(self) -> str:
        return self.status.get("status", NOT_RUN)

    def curve(self, split: str) -> list[tuple[int, EvalResult]]:
        return sorted((step, r) for (s, step), r in self.evals.items() if s == split)

    def selected(self, split: str, select: str = "last") -> tuple[int, EvalResult] | None:
        curve = self.curve(split)
        if not curve:
            return None
        if select == "best":
            return max(curve, key=lambda item: (item[1].success_rate, item[1].avg_max_reward, item[0]))
        return curve[-1]

    def videos(self, split: str, step: int) -> list[Path]:
        return sorted((self.cell.eval_dir(split, step)).rglob("*.mp4"))


def collect(runs_dir: Path) -> dict[tuple[str, str, str], CellResults]:
    """(task, encoder, regime) -> results, for every cell asked for (grid.json) or found on disk."""
    runs_dir = Path(runs_dir)
    keys = {tuple(k) for k in read_manifest(runs_dir).get("cells", [])}
    keys |= {(c.task, c.encoder, c.regime) for c in cells_under(runs_dir)}
    out = {}
    for task, encoder, regime in keys:
        if task not in study.TASKS or encoder not in study.ENCODERS or regime not in study.REGIMES:
            continue  # a stray directory, not a cell of the study's grid
        cell = Cell(runs_dir, task, encoder, regime)
        evals = {key: read_eval_info(path / "eval_info.json", cell.dir) for key, path in cell.evals().items()}
        out[(task, encoder, regime)] = CellResults(cell, cell.status(), evals)
    return out


def ci(result: EvalResult) -> tuple[float, float]:
    return wilson_interval(result.successes, result.n_episodes)
