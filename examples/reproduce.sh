#!/usr/bin/env bash
# One task from scratch on a 2-core CPU, end to end, with the package's own commands:
#   scripted demos -> LeRobotDataset (abs actions) -> lerobot-dinov3 grid (lerobot-train + lerobot-eval on
#   50 test episodes from seeds 100000..) -> lerobot-dinov3 report -> test success with its 95% interval
#   (and, on Push-T, the coverage score).
#
#   examples/reproduce.sh TASK OUT_DIR [ENCODER]    TASK: lift, can, square or pusht
#                                                    ENCODER: resnet18 (default) or dinov3_vits16
#   examples/reproduce_lift.sh OUT_DIR [ENCODER]    the same for lift
#
# The study's recipe (To 2, Tp 16, Ta 8, random crop, small U-Net, EMA, DDPM-100 training) with only what a
# 2-hour budget on the slower 2-core machine (AVX2, fp32) needs changed; docs/results/README.md lists each
# change and why. Precision follows the machine (--policy.precision=auto). Re-running resumes: demos and
# dataset are reused, the grid resumes training from its last checkpoint and keeps finished evaluations.
# The final checkpoint lands in OUT_DIR/<task>/<encoder>/scratch/train/checkpoints/last/pretrained_model.
#
# The budget (BUDGET_MIN, 120 minutes for this invocation, all stages) is kept by measuring, not assuming: after
# the demos and the conversion, the run's first 40 steps are trained alone (grid --train-only) and the steps
# between its checkpoints at 20 and 40 timed; the run then trains on to STEPS, or to fewer if STEPS would not
# leave room for the evaluation (experiments/time_budget.py), in segments of a quarter of STEPS, each timed and
# the steps planned again after it. The choice is recorded in OUT_DIR/budget_<task>_<encoder>.json, and a
# re-run after an interruption trains to the recorded steps.
#
# Knobs (environment): DEMOS (200), DEMO_SEED (0), STEPS (the most steps: resnet18 1200, dinov3_vits16 2800),
# BUDGET_MIN (120; 0: train all STEPS, however long it takes, e.g. to train a finished run further), BATCH (32),
# DINOV3_INPUT (64: the ViT takes the whole 76 px crop resized to 64 px, 4x4 patches; empty: resized up to
# 80 px, 5x5 patches, the policy's default, whose fp32 step costs 1.2-1.5x as much),
# LR (5e-4), WARMUP (100), LR_SCHEDULE (constant_with_warmup; any diffusers schedule name, e.g. cosine),
# LR_DECAY_STEPS (0; N > 0: the rate, constant until then, decays to zero along a cosine over the run's last N
# steps; on a finished constant run re-run with more STEPS, the extension is where it decays),
# NOISE_DRAWS (2: noise draws per encoded observation), GRADIENT_FRAMES (last: the encoders back-propagate
# through the newest observation step only, the earlier one encoded without autograd; all: through both, Diffusion
# Policy's), EPISODES (50), EVAL_EVERY (STEPS: final checkpoint
# only), SAVE_EVERY (a divisor of EVAL_EVERY, at most STEPS/4), EXTRA_TRAIN_ARGS (more lerobot-train flags,
# space-separated, e.g. for an ablation: EXTRA_TRAIN_ARGS="--policy.normalization=min_max" or
# "--policy.dinov3_crop_fit=truncate"; use its own OUT_DIR).
# Re-evaluate the checkpoint on other seeds with plain lerobot-eval (docs/results/README.md).
set -euo pipefail

if [ $# -lt 2 ] || [ $# -gt 3 ]; then
  echo "usage: $0 lift|can|square|pusht OUT_DIR [resnet18|dinov3_vits16]" >&2
  exit 2
fi
TASK=$1
OUT=$2
ENCODER=${3:-resnet18}
case "$TASK" in
  lift|can|square|pusht) ;;
  *) echo "$0: TASK must be lift, can, square or pusht, got '$TASK'" >&2; exit 2 ;;
