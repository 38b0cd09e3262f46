"""`lerobot-train --policy.type=diffusion_dinov3` runs on every converted dataset: robomimic with abs actions and
Push-T here; robomimic with delta actions (the converter's default) from scripted demos in
test_experts_generate.py's end-to-end test."""

from __future__ import annotations

import subprocess

import numpy as np
import pytest

from conftest import lerobot_script, subprocess_env
from dataset_sources import pusht_arrays, robomimic_demo, write_pusht, write_robomimic
from lerobot_dinov3.cli import main

pytestmark = pytest.mark.slow


def converted(tmp_path, kind, *flags):
    if kind == "pusht":
        src = write_pusht(tmp_path / "pusht.zarr", pusht_arrays([24, 20]))
    else:
        demos = {f"demo_{i}": robomimic_demo(24, seed=i) for i in range(2)}
        for d in demos.values():  # abs replay needs states robosuite Lift can load: its real 32-d layout
            d["states"] = np.zeros((24, 32))
        src = write_robomimic(tmp_path / "image.hdf5", demos)
    root = tmp_path / f"{kind}_ds"
    assert main(["convert", kind, str(src), "--root", str(root), "--repo-id", f"test/{kind}", "--no-progress",
                 *flags]) == 0  # fmt: skip
    return root


@pytest.mark.parametrize(
    "kind, flags",
    [("robomimic", ["--action-space", "abs"]), ("pusht", [])],
    ids=["robomimic-abs", "pusht"],
)
def test_lerobot_train_runs_on_converted_dataset(tmp_path, kind, flags):
    root = converted(tmp_path, kind, *flags)
    out = tmp_path / "train"
    cmd = [
        lerobot_script("lerobot-train"),
        "--policy.type=diffusion_dinov3",
        "--policy.vision_encoder=resnet18",
        "--policy.encoder_regime=scratch",
        "--policy.push_to_hub=false",
        "--policy.device=cpu",
        "--policy.down_dims=[32,64,128]",
        f"--dataset.repo_id=test/{kind}",
        f"--dataset.root={root}",
        "--dataset.video_backend=pyav",
        "--steps=2",
        "--batch_size=2",
        "--num_workers=0",
        "--save_freq=2",
        f"--output_dir={out}",
    ]
    proc = subprocess.run(cmd, env=subprocess_env(), capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    assert (out / "checkpoints" / "000002" / "pretrained_model" / "model.safetensors").exists()
