#!/usr/bin/env bash
# Lift from scratch on a 2-core CPU, end to end, with the package's own commands:
#   scripted demos -> LeRobotDataset (abs actions) -> lerobot-dinov3 grid (lerobot-train + lerobot-eval on
#   50 test episodes from seeds 100000..) -> lerobot-dinov3 report -> test success with its 95% interval.
#
#   examples/reproduce_lift.sh OUT_DIR [ENCODER]      ENCODER: resnet18 (default) or dinov3_vits16
#
# The study's recipe (To 2, Tp 16, Ta 8, random 76 px crop, small U-Net, EMA, DDPM-100 training) with only
# what a 2-hour budget on the slower 2-core machine (AVX2, fp32) needs changed; docs/results/README.md lists
# each change and why. Precision follows the machine (--policy.precision=auto). Re-running resumes: demos
# and dataset are reused, the grid resumes training from its last checkpoint and keeps finished
# evaluations. The final checkpoint lands in OUT_DIR/lift/<encoder>/scratch/train/checkpoints/last/pretrained_model.
#
# Knobs (environment): DEMOS (200), DEMO_SEED (0), STEPS (resnet18 1200, dinov3_vits16  700), BATCH (32),
# LR (5e-4), WARMUP (100), LR_SCHEDULE (constant_with_warmup; any diffusers schedule name, e.g. cosine),
# NOISE_DRAWS (2: noise draws per encoded observation), EPISODES (50), EVAL_EVERY (STEPS: final checkpoint
# only), SAVE_EVERY, EXTRA_TRAIN_ARGS (more lerobot-train flags, space-separated, e.g. for an ablation:
# EXTRA_TRAIN_ARGS="--policy.normalization=min_max" or "--policy.dinov3_crop_fit=truncate"; use its own OUT_DIR).
# Re-evaluate the checkpoint on other seeds with plain lerobot-eval (docs/results/README.md).
set -euo pipefail

if [ $# -lt 1 ] || [ $# -gt 2 ]; then
  echo "usage: $0 OUT_DIR [resnet18|dinov3_vits16]" >&2
  exit 2
fi
OUT=$1
ENCODER=${2:-resnet18}
case "$ENCODER" in
  resnet18) DEFAULT_STEPS=1200 ;;
  dinov3_vits16) DEFAULT_STEPS=700  ;;
  *) echo "$0: ENCODER must be resnet18 or dinov3_vits16, got '$ENCODER'" >&2; exit 2 ;;
esac
DEMOS=${DEMOS:-200}
DEMO_SEED=${DEMO_SEED:-0}
STEPS=${STEPS:-$DEFAULT_STEPS}
BATCH=${BATCH:-32}
LR=${LR:-5e-4}
WARMUP=${WARMUP:-100}
LR_SCHEDULE=${LR_SCHEDULE:-constant_with_warmup}
NOISE_DRAWS=${NOISE_DRAWS:-2}
EPISODES=${EPISODES:-50}
EVAL_EVERY=${EVAL_EVERY:-$STEPS}
SAVE_EVERY=${SAVE_EVERY:-$(( EVAL_EVERY < STEPS / 4 ? EVAL_EVERY : STEPS / 4 ))}

EXTRA=()
for flag in ${EXTRA_TRAIN_ARGS:-}; do EXTRA+=("--train-arg=$flag"); done
HERE=$(cd "$(dirname "$0")/.." && pwd)
BIN=${VIRTUAL_ENV:-$HERE/.venv}/bin
export MUJOCO_GL=${MUJOCO_GL:-egl} PYOPENGL_PLATFORM=${PYOPENGL_PLATFORM:-egl} HF_HUB_OFFLINE=${HF_HUB_OFFLINE:-1}
mkdir -p "$OUT"
LOG="$OUT/reproduce_lift_${ENCODER}.log"
stage() { printf '\n=== %s  (%s)\n' "$1" "$(date '+%H:%M:%S')" | tee -a "$LOG"; }
START=$(date +%s)

DEMO_FILE="$OUT/lift_demos_${DEMOS}_seed${DEMO_SEED}.hdf5"
DATASET="$OUT/datasets/lift_${DEMOS}_seed${DEMO_SEED}"
if [ ! -f "$DEMO_FILE" ]; then
  stage "1/4 $DEMOS scripted Lift demos (seed $DEMO_SEED)"
  "$BIN/lerobot-dinov3" generate robomimic --task lift --num-demos "$DEMOS" --workers 2 --seed "$DEMO_SEED" \
    --out "$DEMO_FILE"
fi
if [ ! -d "$DATASET" ]; then
  stage "2/4 convert to a LeRobotDataset with absolute actions"
  "$BIN/lerobot-dinov3" convert robomimic "$DEMO_FILE" --root "$DATASET" --repo-id "local/lift" --action-space abs
fi

stage "3/4 train ($ENCODER, scratch, $STEPS steps at batch $BATCH, lr $LR $LR_SCHEDULE, $NOISE_DRAWS noise draws${EXTRA_TRAIN_ARGS:+, $EXTRA_TRAIN_ARGS}) and evaluate $EPISODES test episodes from seed 100000"
"$BIN/lerobot-dinov3" grid --tasks lift --encoders "$ENCODER" --regimes scratch --dataset "lift=$DATASET" \
  --out "$OUT" --steps "$STEPS" --batch-size "$BATCH" --save-every "$SAVE_EVERY" --eval-every "$EVAL_EVERY" \
  --eval-episodes "$EPISODES" --splits test --eval-batch-size 10 --device cpu \
  --train-arg=--num_workers=2 \
  --train-arg=--policy.optimizer_lr="$LR" --train-arg=--policy.scheduler_warmup_steps="$WARMUP" \
  --train-arg=--policy.scheduler_name="$LR_SCHEDULE" \
  --train-arg=--policy.noise_draws_per_observation="$NOISE_DRAWS" "${EXTRA[@]}" \
  --eval-arg=--policy.noise_scheduler_type=DDIM --eval-arg=--policy.num_inference_steps=10

stage "4/4 report"
"$BIN/lerobot-dinov3" report "$OUT" --out "$OUT/report"

"$BIN/python" - "$OUT" "$ENCODER" "$STEPS" "$(( $(date +%s) - START ))" <<'PY' | tee -a "$LOG"
import sys
from pathlib import Path

from lerobot_dinov3.eval_results import find_eval_results
from lerobot_dinov3.stats import wilson_interval
from lerobot_dinov3.policy.precision import describe_machine

out, encoder, steps, seconds = Path(sys.argv[1]), sys.argv[2], int(sys.argv[3]), int(sys.argv[4])
cell = out / "lift" / encoder / "scratch"
final = [r for r in find_eval_results(cell) if r.name == f"eval/test_step_{steps:06d}"]
if not final:
    sys.exit(f"no test evaluation of step {steps} under {cell / 'eval'}")
result = final[0]
low, high = wilson_interval(result.successes, result.n_episodes)
print(f"\nLift, {encoder} scratch, {steps} steps: test success {result.successes}/{result.n_episodes} = "
      f"{result.success_rate:.2f} [95% Wilson {low:.2f}, {high:.2f}]")
print(f"checkpoint: {cell / 'train' / 'checkpoints' / 'last' / 'pretrained_model'}")
print(f"wall-clock: {seconds / 60:.1f} min on {describe_machine()}")
PY
