"""The committed results (`docs/results/<run>/`) as the README's table, read from their files, never typed.

Each run folder keeps what its run measured (`eval_info.json` per seed set, logs, videos) and a `run.json` that says
what it was:

    {"task": "can", "encoder": "resnet18", "current": true, "steps": 3000,
     "command": "examples/reproduce.sh can OUT resnet18", "code": "a9394c2",
     "cpu": "AMD EPYC Zen 5 (AVX512-BF16), 2 cores, bf16 (precision=auto)",
     "wall_clock_min": {"all stages": 110.5, "training": 85.0},   # measured: read off the run's logs
     "estimated_min": {},                                          # anything not measured says so here
     "evaluations": [{"file": "eval_info.json", "seeds": "100000-100049"},
                     {"file": "eval_info_seed200000.json", "seeds": "200000-200049"}]}

`lerobot-dinov3 report docs/results --readme README.md` rewrites the README's block between the two markers from
the runs marked `current` (one row per task and encoder); `--check` only compares, and a test runs it, so the
README cannot drift from the files.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

from lerobot_dinov3.errors import UserError

RUN_FILE = "run.json"
BEGIN, END = "<!-- results:begin (lerobot-dinov3 report docs/results --readme README.md) -->", "<!-- results:end -->"
_TASK_ORDER = ("lift", "can", "square", "pusht")
_ENCODER_ORDER = ("resnet18", "dinov3_vits16")
_ENCODER_LABELS = {"resnet18": "ResNet-18", "dinov3_vits16": "DINOv3-S/16"}
_TASK_LABELS = {"lift": "Lift", "can": "Can", "square": "Square", "pusht": "Push-T"}


@dataclass
class Evaluation:
    seeds: str
    successes: int
    episodes: int
    coverage: float


@dataclass
class ArchivedRun:
    folder: Path
    meta: dict
    evaluations: list[Evaluation]

    @property
    def key(self) -> tuple[str, str]:
        return self.meta["task"], self.meta["encoder"]


def _require(meta: dict, path: Path, key: str, kind):
    if not isinstance(meta.get(key), kind):
        raise UserError(f"{path}: '{key}' must be a {kind.__name__ if isinstance(kind, type) else 'value'}")
    return meta[key]


def read_run(folder: Path) -> ArchivedRun:
    path = folder / RUN_FILE
    try:
        meta = json.loads(path.read_text())
    except (OSError, ValueError) as e:
        raise UserError(f"{path}: cannot read it as JSON ({e})") from None
    for key, kind in (("task", str), ("encoder", str), ("steps", int), ("cpu", str), ("command", str)):
        _require(meta, path, key, kind)
    if _require(meta, path, "wall_clock_min", dict) == {} and not meta.get("estimated_min"):
        raise UserError(f"{path}: 'wall_clock_min' is empty and nothing is marked 'estimated_min'")
    evaluations = []
    for item in _require(meta, path, "evaluations", list):
        file = folder / str(item.get("file", ""))
        try:
            overall = json.loads(file.read_text())["overall"]
            n = int(overall["n_episodes"])
            evaluations.append(
                Evaluation(
                    str(item["seeds"]),
                    round(float(overall["pc_success"]) / 100 * n),
                    n,
                    float(overall["avg_max_reward"]),
                )
            )
        except (OSError, ValueError, KeyError, TypeError) as e:
            raise UserError(f"{path}: evaluation {item!r}: cannot read its eval_info ({e})") from None
    if not evaluations:
        raise UserError(f"{path}: 'evaluations' lists no eval_info file")
    return ArchivedRun(folder, meta, evaluations)


def current_runs(results_dir: Path) -> list[ArchivedRun]:
    runs = [read_run(p.parent) for p in sorted(Path(results_dir).glob(f"*/{RUN_FILE}"))]
    current = [r for r in runs if r.meta.get("current")]
    keys = [r.key for r in current]
    doubled = sorted({k for k in keys if keys.count(k) > 1})
    if doubled:
        raise UserError(f"{results_dir}: more than one current run for {doubled}; mark the older ones current: false")
    order = {(t, e): i for i, (t, e) in enumerate((t, e) for t in _TASK_ORDER for e in _ENCODER_ORDER)}
    return sorted(current, key=lambda r: order.get(r.key, len(order)))


def _rate(ev: Evaluation, pusht: bool) -> str:
    from lerobot_dinov3.stats import wilson_interval

    low, high = wilson_interval(ev.successes, ev.episodes)
    text = f"{ev.successes / ev.episodes:.2f} [{low:.2f}, {high:.2f}] ({ev.successes}/{ev.episodes})"
    return text + (f", coverage {ev.coverage:.2f}" if pusht else "")


def _minutes(meta: dict) -> str:
    parts = [f"{what} {value:.0f} min" for what, value in meta.get("wall_clock_min", {}).items()]
    parts += [f"{what} ~{value:.0f} min (estimated)" for what, value in (meta.get("estimated_min") or {}).items()]
    return ", ".join(parts)


def results_table(results_dir: Path, link_prefix: str = "docs/results/") -> str:
    from lerobot_dinov3.report.paper_table import paper_value

    rows = [
        "| task | encoder, from scratch | steps | test success, seeds 100000.. [95% CI] | on other seeds | "
        "wall-clock | CPU | paper | run |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    runs = {run.key: run for run in current_runs(results_dir)}
    study_cells = [(t, e) for t in _TASK_ORDER for e in _ENCODER_ORDER]
    for task, encoder in study_cells + [key for key in runs if key not in study_cells]:
        run = runs.get((task, encoder))
        paper = paper_value(task, encoder, "test", "scratch")
        if run is None:
            rows.append(
                f"| {_TASK_LABELS[task]} | {_ENCODER_LABELS[encoder]} | | not run yet | | | | "
                f"{'-' if paper is None else f'{paper:.2f}'} | |"
            )
            continue
        pusht = task == "pusht"
        test, *others = run.evaluations
        rows.append(
            f"| {_TASK_LABELS.get(task, task)} | {_ENCODER_LABELS.get(encoder, encoder)} | {run.meta['steps']} | "
            f"**{_rate(test, pusht)}** | {'; '.join(f'{_rate(o, pusht)} ({o.seeds})' for o in others) or '-'} | "
            f"{_minutes(run.meta)} | {run.meta['cpu']} | {'-' if paper is None else f'{paper:.2f}'} | "
            f"[{run.folder.name}]({link_prefix}{run.folder.name}/) |"
        )
    return "\n".join(rows) + "\n"


def update_readme(readme: Path, table: str, check: bool) -> bool:
    """Put `table` between the README's markers; with `check`, only say whether it is there already."""
    text = readme.read_text()
    if BEGIN not in text or END not in text:
        raise UserError(f"{readme}: no results block; add the lines {BEGIN!r} and {END!r} where the table goes")
    head, rest = text.split(BEGIN, 1)
    _, tail = rest.split(END, 1)
    new = f"{head}{BEGIN}\n{table}{END}{tail}"
    if check:
        return new == text
    if new != text:
        from lerobot_dinov3.atomic_output import atomic_write_text

        atomic_write_text(readme, new)
    return True


