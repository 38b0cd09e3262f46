#!/usr/bin/env bash
# Can, ResNet-18 scratch, the CPU recipe (configs/cpu/can_resnet18.json), evaluated every 1000 steps; this run: --steps 3000, then --steps 4000, --steps 6000, then the tail: --steps 7500 --eval-every 7500 --train-arg=--policy.scheduler_decay_steps=1500 (each resumes the last checkpoint).
# DATA: the dataset examples/reproduce.sh converts from 200 scripted demos (seed 0); OUT: the runs directory.
# The run continues to more steps with the same command and e.g. --steps 6000 (the grid resumes its last checkpoint).
export MUJOCO_GL=egl PYOPENGL_PLATFORM=egl HF_HUB_OFFLINE=1
exec lerobot-dinov3 grid --recipe cpu --tasks can --encoders resnet18 \
  --dataset can="$DATA" --out "$OUT" --splits test --eval-episodes 50 \
  --eval-batch-size 10 --eval-every 1000 --save-every 500 --prune-training-state "$@"
