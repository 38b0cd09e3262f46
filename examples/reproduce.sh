#!/usr/bin/env bash
# One task of the study from scratch with the CPU recipe, end to end, with the package's own commands:
#
#   1. scripted demos            lerobot-dinov3 generate
#   2. a LeRobotDataset          lerobot-dinov3 convert (absolute actions on robomimic)
#   3. train and evaluate        lerobot-dinov3 grid --recipe cpu: lerobot-train on configs/cpu/<task>_<encoder>.json,
#                                then lerobot-eval on 50 test episodes from seed 100000
#   4. the result                lerobot-dinov3 report
#
#   examples/reproduce.sh TASK OUT_DIR [ENCODER]      TASK: lift, can, square or pusht; ENCODER: resnet18 (default)
#                                                     or dinov3_vits16
#
# The budget: BUDGET_MIN (120) minutes for the whole invocation. The grid trains the recipe's steps, or the most
# that fit what is left after the demos and the conversion (`grid --budget-min`, measured as it trains). BUDGET_MIN=0
# trains the recipe's steps however long they take. Re-running resumes every stage.
#
# Knobs: DEMOS (200), DEMO_SEED (0), EPISODES (50), STEPS (the recipe's), GRID_ARGS (more grid flags, e.g.
# "--eval-every 1000 --save-every 500" or "--train-arg=--policy.optimizer_lr=1e-4"; docs/grid.md).
# Nothing here names a device: the grid trains where LeRobot finds one (CUDA if present) at the precision the
# policy chooses for it.
set -euo pipefail

if [ $# -lt 2 ] || [ $# -gt 3 ]; then
  echo "usage: $0 lift|can|square|pusht OUT_DIR [resnet18|dinov3_vits16]" >&2
  exit 2
fi
TASK=$1 OUT=$2 ENCODER=${3:-resnet18}
DEMOS=${DEMOS:-200} DEMO_SEED=${DEMO_SEED:-0} EPISODES=${EPISODES:-50} BUDGET_MIN=${BUDGET_MIN:-120}
BIN=${VIRTUAL_ENV:-$(cd "$(dirname "$0")/.." && pwd)/.venv}/bin
export MUJOCO_GL=${MUJOCO_GL:-egl} PYOPENGL_PLATFORM=${PYOPENGL_PLATFORM:-egl} HF_HUB_OFFLINE=${HF_HUB_OFFLINE:-1}
START=$(date +%s)
mkdir -p "$OUT"

DATASET="$OUT/datasets/${TASK}_${DEMOS}_seed${DEMO_SEED}"
case "$TASK" in
  pusht) DEMO_FILE="$OUT/pusht_demos_${DEMOS}_seed${DEMO_SEED}.zarr"
         GENERATE=(pusht) CONVERT=(pusht) ;;
  lift|can|square) DEMO_FILE="$OUT/${TASK}_demos_${DEMOS}_seed${DEMO_SEED}.hdf5"
         GENERATE=(robomimic --task "$TASK") CONVERT=(robomimic --action-space abs) ;;
  *) echo "$0: TASK must be lift, can, square or pusht, got '$TASK'" >&2; exit 2 ;;
esac
[ -e "$DEMO_FILE" ] || "$BIN/lerobot-dinov3" generate "${GENERATE[@]}" --num-demos "$DEMOS" --workers 2 \
  --seed "$DEMO_SEED" --out "$DEMO_FILE"
[ -d "$DATASET" ] || "$BIN/lerobot-dinov3" convert "${CONVERT[0]}" "$DEMO_FILE" "${CONVERT[@]:1}" \
  --root "$DATASET" --repo-id "local/$TASK"

BUDGET=()  # what the demos and the conversion left of BUDGET_MIN
if (( BUDGET_MIN > 0 )); then
  BUDGET=(--budget-min "$(awk -v s=$(( BUDGET_MIN * 60 - $(date +%s) + START )) 'BEGIN { printf "%.1f", (s > 60 ? s : 60) / 60 }')")
fi
# shellcheck disable=SC2086  # GRID_ARGS is a list of flags
"$BIN/lerobot-dinov3" grid --recipe cpu --tasks "$TASK" --encoders "$ENCODER" --dataset "$TASK=$DATASET" \
  --out "$OUT" --splits test --eval-episodes "$EPISODES" --eval-batch-size 10 --prune-training-state \
  ${STEPS:+--steps "$STEPS"} "${BUDGET[@]}" ${GRID_ARGS:-}
"$BIN/lerobot-dinov3" report "$OUT" --out "$OUT/report"
sed -n '/^| Task/,/^$/p' "$OUT/report/report.md"
echo "policy: $OUT/$TASK/$ENCODER/scratch/train/checkpoints/last/pretrained_model"
echo "wall-clock: $(( ($(date +%s) - START) / 60 )) min, all stages"
