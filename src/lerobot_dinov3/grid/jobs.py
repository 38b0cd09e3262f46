"""`grid --launcher slurm|submitit-local`: every cell is one submitit job, resumable across preemption.

A job runs on its node exactly what `--launcher local` runs for a cell: it plans the grid again from the
same arguments (so datasets are checked where they are read) and runs that one cell, training and then its
evaluations, under the cell's lock (cell_lock.py), so a cell never has two runners.

Preemption and time limits go through submitit's checkpointing hook. SLURM (or submitit's local
controller) sends SIGUSR2 `--signal-delay-s` before the limit, or on preemption; submitit calls
`CellJob.checkpoint`, which records the interruption in the cell's status and hands back a fresh
`CellJob` for the same cell; submitit requeues it and exits, which terminates the running lerobot-train.
The requeued job resumes from the cell's last complete checkpoint (runner.resume_point) and skips
finished evaluations, so nothing is lost beyond the steps since the last checkpoint.

`slurm` submits and returns (`--wait` to wait); `submitit-local` runs the jobs as concurrent processes on
this machine through submitit's local executor (a multi-GPU workstation, or trying the SLURM path without a
cluster) and always waits. submitit's own files (the pickled job, the sbatch script, the job's stdout and
stderr) are under RUNS_DIR/.submitit/<job id>/ (local jobs: .submitit/local/); `RUNS_DIR/jobs.json` maps each
cell to its latest job.
"""

from __future__ import annotations

import json
import time
from pathlib import Path

from lerobot_dinov3.cli_args import add_repeatable
from lerobot_dinov3.grid.cell_lock import describe_holder, holder
from lerobot_dinov3.grid.cells import FAILED, PENDING, Cell, write_json_atomic
from lerobot_dinov3.grid.config import LAUNCHERS, GridConfig, JobsConfig
from lerobot_dinov3.grid.runner import wants_more_steps

JOBS_FILE = "jobs.json"
SUBMITIT_DIR = ".submitit"


def add_arguments(parser) -> None:
    group = parser.add_argument_group("cluster (--launcher slurm / submitit-local)")
    group.add_argument(
        "--launcher",
        choices=LAUNCHERS,
        default=JobsConfig.launcher,
        help="local: cells one after another in this process (default); slurm: one SLURM job per "
        "cell through submitit; submitit-local: one concurrent local job per cell",
    )
    group.add_argument("--partition", help="SLURM partition (sbatch --partition)")
    group.add_argument("--gpus-per-cell", type=int, help="GPUs per job (default: --processes, or 0 with --device cpu)")
    group.add_argument(
        "--cpus-per-cell", type=int, default=JobsConfig.cpus_per_cell, help="CPUs per job (default %(default)s)"
    )
    group.add_argument(
        "--mem-gb", type=int, default=JobsConfig.mem_gb, help="memory per job in GB (default %(default)s)"
    )
    group.add_argument(
        "--time-min",
        type=int,
        default=JobsConfig.time_min,
        help="time limit per job in minutes; a cell that needs longer is requeued and resumes (default %(default)s)",
    )
    group.add_argument(
        "--signal-delay-s",
        type=int,
        default=JobsConfig.signal_delay_s,
        help="seconds before the time limit at which the job is told to stop and requeue (default %(default)s)",
    )
    group.add_argument(
        "--max-requeues",
        type=int,
        default=JobsConfig.max_requeues,
        help="how many times a cell may hit the time limit and be requeued (default %(default)s; "
        "preemptions do not count)",
    )
    add_repeatable(
        group,
        "--sbatch",
        "KEY=VALUE",
        "extra sbatch option without the dashes, e.g. --sbatch account=robots --sbatch qos=high",
    )
    add_repeatable(group, "--job-setup", "CMD", "shell line run in the job before the cell, e.g. 'module load cuda'")
    group.add_argument("--wait", action="store_true", help="slurm: wait for every job and print the summary")


def executor_parameters(config: GridConfig) -> dict:
    jobs = config.jobs
    gpus = jobs.gpus_per_cell
    if gpus is None:
        gpus = 0 if (config.device or "").startswith("cpu") else config.processes
    params = {
        "timeout_min": jobs.time_min,
        "nodes": 1,
        "tasks_per_node": 1,
        "cpus_per_task": jobs.cpus_per_cell,
        "mem_gb": jobs.mem_gb,
        "gpus_per_node": gpus,
        "slurm_signal_delay_s": jobs.signal_delay_s,
    }
    if jobs.partition:
        params["slurm_partition"] = jobs.partition
    if jobs.sbatch:
        params["slurm_additional_parameters"] = dict(jobs.sbatch)
    if jobs.job_setup:
        params["slurm_setup"] = list(jobs.job_setup)
        params["local_setup"] = list(jobs.job_setup)
    return params


def make_executor(plan):
    import submitit

    jobs = plan.config.jobs
    cluster = "slurm" if jobs.launcher == "slurm" else "local"
    executor = submitit.AutoExecutor(
        folder=job_folder(plan.runs_dir, jobs.launcher),
        cluster=cluster,
        **{f"{cluster}_max_num_timeout": jobs.max_requeues},
    )
    executor.update_parameters(**executor_parameters(plan.config))
    return executor


def job_folder(runs_dir: Path, launcher: str) -> Path:
    """Where submitit keeps a job's files. SLURM: one directory per job (`%j`, which sbatch expands). Local
    jobs share one directory (their files are prefixed by the job id): submitit's local controller opens its
    log files before the per-job directory it would create exists."""
    return runs_dir / SUBMITIT_DIR / ("%j" if launcher == "slurm" else "local")