esac
case "$ENCODER" in
  resnet18) DEFAULT_STEPS=1200 ;;
  dinov3_vits16) DEFAULT_STEPS=2800 ;;
  *) echo "$0: ENCODER must be resnet18 or dinov3_vits16, got '$ENCODER'" >&2; exit 2 ;;
esac
DEMOS=${DEMOS:-200}
DEMO_SEED=${DEMO_SEED:-0}
STEPS=${STEPS:-$DEFAULT_STEPS}
BATCH=${BATCH:-32}
LR=${LR:-5e-4}
WARMUP=${WARMUP:-100}
LR_SCHEDULE=${LR_SCHEDULE:-constant_with_warmup}
LR_DECAY_STEPS=${LR_DECAY_STEPS:-0}
NOISE_DRAWS=${NOISE_DRAWS:-2}
GRADIENT_FRAMES=${GRADIENT_FRAMES:-last}
EPISODES=${EPISODES:-50}
BUDGET_MIN=${BUDGET_MIN:-120}
case "$BUDGET_MIN" in
  ''|*[!0-9]*) echo "$0: BUDGET_MIN must be a whole number of minutes (0: no budget), got '$BUDGET_MIN'" >&2; exit 2 ;;
esac

TRAIN=(--train-arg=--num_workers=2
  --train-arg=--policy.optimizer_lr="$LR" --train-arg=--policy.scheduler_warmup_steps="$WARMUP"
  --train-arg=--policy.scheduler_name="$LR_SCHEDULE"
  --train-arg=--policy.noise_draws_per_observation="$NOISE_DRAWS"
  --train-arg=--policy.encoder_gradient_frames="$GRADIENT_FRAMES")
if [ "$ENCODER" = dinov3_vits16 ] && [ -n "${DINOV3_INPUT-64}" ]; then
  TRAIN+=("--train-arg=--policy.encoder_input_size=${DINOV3_INPUT-64}")
fi
for flag in ${EXTRA_TRAIN_ARGS:-}; do TRAIN+=("--train-arg=$flag"); done
# The decaying tail is placed once the run's length is known, so the timed first segment trains without it.
TAIL=()
if [ "$LR_DECAY_STEPS" != 0 ]; then TAIL+=("--train-arg=--policy.scheduler_decay_steps=$LR_DECAY_STEPS"); fi
HERE=$(cd "$(dirname "$0")/.." && pwd)
BIN=${VIRTUAL_ENV:-$HERE/.venv}/bin
export MUJOCO_GL=${MUJOCO_GL:-egl} PYOPENGL_PLATFORM=${PYOPENGL_PLATFORM:-egl} HF_HUB_OFFLINE=${HF_HUB_OFFLINE:-1}
mkdir -p "$OUT"
LOG="$OUT/reproduce_${TASK}_${ENCODER}.log"
stage() { printf '\n=== %s  (%s)\n' "$1" "$(date '+%H:%M:%S')" | tee -a "$LOG"; }
START=$(date +%s)

DATASET="$OUT/datasets/${TASK}_${DEMOS}_seed${DEMO_SEED}"
if [ "$TASK" = pusht ]; then
  DEMO_FILE="$OUT/${TASK}_demos_${DEMOS}_seed${DEMO_SEED}.zarr"
  if [ ! -d "$DEMO_FILE" ]; then
    stage "1/4 $DEMOS scripted Push-T demos (seed $DEMO_SEED)"
    "$BIN/lerobot-dinov3" generate pusht --num-demos "$DEMOS" --workers 2 --seed "$DEMO_SEED" --out "$DEMO_FILE"
  fi
  if [ ! -d "$DATASET" ]; then
    stage "2/4 convert to a LeRobotDataset"
    "$BIN/lerobot-dinov3" convert pusht "$DEMO_FILE" --root "$DATASET" --repo-id "local/$TASK"
  fi
