"""`make demo`: the whole pipeline at small scale, with the same commands a user runs at full scale.

    scripted Lift demos (robomimic hdf5) -> LeRobotDataset (abs actions) -> lerobot-train diffusion_dinov3
    (ResNet-18, scratch) -> lerobot-eval test + train rows -> Table I-style report + plots -> push to a
    local Hub-compatible registry -> reload the pushed policy with from_pretrained

The budget (demos, steps, rollouts) is deliberately tiny so that it runs in under 12 minutes on 2 CPU cores
of either kind we use (AVX2-only in fp32, or AMX in bf16: the precision follows the machine); the numbers
it produces are real but say nothing about what the study's budgets reach (examples/reproduce_lift.sh is
the recipe that solves Lift). Re-running reuses
what is already there (the grid skips finished cells); `make demo DEMO_ARGS=--fresh` starts over.
Everything lands under outputs/demo/.
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
BIN = Path(sys.executable).parent


def run(step: str, *cmd: str, env: dict | None = None) -> None:
    print(f"\n=== {step}\n$ {' '.join(cmd)}", flush=True)
    start = time.perf_counter()
    subprocess.run(cmd, check=True, env=env)
    print(f"--- {step}: {time.perf_counter() - start:.0f} s", flush=True)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=REPO / "outputs" / "demo")
    parser.add_argument("--demos", type=int, default=12)
    parser.add_argument("--steps", type=int, default=60)
    parser.add_argument("--episodes", type=int, default=2, help="test rollouts, and as many train rollouts")
    parser.add_argument("--fresh", action="store_true", help="delete outputs/demo first")
    args = parser.parse_args()
    out: Path = args.out
    if args.fresh and out.exists():
        shutil.rmtree(out)
    out.mkdir(parents=True, exist_ok=True)
    os.environ.setdefault("MUJOCO_GL", "egl")
    os.environ.setdefault("PYOPENGL_PLATFORM", "egl")
    cli = str(BIN / "lerobot-dinov3")
    started = time.perf_counter()

    demos = out / "lift_demos.hdf5"
    if not demos.exists():
        run("1/6 scripted expert demos", cli, "generate", "robomimic", "--task", "lift",
            "--num-demos", str(args.demos), "--workers", "2", "--seed", "0", "--out", str(demos))  # fmt: skip
    dataset = out / "datasets" / "lift"
    if not dataset.exists():
        run("2/6 convert to a LeRobotDataset (absolute actions, as the study)", cli, "convert", "robomimic",
            str(demos), "--root", str(dataset), "--repo-id", "demo/lift", "--action-space", "abs")  # fmt: skip

    runs = out / "runs"
    run("3-4/6 train + evaluate one grid cell (lerobot-train, lerobot-eval)", cli, "grid",
        "--tasks", "lift", "--encoders", "resnet18", "--regimes", "scratch", "--dataset", f"lift={dataset}",
        "--out", str(runs), "--steps", str(args.steps), "--batch-size", "16", "--save-every", str(args.steps // 2),
        "--eval-every", str(args.steps),
        "--eval-episodes", str(args.episodes), "--train-episodes", str(args.episodes),
        # Two envs per lerobot-eval, each in its own process: the two cores step and render in parallel.
        "--eval-batch-size", "2", "--device", "cpu",
        "--train-arg=--num_workers=0",
        # The reproduce_lift.sh schedule, scaled: the study's 500 warm-up steps would outlast the whole run.
        "--train-arg=--policy.optimizer_lr=5e-4", f"--train-arg=--policy.scheduler_warmup_steps={max(1, args.steps // 12)}",
        "--eval-arg=--policy.noise_scheduler_type=DDIM", "--eval-arg=--policy.num_inference_steps=10")  # fmt: skip

    report = out / "report"
    run("5/6 report (Markdown + CSV in Table I's layout, plots)", cli, "report", str(runs), "--out", str(report))

    from lerobot_dinov3.hub.server import LocalHubServer

    registry = out / "registry"
    with LocalHubServer(registry, tokens={"demo-local-token": ["demo"]}) as hub:
        env = {**os.environ, "HF_ENDPOINT": hub.url, "HF_HUB_DISABLE_XET": "1", "HF_TOKEN": "demo-local-token"}
        env.pop("HF_HUB_OFFLINE", None)
        cell = runs / "lift" / "resnet18" / "scratch"
        repo_id = "demo/diffusion_dinov3_lift_resnet18_scratch"
        run("6/6 push to the local Hub-compatible registry and load it back", cli, "push", str(cell),
            "--repo-id", repo_id, env=env)  # fmt: skip
        check = (
            "from lerobot_dinov3.policy.modeling_diffusion_dinov3 import DiffusionDinov3Policy as P;"
            f"p = P.from_pretrained({repo_id!r});"
            "print('reloaded from the registry:', type(p).__name__, p.config.vision_encoder, p.config.encoder_regime)"
        )
        subprocess.run([sys.executable, "-c", check], check=True, env=env)

    print(f"\nDone in {(time.perf_counter() - started) / 60:.1f} min. Artefacts:")
    for label, path in [("demos (robomimic hdf5)", demos), ("dataset (LeRobotDataset v3)", dataset),
                        ("training run + checkpoints", cell / "train"), ("evaluations + videos", cell / "eval"),
                        ("report", report / "report.md"), ("registry", registry / repo_id)]:  # fmt: skip
        print(f"  {label:<30s} {path}")
    table = report / "report.md"
    if table.exists():
        print("\n" + table.read_text())


if __name__ == "__main__":
    main()
