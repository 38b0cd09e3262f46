"""A grid's measured results, gathered per cell from the `eval_info.json` files lerobot-eval wrote (and the
grid's provenance.json beside each), one `CellResults` per training run: a cell has one, or with `grid
--seeds` one per seed.

One number per (cell, split) goes into Table I: by default the LAST evaluated checkpoint, because
picking the best of several checkpoints on the same rollouts overstates success (Diffusion Policy's
"max over checkpoints" does). `--select best` is there for comparing with numbers reported that way. Over
seeds, `summarize` and `over_seeds` give the final checkpoint beside Diffusion Policy's two aggregates: the
max over checkpoints and the mean of the last k (its Table 2: max / mean of the last 10).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from lerobot_dinov3.eval_results import EvalResult, read_eval_info
from lerobot_dinov3.grid.cells import NOT_RUN, Cell, cells_under, read_manifest
from lerobot_dinov3.stats import mean_and_sd, t_interval, wilson_interval
from lerobot_dinov3.study import settings

SELECTIONS = ("last", "best")
LAST_K = 10  # Diffusion Policy's "mean of the last 10 checkpoints"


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

    @property
    def seed_label(self) -> str:
        """The run's training seed: `--seeds`' own, or the config's as its evaluations recorded it."""
        if self.cell.seed is not None:
            return str(self.cell.seed)
        seeds = {(r.provenance or {}).get("training_seed") for r in self.evals.values()} - {None}
        return f"{seeds.pop()} (config)" if len(seeds) == 1 else "config's"


def collect(runs_dir: Path) -> dict[tuple[str, str, str], list[CellResults]]:
    """(task, encoder, regime) -> its runs (one per training seed), for every cell asked for (grid.json) or found
    on disk. A run that never started is left out where the cell has runs that did (an unseeded grid.json entry
    beside a `--seeds` grid of the same cell)."""
    runs_dir = Path(runs_dir)
    keys = {tuple(k) for k in read_manifest(runs_dir).get("cells", [])}
    keys |= {c.key for c in cells_under(runs_dir)}
    groups: dict[tuple[str, str, str], list[CellResults]] = {}
    for key in sorted(keys, key=lambda k: (k[:3], -1 if len(k) < 4 else k[3])):
        task, encoder, regime = key[:3]
        if task not in settings.TASKS or encoder not in settings.ENCODERS or regime not in settings.REGIMES:
            continue  # a stray directory, not a cell of the study's grid
        cell = Cell(runs_dir, *key)
        evals = {k: read_eval_info(path / "eval_info.json", cell.dir) for k, path in cell.evals().items()}
        groups.setdefault((task, encoder, regime), []).append(CellResults(cell, cell.status(), evals))
    for key, runs in groups.items():
        started = [run for run in runs if run.state != NOT_RUN or run.evals]
        groups[key] = started or runs[:1]
    return groups


def metrics(task: str) -> tuple[str, ...]:
    """What a cell's rows are measured in: the success rate, and on Push-T also the coverage score (Diffusion
    Policy's Push-T `mean_score`, the paper's Push-T metric)."""
    return ("success", "coverage") if settings.TASKS[task].env_type == "pusht_dp" else ("success",)


def value(result: EvalResult, metric: str) -> float:
    return result.success_rate if metric == "success" else result.avg_max_reward


@dataclass(frozen=True)
class RunSummary:
    """One run's curve for one split and metric: the final checkpoint, the max over checkpoints, and the mean
    of the last k evaluated checkpoints (fewer where fewer were evaluated)."""

    run: CellResults
    final_step: int
    final: EvalResult
    final_value: float
    max_value: float
    max_step: int
    last_k_value: float
    last_k_count: int


def summarize(run: CellResults, split: str, metric: str, last_k: int = LAST_K) -> RunSummary | None:
    curve = run.curve(split)
    if not curve:
        return None
    values = [(step, value(r, metric)) for step, r in curve]
    best_step, best = max(values, key=lambda item: (item[1], item[0]))
    tail = [v for _, v in values[-last_k:]]
    final_step, final = curve[-1]
    return RunSummary(run, final_step, final, values[-1][1], best, best_step, sum(tail) / len(tail), len(tail))


@dataclass(frozen=True)
class Spread:
    """A statistic over seeds: its mean, sample standard deviation and 95% interval (nan where undefined)."""

    mean: float
    sd: float
    low: float
    high: float
    interval: str  # how the interval was computed


def over_seeds(values: list[float]) -> Spread:
    """Mean, sd and Student-t interval over seeds (one value per seed), clipped to [0, 1]."""
    mean, sd = mean_and_sd(values)
    low, high = t_interval(values)
    clipped = (max(0.0, low), min(1.0, high)) if low == low else (low, high)  # nan: fewer than two seeds
    return Spread(mean, sd, *clipped, "t over seeds")


def final_over_seeds(summaries: list[RunSummary], metric: str) -> Spread:
    """The final checkpoint over seeds. For the success rate the interval is Wilson's on the episodes of all
    seeds pooled (rollout noise given these trained policies; it leaves out how much the seeds differ, which
    the sd shows); for coverage, a mean of per-episode scores, a t-interval over seeds."""
    values = [s.final_value for s in summaries]
    if metric != "success":
        return over_seeds(values)
    mean, sd = mean_and_sd(values)
    successes, n = sum(s.final.successes for s in summaries), sum(s.final.n_episodes for s in summaries)
    low, high = wilson_interval(successes, n)
    return Spread(mean, sd, low, high, f"Wilson, {successes}/{n} pooled")


def ci(result: EvalResult) -> tuple[float, float]:
    return wilson_interval(result.successes, result.n_episodes)