class CellJob:
    """What a job runs (pickled by submitit): one cell of the grid `config` describes."""

    def __init__(self, config: GridConfig, cell_name: str):
        self.config, self.cell_name = config, cell_name

    def __call__(self) -> str:
        import submitit

        from lerobot_dinov3.grid.plan import find_scripts, make_plan
        from lerobot_dinov3.grid.runner import run_locked_cell

        plan = make_plan(self.config)
        plan.scripts = find_scripts(self.config)
        cell = next(c for c in plan.cells if c.name == self.cell_name)
        job_id = submitit.JobEnvironment().job_id
        outcome = run_locked_cell(plan, cell, launcher=self.config.jobs.launcher, job_id=job_id)
        if outcome == FAILED:
            raise RuntimeError(f"{cell.name}: {cell.status().get('message', 'failed')}")
        return outcome

    def checkpoint(self, *args, **kwargs):
        """Preempted or at the time limit: note it, and requeue the same cell (it resumes from disk)."""
        import submitit

        from lerobot_dinov3.grid.plan import make_plan

        cell = next(c for c in make_plan(self.config).cells if c.name == self.cell_name)
        if not cell.is_done():
            job_id = submitit.JobEnvironment().job_id
            cell.set_status(
                PENDING,
                f"job {job_id} preempted or at its time limit; requeued, resumes from the last checkpoint",
                job_id=job_id,
                launcher=self.config.jobs.launcher,
            )
        return submitit.helpers.DelayedSubmission(CellJob(self.config, self.cell_name))


def read_jobs(runs_dir: Path) -> dict:
    path = runs_dir / JOBS_FILE
    return json.loads(path.read_text()) if path.is_file() else {}


def submit(plan, say) -> dict[str, object]:
    """Submit one job per cell that is neither done nor being run. Returns {cell name: submitit job}."""
    launcher = plan.config.jobs.launcher
    executor = make_executor(plan)
    jobs_record = read_jobs(plan.runs_dir)
    jobs = {}
    for cell in plan.cells:
        if cell.is_done() and not wants_more_steps(plan, cell):
            say(f"{cell.name}: done, skipped")
            continue
        running = holder(cell.dir)
        if running is not None:
            say(f"{cell.name}: being run by {describe_holder(running)}, skipped")
            continue
        previous = jobs_record.get(cell.name)
        if previous and launcher == "slurm" and cell.status().get("status") == PENDING:
            state = slurm_state(plan.runs_dir, previous["job_id"])
            if state in ("PENDING", "REQUEUED", "RUNNING", "CONFIGURING", "RESIZING", "SUSPENDED"):
                say(f"{cell.name}: job {previous['job_id']} is {state.lower()}, not submitted again")
                continue
        executor.update_parameters(name=job_name(cell))
        job = executor.submit(CellJob(plan.config, cell.name))
        cell.dir.mkdir(parents=True, exist_ok=True)
        cell.set_status(PENDING, f"submitted as job {job.job_id}", job_id=job.job_id, launcher=launcher)
        folder = str(job_folder(plan.runs_dir, launcher)).replace("%j", job.job_id)
        jobs_record[cell.name] = {
            "job_id": job.job_id,
            "launcher": launcher,
            "submitted": time.time(),
            "folder": folder,
        }
        write_json_atomic(plan.runs_dir / JOBS_FILE, jobs_record)
        say(f"{cell.name}: submitted as job {job.job_id}")
        jobs[cell.name] = job
    return jobs


def wait(jobs: dict[str, object], progress, cancel_on_interrupt: bool) -> None:
    """Until every job has finished (requeues included); the progress bar counts finished cells. Interrupted
    (Ctrl-C, SIGTERM), local jobs are cancelled with it, since they are this machine's processes; SLURM jobs
    go on (`scancel` is the user's call) and `--status` follows them."""
    pending = dict(jobs)
    try:
        while pending:
            for name, job in list(pending.items()):
                if job.done():
                    del pending[name]
                    progress.advance()
            if pending:
                progress.note(f"{len(pending)} job(s) running")
                time.sleep(2.0)
    except KeyboardInterrupt:
        if cancel_on_interrupt:
            for job in pending.values():
                job.cancel(check=False)
        raise


def slurm_state(runs_dir: Path, job_id: str) -> str:
    """The job's state as SLURM reports it (sacct), or 'UNKNOWN' where SLURM cannot be asked."""
    import shutil

    if shutil.which("sacct") is None:
        return "UNKNOWN"
    import submitit

    try:
        return submitit.SlurmJob(folder=job_folder(runs_dir, "slurm"), job_id=job_id).state
    except Exception:  # sacct failing is "cannot tell", not an error of the grid
        return "UNKNOWN"


def sbatch_script(plan) -> str:
    """The sbatch file submitit would write for the first cell's job (for --dry-run; no cluster needed)."""
    import submitit

    class OfflineSlurmExecutor(submitit.SlurmExecutor):
        @classmethod
        def affinity(cls) -> int:
            return 2  # writing the script needs no srun; only submitting does

    executor = OfflineSlurmExecutor(
        folder=job_folder(plan.runs_dir, "slurm"), max_num_timeout=plan.config.jobs.max_requeues
    )
    params = executor_parameters(plan.config)
    generic = {k: v for k, v in params.items() if not k.startswith(("slurm_", "local_"))}
    specific = {k[len("slurm_") :]: v for k, v in params.items() if k.startswith("slurm_")}
    converted = executor._convert_parameters({**generic, "name": job_name(plan.cells[0])})
    executor._internal_update_parameters(**{**converted, **specific})
    return executor._make_submission_file_text(executor._submitit_command_str, "<uid>")


def job_name(cell: Cell) -> str:
    return f"lerobot-dinov3:{cell.name}"