# ---- success against training time, one plot per task and CPU kind ------------------------------------------

TARGETS = {("can", "resnet18"): 0.90, ("can", "dinov3_vits16"): 0.50, ("square", "resnet18"): 0.90,
           ("square", "dinov3_vits16"): 0.50, ("lift", "resnet18"): 0.90, ("lift", "dinov3_vits16"): 0.90,
           ("pusht", "resnet18"): 0.78, ("pusht", "dinov3_vits16"): 0.67}  # fmt: skip


def curve_points(run: ArchivedRun) -> list[tuple[float, int, Evaluation]]:
    """(training hours, step, evaluation) of each checkpoint the run's `curve` lists: its training minutes are
    wall-clock, read off when the checkpoint was written (the run's checkpoint_times.json)."""
    points = []
    for item in run.meta.get("curve", []):
        path = run.folder / RUN_FILE
        try:
            overall = json.loads((run.folder / item["file"]).read_text())["overall"]
            n = int(overall["n_episodes"])
            ev = Evaluation("", round(float(overall["pc_success"]) / 100 * n), n, float(overall["avg_max_reward"]))
            points.append((float(item["training_min"]) / 60, int(item["step"]), ev))
        except (OSError, ValueError, KeyError, TypeError) as e:
            raise UserError(f"{path}: curve point {item!r}: {e}") from None
    return sorted(points)


