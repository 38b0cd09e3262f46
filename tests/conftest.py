"""Shared fixtures: tiny pretrained encoders saved the way users get them, and a tiny robomimic-shaped dataset.

Nothing here touches the network: the "pretrained" encoders are random models written to a temp
directory and loaded back through the same `from_pretrained` path a Hub id takes.
"""

from __future__ import annotations

import atexit
import os
import shutil
import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np
import pytest

from lerobot_dinov3.datasets.writer import thread_scheduling_policy

os.environ.setdefault("HF_HUB_OFFLINE", "1")
os.environ.setdefault("MUJOCO_GL", "egl")
os.environ.setdefault("PYOPENGL_PLATFORM", "egl")
# The Hub and datasets caches of this process and every script it starts live in a directory of its own,
# removed at exit: the tests neither read the user's cache (real DINOv3 weights cached there would load
# where a test expects the offline failure) nor leave downloads and parquet caches in it. Set here, before
# anything imports huggingface_hub or datasets, which read it once at import.
_HF_HOME = tempfile.mkdtemp(prefix="lerobot_dinov3_tests_hf_")
os.environ["HF_HOME"] = _HF_HOME
atexit.register(shutil.rmtree, _HF_HOME, ignore_errors=True)
# Under `make test`'s parallel workers, each process (and every console script it starts) gets its share of
# the cores: two torch processes each running a thread per core on 2 cores spin against each other and
# can slow a 2-step training from seconds to many minutes.
_WORKERS = int(os.environ.get("PYTEST_XDIST_WORKER_COUNT", "1"))
if _WORKERS > 1:
    _THREADS = str(max(1, (os.cpu_count() or 1) // _WORKERS))
    for _name in ("OMP_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ.setdefault(_name, _THREADS)

REPO = Path(__file__).resolve().parents[1]
BIN = Path(os.environ.get("VIRTUAL_ENV", REPO / ".venv")) / "bin"


def pytest_collection_modifyitems(config, items):
    """Files with slow tests first, the rest after them in their usual order. `make test` deals whole files
    to its workers in this order (--dist loadfile --no-loadscope-reorder): long files start early and the
    many quick ones fill in around them, so that no long file is left to run alone at the end."""
    slow_files = {item.path for item in items if item.get_closest_marker("slow")}
    items.sort(key=lambda item: item.path not in slow_files)


# This process's scheduling policy as it started, before any test or fixture ran.
START_POLICY = thread_scheduling_policy()


@pytest.fixture(autouse=True)
def _keeps_the_scheduling_policy():
    """After every test (and the fixtures it set up) this process still has the scheduling policy it
    started with. LeRobot's AV1 encoder raises the thread that encodes to real-time priority (SCHED_FIFO 99)
    when run as root (test_upstream_internals.py), and every process this worker starts afterwards would
    inherit it: a training run's busy-waiting launcher at that priority starved the processes it waited
    for, and a test file stalled for good on one core. This is also what tests the converter's fix
    (datasets/writer.py): run as root, every test that converts to video in this process fails without it."""
    yield
    now = thread_scheduling_policy()
    if now != START_POLICY:  # put back, so that only the test that changed it fails
        os.sched_setscheduler(0, START_POLICY[0], os.sched_param(START_POLICY[1]))
    assert now == START_POLICY, f"this process's scheduling policy is {now}, not {START_POLICY} as it started"


def lerobot_script(name: str) -> str:
    """Path of a real console script (lerobot-train, lerobot-eval, accelerate) in this venv."""
    path = BIN / name
    if not path.exists():
        found = shutil.which(name)
        assert found, f"console script {name} not found"
        return found
    return str(path)


def subprocess_env(**extra: str) -> dict[str, str]:
    env = dict(os.environ)
    env.update(HF_HUB_OFFLINE="1", TOKENIZERS_PARALLELISM="false", WANDB_MODE="disabled", PYTHONUNBUFFERED="1")
    env.update(extra)
    return env


def train_hooks_env(
    hold: Path | None = None, hold_under: Path | None = None, hang_at_exit_under: Path | None = None
) -> dict[str, str]:
    """`subprocess_env` extras that install tests/train_hooks/ in every lerobot-train started under them:
    `hold`: training stops after its first checkpoint (under `hold_under`, where given) until it is killed, and
    writes that checkpoint's path to `hold`; `hang_at_exit_under`: a run with its output there never exits."""
    path = os.pathsep.join(p for p in (str(REPO / "tests" / "train_hooks"), os.environ.get("PYTHONPATH")) if p)
    env = {"PYTHONPATH": path}
    if hold is not None:
        env["LEROBOT_DINOV3_TEST_HOLD"] = str(hold)
    if hold_under is not None:
        env["LEROBOT_DINOV3_TEST_HOLD_UNDER"] = str(hold_under)
    if hang_at_exit_under is not None:
        env["LEROBOT_DINOV3_TEST_HANG_AT_EXIT_UNDER"] = str(hang_at_exit_under)
    return env


def run_concurrently(commands: dict[str, list[str]], logs: Path, timeout: float, **popen) -> dict[str, tuple[int, str]]:
    """Start every command at once, each writing stdout and stderr to `logs/<name>.log`, and wait for all
    within one shared deadline (a command still running then is killed). Returns name -> (returncode, log).
    Console scripts spend much of their time importing and building simulators, so on 2 cores several
    together finish well before the same ones in a row."""
    procs = {}
    try:
        for name, cmd in commands.items():
            with open(logs / f"{name}.log", "w") as log:  # the child keeps its own descriptor
                procs[name] = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT, env=subprocess_env(), **popen)
        deadline = time.monotonic() + timeout
        for proc in procs.values():
            try:
                proc.wait(timeout=max(1.0, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                pass
    finally:
        for proc in procs.values():
            if proc.poll() is None:
                proc.kill()
                proc.wait()
    return {name: (proc.returncode, (logs / f"{name}.log").read_text()) for name, proc in procs.items()}


@pytest.fixture(scope="session")
def tiny_dinov3_dir(tmp_path_factory) -> Path:
    import torch
    from transformers import DINOv3ViTConfig, DINOv3ViTModel

    path = tmp_path_factory.mktemp("encoders") / "tiny-dinov3"
    config = DINOv3ViTConfig(
        hidden_size=32, intermediate_size=64, num_hidden_layers=3, num_attention_heads=2, num_register_tokens=4
    )
    torch.manual_seed(0)  # the same weights whichever test asks first
    DINOv3ViTModel(config).save_pretrained(path)
    return path


@pytest.fixture(scope="session")
def tiny_resnet_dir(tmp_path_factory) -> Path:
    import torch
    import torchvision
    from safetensors.torch import save_file

    path = tmp_path_factory.mktemp("encoders") / "resnet18-random"
    path.mkdir()
    torch.manual_seed(0)
    model = torchvision.models.resnet18()
    save_file(model.state_dict(), path / "model.safetensors")
    return path


@pytest.fixture(scope="session")
def pretrained_dirs(tiny_dinov3_dir, tiny_resnet_dir) -> dict[str, Path]:
    return {"dinov3_vits16": tiny_dinov3_dir, "resnet18": tiny_resnet_dir}


def make_robomimic_like_dataset(root: Path, episodes: int = 2, frames: int = 24, action_dim: int = 10) -> Path:
    """Two 84x84 cameras + 9-d state + `action_dim` action at 20 fps, like a converted robomimic dataset."""
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    from lerobot_dinov3.features import ROBOMIMIC_CAMERAS, ROBOMIMIC_FPS, robomimic_features

    features = robomimic_features("abs" if action_dim == 10 else "delta")
    for key in ROBOMIMIC_CAMERAS.values():
        features[key] = {**features[key], "dtype": "image"}
    dataset = LeRobotDataset.create("test/tiny_robomimic", fps=ROBOMIMIC_FPS, features=features, root=root,
                                    use_videos=False)  # fmt: skip
    rng = np.random.default_rng(0)
    for _ in range(episodes):
        for t in range(frames):
            frame = {key: rng.integers(0, 256, (84, 84, 3), dtype=np.uint8) for key in ROBOMIMIC_CAMERAS.values()}
            frame["observation.state"] = rng.normal(size=9).astype(np.float32)
            frame["action"] = np.full(action_dim, t / frames, dtype=np.float32)
            frame["task"] = "lift the cube"
            dataset.add_frame(frame)
        dataset.save_episode()
    dataset.finalize()
    return root


@pytest.fixture(scope="session")
def tiny_dataset(tmp_path_factory) -> Path:
    return make_robomimic_like_dataset(tmp_path_factory.mktemp("data") / "tiny_robomimic")


@pytest.fixture(scope="session")
def real_lift_dataset(tmp_path_factory) -> Path:
    """The tiny dataset with real robosuite Lift initial states (what the converter stores)."""
    from lerobot_dinov3.envs.init_states import save_init_states
    from lerobot_dinov3.envs.robomimic_env import RobomimicEnv

    root = make_robomimic_like_dataset(tmp_path_factory.mktemp("grid_e2e_data") / "lift_tiny", episodes=2, frames=24)
    env = RobomimicEnv(task="lift", action_mode="abs")
    states = {}
    for episode in range(2):
        env.reset(seed=episode)
        states[episode] = env.get_state()
    env.close()
    save_init_states(root, states)
    return root
