"""Reading the `eval_info.json` files that `lerobot-eval` writes, wherever they sit under a run directory."""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path


@dataclass(frozen=True)
class EvalResult:
    name: str  # the eval directory's path relative to the run, e.g. "eval/test_step_000200"
    n_episodes: int
    successes: int
    avg_max_reward: float  # for Push-T: Diffusion Policy's coverage score
    path: Path

    @property
    def success_rate(self) -> float:
        return self.successes / self.n_episodes if self.n_episodes else float("nan")


def read_eval_info(path: Path, run_dir: Path) -> EvalResult:
    overall = json.loads(path.read_text())["overall"]
    n = int(overall["n_episodes"])
    return EvalResult(
        name=path.parent.relative_to(run_dir).as_posix(),
        n_episodes=n,
        successes=round(float(overall["pc_success"]) / 100 * n),
        avg_max_reward=float(overall["avg_max_reward"]),
        path=path,
    )


def find_eval_results(run_dir: str | Path) -> list[EvalResult]:
    run_dir = Path(run_dir)
    return [read_eval_info(p, run_dir) for p in sorted(run_dir.rglob("eval_info.json"))]