def plot_curves(results_dir: Path) -> list[Path]:
    """`curve_<task>_<cpu>.png`: test success (or Push-T coverage) against training wall-clock hours for the current
    runs of each task, one plot per CPU kind, with the target and the paper's value."""
    import re

    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    from lerobot_dinov3.report.paper_table import paper_value
    from lerobot_dinov3.stats import wilson_interval

    groups: dict[tuple[str, str], list[ArchivedRun]] = {}
    for run in current_runs(results_dir):
        if run.meta.get("curve"):
            groups.setdefault((run.meta["task"], run.meta["cpu"]), []).append(run)
    written = []
    for (task, cpu), runs in sorted(groups.items()):
        fig, ax = plt.subplots(figsize=(7, 4.2))
        for i, run in enumerate(runs):
            points = curve_points(run)
            hours = [h for h, _, _ in points]
            colour = f"C{i}"
            if task == "pusht":
                ax.plot(hours, [ev.coverage for *_, ev in points], marker="o", color=colour,
                        label=f"{_ENCODER_LABELS.get(run.key[1], run.key[1])} coverage")  # fmt: skip
            rates = [ev.successes / ev.episodes for *_, ev in points]
            bounds = [wilson_interval(ev.successes, ev.episodes) for *_, ev in points]
            ax.errorbar(hours, rates, yerr=[[r - lo for r, (lo, _) in zip(rates, bounds, strict=True)],
                                            [hi - r for r, (_, hi) in zip(rates, bounds, strict=True)]],
                        marker="s", capsize=3, color=colour, linestyle="--" if task == "pusht" else "-",
                        label=f"{_ENCODER_LABELS.get(run.key[1], run.key[1])} success")  # fmt: skip
            for h, step, ev in points:
                ax.annotate(f"{step}", (h, ev.successes / ev.episodes), textcoords="offset points", xytext=(4, -11),
                            fontsize=7)  # fmt: skip
            target = TARGETS.get(run.key)
            if target is not None:
                ax.axhline(target, color=colour, linestyle=":", linewidth=1, label=f"target {target:.2f}")
            paper = paper_value(task, run.key[1], "test", "scratch")
            if paper is not None:
                ax.plot([], [], " ", label=f"paper {paper:.2f} (10 rollouts, 100 epochs)")
        ax.set_xlabel("training wall-clock hours (2 cores)")
        ax.set_ylabel("test, 50 episodes (95% Wilson)")
        ax.set_ylim(0, 1.05)
        ax.set_xlim(left=0)
        ax.set_title(f"{_TASK_LABELS.get(task, task)} from scratch, CPU recipe: {cpu}", fontsize=9)
        ax.legend(fontsize=7, loc="lower right")
        ax.grid(alpha=0.3)
        slug = re.sub(r"[^a-z0-9]+", "_", cpu.split(";")[0].lower()).strip("_")
        path = Path(results_dir) / f"curve_{task}_{slug}.png"
        fig.tight_layout()
        fig.savefig(path, dpi=110)
        plt.close(fig)
        written.append(path)
    return written
