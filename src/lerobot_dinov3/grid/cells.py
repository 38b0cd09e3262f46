"""A grid cell on disk: where its training, evaluations, logs and status live, shared by grid and report.

    RUNS_DIR/grid.json                               what the last `grid` call asked for (for the report)
    RUNS_DIR/<task>/<encoder>/<regime>/              a cell (with `grid --seeds`: one per seed, in seed<k>/)
        train/                                       lerobot-train --output_dir (checkpoints/<step>/...)
        eval/<split>_step_<N>/eval_info.json         lerobot-eval --output_dir (+ videos/)
        eval/<split>_step_<N>/provenance.json        what the grid evaluated: seeds, episodes, sampler, step, machine
        logs/train.log, logs/eval_<split>_step_<N>.log
        status.json                                  the cell's last state: pending / running / failed / weights_unavailable / done
        lock.json                                    held (flock) by the process running the cell (cell_lock.py)
        done.json                                    written last, when every evaluation has finished

The status is a file, not a guess from what exists, so a report can tell "weights unavailable" and
"failed" from "not run", and a re-run can trust that a cell with done.json is complete.
"""

from __future__ import annotations

import json
import re
import time
from dataclasses import dataclass
from pathlib import Path

DONE = "done"
PENDING = "pending"  # submitted as a cluster job, or requeued, and not started yet
RUNNING = "running"
FAILED = "failed"
WEIGHTS_UNAVAILABLE = "weights_unavailable"
NOT_RUN = "not_run"

GRID_MANIFEST = "grid.json"
_EVAL_DIR = re.compile(r"^(?P<split>[a-z]+)_step_(?P<step>\d+)$")
_SEED_DIR = re.compile(r"^seed\d+$")


def write_json_atomic(path: Path, data: dict) -> None:
    """A status or record as JSON, never half-written (atomic_output.atomic_write_text)."""
    from lerobot_dinov3.atomic_output import atomic_write_text

    atomic_write_text(path, json.dumps(data, indent=1, sort_keys=True) + "\n")


def _in_cell_dir(name: str) -> property:
    """A fixed file or folder of every cell directory, as a read-only property."""
    return property(lambda cell: cell.dir / name, doc=f"<cell dir>/{name}")


@dataclass(frozen=True)
class Cell:
    """One training run of a grid cell: the cell itself, or with `grid --seeds` one training seed of it."""

    runs_dir: Path
    task: str
    encoder: str
    regime: str
    seed: int | None = None  # --seeds: the lerobot-train --seed; None: the config's, in the cell's own dir

    @property
    def name(self) -> str:
        return f"{self.task}/{self.encoder}/{self.regime}" + ("" if self.seed is None else f"/seed{self.seed}")

    @property
    def key(self) -> tuple:
        """How grid.json lists it: (task, encoder, regime), with the seed after them for a seeded run."""
        return (self.task, self.encoder, self.regime) + (() if self.seed is None else (self.seed,))

    @property
    def dir(self) -> Path:
        base = self.runs_dir / self.task / self.encoder / self.regime
        return base if self.seed is None else base / f"seed{self.seed}"

    train_dir = _in_cell_dir("train")
    logs_dir = _in_cell_dir("logs")
    status_file = _in_cell_dir("status.json")
    done_file = _in_cell_dir("done.json")

    def eval_dir(self, split: str, step: int) -> Path:
        return self.dir / "eval" / f"{split}_step_{step:06d}"

    # ---- state -----------------------------------------------------------------------------------------

    def is_done(self) -> bool:
        return self.done_file.is_file()

    def status(self) -> dict:
        """{"status": ..., "message": ...}; done.json wins, a missing file means not run."""
        if self.done_file.is_file():
            return {"status": DONE, **json.loads(self.done_file.read_text())}
        if self.status_file.is_file():
            return json.loads(self.status_file.read_text())
        return {"status": NOT_RUN}

    def set_status(self, status: str, message: str = "", **extra) -> None:
        write_json_atomic(self.status_file, {"status": status, "message": message, "time": time.time(), **extra})

    def reopen(self, message: str) -> None:
        """A finished cell asked to train further: pending again. The status is written before done.json
        goes (done.json wins while it exists), so a kill in between leaves either the finished cell or the
        pending one, never a "done" without its summary."""
        self.set_status(PENDING, message)
        self.done_file.unlink()

    def mark_done(self, **summary) -> None:
        write_json_atomic(self.status_file, {"status": DONE, "message": "", "time": time.time()})
        write_json_atomic(self.done_file, {"time": time.time(), **summary})  # last: the cell is complete

    def checkpoints(self) -> dict[int, Path]:
        """Complete checkpoints by step.

        lerobot-train points `checkpoints/last` at a checkpoint only after writing all of it, so a
        checkpoint newer than `last` was being written when training was killed and is left out (as is
        any directory missing the files a resume and an evaluation read).
        """
        root = self.train_dir / "checkpoints"
        last = root / "last"
        if not last.is_symlink() or not last.resolve().is_dir() or not last.resolve().name.isdigit():
            return {}
        last_step = int(last.resolve().name)
        found = {}
        for path in root.iterdir():
            if path.is_symlink() or not path.name.isdigit() or int(path.name) > last_step:
                continue
            model = path / "pretrained_model"
            state = path / "training_state"
            if (
                all((model / f).is_file() for f in ("config.json", "model.safetensors", "train_config.json"))
                and (state / "training_step.json").is_file()
            ):
                found[int(path.name)] = path
        return dict(sorted(found.items()))

    def partial_checkpoints(self) -> list[Path]:
        """Checkpoint directories that `checkpoints()` does not count (left by a killed run)."""
        root = self.train_dir / "checkpoints"
        complete = set(self.checkpoints().values())
        if not root.is_dir():
            return []
        return sorted(p for p in root.iterdir() if p.name.isdigit() and not p.is_symlink() and p not in complete)

    def evals(self) -> dict[tuple[str, int], Path]:
        """Finished evaluations (eval_info.json present) by (split, step)."""
        found = {}
        root = self.dir / "eval"
        if root.is_dir():
            for path in sorted(root.iterdir()):
                match = _EVAL_DIR.match(path.name)
                if match and (path / "eval_info.json").is_file():
                    found[(match["split"], int(match["step"]))] = path
        return found


def cells_under(runs_dir: Path) -> list[Cell]:
    """Every cell directory under RUNS_DIR with a status: task/encoder/regime, and its seed<k>/ runs."""
    cells = []
    for status in sorted(runs_dir.glob("*/*/*/status.json")):
        regime_dir = status.parent
        cells.append(Cell(runs_dir, regime_dir.parent.parent.name, regime_dir.parent.name, regime_dir.name))
    for status in sorted(runs_dir.glob("*/*/*/seed*/status.json")):
        seed_dir = status.parent
        if _SEED_DIR.match(seed_dir.name):
            regime_dir = seed_dir.parent
            task, encoder = regime_dir.parent.parent.name, regime_dir.parent.name
            cells.append(Cell(runs_dir, task, encoder, regime_dir.name, int(seed_dir.name[len("seed") :])))
    return cells


def read_manifest(runs_dir: Path) -> dict:
    path = runs_dir / GRID_MANIFEST
    return json.loads(path.read_text()) if path.is_file() else {}