else
  DEMO_FILE="$OUT/${TASK}_demos_${DEMOS}_seed${DEMO_SEED}.hdf5"
  if [ ! -f "$DEMO_FILE" ]; then
    stage "1/4 $DEMOS scripted $TASK demos (seed $DEMO_SEED)"
    "$BIN/lerobot-dinov3" generate robomimic --task "$TASK" --num-demos "$DEMOS" --workers 2 --seed "$DEMO_SEED" \
      --out "$DEMO_FILE"
  fi
  if [ ! -d "$DATASET" ]; then
    stage "2/4 convert to a LeRobotDataset with absolute actions"
    "$BIN/lerobot-dinov3" convert robomimic "$DEMO_FILE" --root "$DATASET" --repo-id "local/$TASK" --action-space abs
  fi
fi

grid() {
  "$BIN/lerobot-dinov3" grid --tasks "$TASK" --encoders "$ENCODER" --regimes scratch --dataset "$TASK=$DATASET" \
    --out "$OUT" --batch-size "$BATCH" --eval-episodes "$EPISODES" --splits test --eval-batch-size 10 --device cpu \
    "${TRAIN[@]}" --eval-arg=--policy.noise_scheduler_type=DDIM --eval-arg=--policy.num_inference_steps=10 "$@"
}

