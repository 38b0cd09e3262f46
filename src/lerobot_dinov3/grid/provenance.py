"""provenance.json: what one of the grid's evaluations measured, beside the eval_info.json lerobot-eval writes.

eval_info.json holds outcomes only: its per-task metrics keep no seeds, and nothing in it names the sampler,
the checkpoint's step, the code or the machine. So before each lerobot-eval the grid writes, into the same
folder, what it is about to run, read from the command itself and from the checkpoint (`training_step.json`
for the step, the policy's `config.json` for the sampler, `train_config.json` for the training seed):

    split, seeds {first, last}, n_episodes, initial_states (seeds, or the dataset's stored states),
    sampler {noise_scheduler_type, num_inference_steps}, checkpoint_step, checkpoint, training_seed,
    code_revision, package_version, lerobot_version, device, machine {cpu, gpus}

It is written before the evaluation starts, so an eval folder with eval_info.json always has its
provenance; an interrupted evaluation's folder is deleted and redone, provenance included. The report
(results.py) reads it instead of assuming the protocol from the folder's name.

Plain `lerobot-eval --env.type=robomimic|pusht_dp` is not covered: LeRobot 0.6.1 hands a plugin env only
`create_envs(n_envs, use_async_envs)`; the seed, the episode count, the output folder and the policy stay in
`eval_main`'s local config, and eval_info.json is written after the envs are closed. Reaching them would
take walking the caller's stack frames or re-parsing sys.argv, both LeRobot internals with no contract.
"""

from __future__ import annotations

import functools
import json
import platform
import subprocess
import time
from pathlib import Path

from lerobot_dinov3.eval_results import PROVENANCE


def _flag(cmd: list[str], flag: str) -> str | None:
    """The value the last `{flag}=VALUE` of a command gives, as LeRobot's parser reads it; None if absent."""
    values = [arg.split("=", 1)[1] for arg in cmd if arg.startswith(f"{flag}=")]
    return values[-1] if values else None


def _json(path: Path) -> dict:
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError):
        return {}


@functools.cache
def code_revision() -> str:
    """`git describe` of this package's source where it is a tracked git checkout (an editable install),
    else the installed package's version: a wheel in a venv inside some other repository is not that
    repository's revision."""
    import lerobot_dinov3

    here = Path(lerobot_dinov3.__file__).resolve().parent
    try:
        tracked = subprocess.run(
            ["git", "-C", str(here), "ls-files", "--error-unmatch", "__init__.py"], capture_output=True, timeout=20
        )
        if tracked.returncode == 0:
            described = subprocess.run(
                ["git", "-C", str(here), "describe", "--always", "--dirty", "--tags"],
                capture_output=True,
                text=True,
                timeout=20,
            )
            if described.returncode == 0 and described.stdout.strip():
                return f"git {described.stdout.strip()}"
    except (OSError, subprocess.SubprocessError):
        pass
    return f"lerobot_dinov3 {_version('lerobot_policy_dinov3') or lerobot_dinov3.__version__}"


def _version(distribution: str) -> str | None:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version(distribution)
    except PackageNotFoundError:
        return None


def cpu_model() -> str:
    try:
        lines = Path("/proc/cpuinfo").read_text().splitlines()
    except OSError:
        lines = []
    models = [line.split(":", 1)[1].strip() for line in lines if line.startswith("model name")]
    return models[0] if models else platform.processor() or "unknown CPU"


def describe_machine() -> str:
    """One line naming the CPU and what it can do, for every figure this project reports (provenance.json,
    budget.json, the benchmarks' output)."""
    import torch

    from lerobot_dinov3.policy.precision import cpu_bf16

    return (
        f"{cpu_model()}, {torch.get_num_threads()} threads, {cpu_bf16().describe()}, torch {torch.__version__}, "
        f"python {platform.python_version()}"
    )


@functools.cache
def machine() -> dict:
    """The CPU (model, threads, bf16 support, torch and Python versions) and the GPUs of this machine: the
    grid runs its lerobot-eval commands here, on a cluster in the cell's own job."""
    import torch

    gpus = (
        [torch.cuda.get_device_name(i) for i in range(torch.cuda.device_count())] if torch.cuda.is_available() else []
    )
    return {"cpu": describe_machine(), "gpus": gpus}


def sampler(policy_config: dict, cmd: list[str]) -> dict:
    """The noise scheduler and its inference steps the evaluation runs: the checkpoint's, unless the command
    overrides them (`--eval-arg=--policy.num_inference_steps=10`). No inference steps means the training steps."""
    kind = _flag(cmd, "--policy.noise_scheduler_type") or policy_config.get("noise_scheduler_type")
    steps = _flag(cmd, "--policy.num_inference_steps") or policy_config.get("num_inference_steps")
    if steps in (None, "null", "None"):
        steps = policy_config.get("num_train_timesteps")
    return {"noise_scheduler_type": kind, "num_inference_steps": None if steps is None else int(steps)}


def eval_provenance(checkpoint: Path, split: str, cmd: list[str], init_states: int = 0) -> dict:
    """What the lerobot-eval command `cmd` on `checkpoint` measures. `init_states`: how many stored initial
    states the dataset at --env.init_states_path holds (episode seeded s starts from state s % n)."""
    from lerobot_dinov3 import __version__

    model = checkpoint / "pretrained_model"
    policy_config = _json(model / "config.json")
    step = _json(checkpoint / "training_state" / "training_step.json").get("step")
    start, n = int(_flag(cmd, "--seed") or 1000), int(_flag(cmd, "--eval.n_episodes") or 50)  # LeRobot's defaults
    states_path = _flag(cmd, "--env.init_states_path")
    initial = (
        {"kind": "seeds"}
        if states_path is None
        else {"kind": "dataset initial states", "path": states_path, "stored": init_states}
    )
    return {
        "split": split,
        "seeds": {"first": start, "last": start + n - 1},
        "n_episodes": n,
        "initial_states": initial,
        "sampler": sampler(policy_config, cmd),
        "checkpoint_step": None if step is None else int(step),
        "checkpoint": str(checkpoint),
        "training_seed": _json(model / "train_config.json").get("seed"),
        "env_type": _flag(cmd, "--env.type"),
        "device": _flag(cmd, "--policy.device") or policy_config.get("device"),
        "code_revision": code_revision(),
        "package_version": __version__,
        "lerobot_version": _version("lerobot"),
        "machine": machine(),
        "time": time.strftime("%Y-%m-%d %H:%M:%S"),
    }


def write_provenance(out: Path, provenance: dict) -> Path:
    from lerobot_dinov3.grid.cells import write_json_atomic

    path = out / PROVENANCE
    write_json_atomic(path, provenance)
    return path
