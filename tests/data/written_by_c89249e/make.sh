#!/usr/bin/env bash
# How the files beside this script were written: with the code of commit c89249e (main before the issue-16
# layout moves), checked out by `git worktree add /tmp/oldmain c89249e`, and the project's venv. The policy
# and the dataset directories here are this script's $O/train/checkpoints/000002/pretrained_model and
# $O/lift_1demo (less its empty images/ folder and meta/model_files/, the MJCF copies, which name this machine's
# robosuite install); the tiny encoder directory was deleted afterwards, as a user's
# pretrained weights may be.
set -euo pipefail
export PYTHONPATH=/tmp/oldmain/src MUJOCO_GL=egl PYOPENGL_PLATFORM=egl HF_HUB_OFFLINE=1 OMP_NUM_THREADS=1
B=${VENV:-.venv}/bin   # the project's venv, run from the repository root
O=/tmp/compat/out
rm -rf $O; mkdir -p $O
$B/python -c "import lerobot_dinov3, sys; print(lerobot_dinov3.__file__)"
$B/lerobot-dinov3 generate robomimic --task lift --num-demos 1 --seed 0 --out $O/lift_1demo.hdf5 --no-progress
$B/lerobot-dinov3 convert robomimic $O/lift_1demo.hdf5 --root $O/lift_1demo --repo-id local/lift_1demo --action-space abs --no-progress
$B/python - <<'PY'
import torch
from transformers import DINOv3ViTConfig, DINOv3ViTModel
cfg = DINOv3ViTConfig(hidden_size=32, intermediate_size=64, num_hidden_layers=3, num_attention_heads=2, num_register_tokens=4)
torch.manual_seed(0)
DINOv3ViTModel(cfg).save_pretrained("/tmp/compat/out/tiny-dinov3")
PY
$B/lerobot-train --policy.type=diffusion_dinov3 --policy.push_to_hub=false --policy.device=cpu \
  --policy.vision_encoder=dinov3_vits16 --policy.encoder_regime=finetune --policy.pretrained_encoder=$O/tiny-dinov3 \
  --policy.down_dims=[16,32] --policy.diffusion_step_embed_dim=16 --policy.horizon=8 --policy.n_action_steps=4 \
  --dataset.repo_id=local/lift_1demo --dataset.root=$O/lift_1demo --steps=2 --batch_size=2 --num_workers=0 \
  --save_freq=2 --log_freq=1 --wandb.enable=false --output_dir=$O/train --job_name=compat