TIMED_FROM=20 TIMED_TO=40
BUDGET_FILE="$OUT/budget_${TASK}_${ENCODER}.json"
CELL="$OUT/$TASK/$ENCODER/scratch"
TRAINED=$(basename "$(readlink "$CELL/train/checkpoints/last" 2>/dev/null || echo 0)")
if (( BUDGET_MIN > 0 )) && [ ! -f "$BUDGET_FILE" ] && (( 10#$TRAINED > 0 && 10#$TRAINED <= TIMED_TO )); then
  # Interrupted while timing: steps from two runs cannot be timed against each other, so time them again.
  echo "$CELL was interrupted while its first $TIMED_TO steps were timed: timing them again" | tee -a "$LOG"
  rm -rf "$CELL"
  TRAINED=0
fi
if (( BUDGET_MIN > 0 )) && [ -f "$BUDGET_FILE" ]; then
  STEPS=$("$BIN/python" -c 'import json, sys; print(json.load(open(sys.argv[1]))["steps"])' "$BUDGET_FILE")
  echo "$STEPS steps, as chosen for the budget before ($BUDGET_FILE); to train further: BUDGET_MIN=0 STEPS=N" \
    | tee -a "$LOG"
elif (( BUDGET_MIN > 0 && 10#$TRAINED > 0 )); then
  echo "$CELL trained before without a budget: training it to $STEPS steps" | tee -a "$LOG"
elif (( BUDGET_MIN > 0 && STEPS > 2 * TIMED_TO )); then
  MAX_STEPS=$STEPS
  SEGMENT=$(( (STEPS / 4 + 19) / 20 * 20 ))
  (( SEGMENT >= 200 )) || SEGMENT=200
  plan() {  # STEPS: the most that fit what is left, timed from the training segment just run
    STEPS=$("$BIN/python" -m lerobot_dinov3.experiments.time_budget "$CELL/logs/train.log" \
      --seconds-left "$(( BUDGET_MIN * 60 - ($(date +%s) - START) ))" --max-steps "$MAX_STEPS" --encoder "$ENCODER" \
      --episodes "$EPISODES" --batch-size "$BATCH" ${EVAL_EVERY:+--eval-every "$EVAL_EVERY"} \
      --segment-steps "$SEGMENT" --record "$BUDGET_FILE" 2> >(tee -a "$LOG" >&2))
  }
  stage "3/4 train the first $TIMED_TO steps, timing steps $TIMED_FROM-$TIMED_TO against the $BUDGET_MIN-minute budget"
  grid --steps "$TIMED_TO" --save-every "$TIMED_FROM" --train-only
  plan
  # The rest in segments of at most SEGMENT steps, each timed and the steps planned again after it: a machine
  # that slows down mid-run (shared machines do) then trains fewer steps instead of running over. Each
  # segment saves at least two checkpoints (every SEGMENT/2 steps and at its end) to be timed between. A
  # decaying tail is the schedule of the last run only, so that run is left the whole tail.
  for (( DONE_STEPS = TIMED_TO; STEPS - DONE_STEPS > SEGMENT && STEPS - DONE_STEPS - SEGMENT >= LR_DECAY_STEPS;
         DONE_STEPS += SEGMENT )); do
    stage "3/4 train to step $(( DONE_STEPS + SEGMENT )) of $STEPS, then time it and plan the rest again"
    # With EVAL_EVERY the checkpoints it evaluates must exist: save at a divisor of both.
    SEGMENT_SAVE=$(( SEGMENT / 2 ))
    for (( a = SEGMENT_SAVE, b = ${EVAL_EVERY:-SEGMENT_SAVE}; b > 0; t = b, b = a % b, a = t )); do :; done
    grid --steps "$(( DONE_STEPS + SEGMENT ))" --save-every "$a" --train-only
    plan
  done
fi

EVAL_EVERY=${EVAL_EVERY:-$STEPS}
if [ -z "${SAVE_EVERY:-}" ]; then
  # The grid evaluates saved checkpoints only, so SAVE_EVERY must divide EVAL_EVERY; the largest divisor that
  # is at most a quarter of the run leaves a checkpoint to resume from at least every quarter.
  SAVE_EVERY=$EVAL_EVERY
  for (( n = 2; SAVE_EVERY > STEPS / 4 && n <= EVAL_EVERY; n++ )); do
    if (( EVAL_EVERY % n == 0 && EVAL_EVERY / n <= STEPS / 4 )); then SAVE_EVERY=$(( EVAL_EVERY / n )); fi
  done
fi
ARGS=("${TRAIN[@]}" "${TAIL[@]}")
stage "3/4 train ($ENCODER, scratch, $STEPS steps at batch $BATCH, ${ARGS[*]//--train-arg=/}) and evaluate $EPISODES test episodes from seed 100000"
# Only the last checkpoint keeps its optimizer state: a budgeted run leaves a checkpoint at every segment.
grid --steps "$STEPS" --save-every "$SAVE_EVERY" --eval-every "$EVAL_EVERY" --prune-training-state "${TAIL[@]}"

stage "4/4 report"
"$BIN/lerobot-dinov3" report "$OUT" --out "$OUT/report"

"$BIN/python" - "$OUT" "$TASK" "$ENCODER" "$STEPS" "$(( $(date +%s) - START ))" <<'PY' | tee -a "$LOG"
import sys
from pathlib import Path

from lerobot_dinov3.eval_results import find_eval_results
from lerobot_dinov3.stats import wilson_interval
from lerobot_dinov3.policy.precision import describe_machine

out, task, encoder, steps, seconds = Path(sys.argv[1]), sys.argv[2], sys.argv[3], int(sys.argv[4]), int(sys.argv[5])
cell = out / task / encoder / "scratch"
final = [r for r in find_eval_results(cell) if r.name == f"eval/test_step_{steps:06d}"]
if not final:
    sys.exit(f"no test evaluation of step {steps} under {cell / 'eval'}")
result = final[0]
low, high = wilson_interval(result.successes, result.n_episodes)
coverage = f", coverage {result.avg_max_reward:.2f}" if task == "pusht" else ""
print(f"\n{task}, {encoder} scratch, {steps} steps: test success {result.successes}/{result.n_episodes} = "
      f"{result.success_rate:.2f} [95% Wilson {low:.2f}, {high:.2f}]{coverage}")
print(f"checkpoint: {cell / 'train' / 'checkpoints' / 'last' / 'pretrained_model'}")
print(f"wall-clock of this invocation: {seconds / 60:.1f} min on {describe_machine()}")
PY
