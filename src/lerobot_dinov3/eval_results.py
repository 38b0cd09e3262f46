"""Reading the `eval_info.json` files that `lerobot-eval` writes, wherever they sit under a run directory, with
the `provenance.json` the grid writes beside each (its seeds, episodes, sampler, checkpoint step, code and
machine; grid/provenance.py), where there is one."""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

PROVENANCE = "provenance.json"  # written by the grid (grid/provenance.py) beside eval_info.json


@dataclass(frozen=True)
class EvalResult:
    name: str  # the eval directory's path relative to the run, e.g. "eval/test_step_000200"
    n_episodes: int
    successes: int
    avg_max_reward: float  # for Push-T: Diffusion Policy's coverage score
    path: Path
    provenance: dict | None = None  # provenance.json beside it; None for evaluations the grid did not run

    @property
    def seed_range(self) -> tuple[int, int] | None:
        """(first, last) episode seed, from the provenance; None without one (the protocol is then assumed)."""
        seeds = (self.provenance or {}).get("seeds") or {}
        return (int(seeds["first"]), int(seeds["last"])) if "first" in seeds and "last" in seeds else None

    @property
    def success_rate(self) -> float:
        return self.successes / self.n_episodes if self.n_episodes else float("nan")


def read_eval_info(path: Path, run_dir: Path) -> EvalResult:
    overall = json.loads(path.read_text())["overall"]
    n = int(overall["n_episodes"])
    provenance = path.with_name(PROVENANCE)
    return EvalResult(
        name=path.parent.relative_to(run_dir).as_posix(),
        n_episodes=n,
        successes=round(float(overall["pc_success"]) / 100 * n),
        avg_max_reward=float(overall["avg_max_reward"]),
        path=path,
        provenance=json.loads(provenance.read_text()) if provenance.is_file() else None,
    )


def find_eval_results(run_dir: str | Path) -> list[EvalResult]:
    run_dir = Path(run_dir)
    return [read_eval_info(p, run_dir) for p in sorted(run_dir.rglob("eval_info.json"))]
