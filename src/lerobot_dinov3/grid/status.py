"""`lerobot-dinov3 grid --status RUNS_DIR`: where every cell stands, read from the run directory.

The directory usually says enough: a held cell lock names the process (and job) running the cell, done.json
marks a finished one, status.json a failed one with its reason and log. Only a cell that was submitted and has
not started (status `pending`, no lock) needs the cluster: its SLURM state is asked from sacct when sacct is
there, and said to be unknown otherwise.
"""

from __future__ import annotations

from pathlib import Path

from lerobot_dinov3.errors import UserError
from lerobot_dinov3.grid.cell_lock import describe_holder, holder
from lerobot_dinov3.grid.cells import (
    DONE,
    FAILED,
    PENDING,
    RUNNING,
    WEIGHTS_UNAVAILABLE,
    Cell,
    cells_under,
    read_manifest,
)


def cell_state(cell: Cell, jobs: dict) -> tuple[str, str]:
    """(state, detail) of one cell."""
    from lerobot_dinov3.eval_results import find_eval_results

    checkpoints = cell.checkpoints()
    last = f"last checkpoint: step {max(checkpoints)}" if checkpoints else "no checkpoint yet"
    status = cell.status()
    running = holder(cell.dir)
    if running is not None:
        return "running", f"{describe_holder(running)}; {status.get('message', '')}; {last}"
    state = status["status"]
    if state == DONE:
        finished = [r for r in find_eval_results(cell.dir) if r.name.startswith("eval/test_step_")]
        result = ""
        if finished:
            final = max(finished, key=lambda r: r.name)
            result = f"; test success {final.successes}/{final.n_episodes} at step {int(final.name.rsplit('_', 1)[1])}"
        return "done", f"{status.get('steps', '?')} steps{result}"
    if state in (FAILED, WEIGHTS_UNAVAILABLE):
        return state, status.get("message", "")
    if state == PENDING:
        job = jobs.get(cell.name, {})
        job_id = status.get("job_id") or job.get("job_id")
        detail = status.get("message", "")
        if job.get("launcher", status.get("launcher")) == "slurm" and job_id:
            from lerobot_dinov3.grid.jobs import slurm_state

            detail += f"; SLURM state: {slurm_state(cell.runs_dir, job_id)}"
        return "pending", f"{detail}; {last}"
    if state == RUNNING:
        return "interrupted", (
            f"its runner is gone (was: {status.get('message', '')}); {last}; run the grid command again to resume"
        )
    return "not run", ""


def print_status(runs_dir: Path) -> int:
    from lerobot_dinov3.grid.jobs import read_jobs

    if not runs_dir.is_dir():
        raise UserError(f"{runs_dir} does not exist; pass the RUNS_DIR of a grid (its --out)")
    manifest = read_manifest(runs_dir)
    cells = {Cell(runs_dir, *key) for key in manifest.get("cells", [])} | set(cells_under(runs_dir))
    if not cells:
        raise UserError(f"{runs_dir} holds no grid cells (no grid.json, no <task>/<encoder>/<regime>/status.json)")
    jobs = read_jobs(runs_dir)
    rows = [(cell.name, *cell_state(cell, jobs)) for cell in sorted(cells, key=lambda c: c.name)]
    width = max(len(name) for name, _, _ in rows)
    counts: dict[str, int] = {}
    for name, state, detail in rows:
        counts[state] = counts.get(state, 0) + 1
        print(f"{name:<{width}}  {state:<19s} {detail}".rstrip())
    print(f"\n{len(rows)} cells: " + ", ".join(f"{n} {state}" for state, n in sorted(counts.items())))
    return 0
