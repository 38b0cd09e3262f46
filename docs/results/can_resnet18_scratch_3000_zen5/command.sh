#!/usr/bin/env bash
# Can, ResNet-18 scratch, the CPU recipe (configs/cpu/can_resnet18.json at a9394c2), evaluated every 1000 steps.
export MUJOCO_GL=egl PYOPENGL_PLATFORM=egl HF_HUB_OFFLINE=1 PYTHONPATH=/work/runs/code_a9394c2/src
exec /work/main/.venv/bin/lerobot-dinov3 grid --recipe cpu --tasks can --encoders resnet18 \
  --dataset can=/work/runs/can/datasets/can_200_seed0 --out /work/runs/can --splits test --eval-episodes 50 \
  --eval-batch-size 10 --eval-every 1000 --save-every 500 --prune-training-state "$@"
