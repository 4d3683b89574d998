#!/usr/bin/env bash
# MIMOC on one GPU, in one call of at most 540 s wall: the trainings in RUNS side by side, 4096 envs each:
#   go1            mimoc-go1            (all tracking terms)
#   go1_no_torque  mimoc-go1-no_torque  (ablation: no torque term)
#   mini_cheetah   mimoc-mini_cheetah
#   go1_term       mimoc-go1 with env.commands.width=term (one reward width per tracked quantity
#                  instead of one per joint/foot: the formula read literally; its widths are wide)
# Each stops at a shared deadline (BUDGET_S after the start, less a reserve for its evaluation and
# saving) or at ITERATIONS; every file lands flat in $OUT (see experiments/mimoc/train.py);
# python experiments/mimoc/evaluate.py --results $OUT evaluates them (README).
# Local check: OUT=/tmp/t SMOKE=1 bash experiments/mimoc/gpu_run.sh
set -euo pipefail
: "${OUT:?set OUT to the output folder}"
mkdir -p "$OUT"
SMOKE=${SMOKE:-0}
BUDGET_S=${BUDGET_S:-515}
if [ "$SMOKE" = "1" ]; then
  DEVICE=cpu; NUM_ENVS=8; ITERATIONS=2; EVAL_STEPS=10; SNAP=1; BUDGET_S=${BUDGET_S_SMOKE:-600}; RESERVE=5
else
  DEVICE=cuda; NUM_ENVS=4096; ITERATIONS=${ITERATIONS:-1500}; EVAL_STEPS=200; SNAP=10; RESERVE=${RESERVE:-45}
  export MUJOCO_GL=${MUJOCO_GL:-glfw}  # the GPU image has no EGL
fi
START=$(date +%s)
DEADLINE=$((START + BUDGET_S))
PY=${PYTHON:-python3}
{ nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv 2>/dev/null || echo "no nvidia-smi"; } > "$OUT/gpu_info.txt"
git rev-parse HEAD > "$OUT/commit.txt" 2>/dev/null || true

run() {  # tag task [key=value overrides]
  tag=$1; task=$2; shift 2
  $PY experiments/mimoc/train.py --task "$task" --tag "$tag" --out "$OUT" --device $DEVICE --num-envs $NUM_ENVS \
    --iterations $ITERATIONS --deadline $DEADLINE --reserve $RESERVE --snapshot-every $SNAP --eval-steps $EVAL_STEPS \
    --seed 1 "$@" > "$OUT/${tag}_log.txt" 2>&1
}
# RUNS picks the variants; running one alone gives it the whole GPU (seven runs sharing an H100 got
# 34 k env-steps/s each and none learned within a call).
RUNS=${RUNS:-go1 go1_no_torque mini_cheetah go1_term}
pids=()
for t in $RUNS; do
  case $t in
    go1) run go1 mimoc-go1 & pids+=($!) ;;
    go1_no_torque) run go1_no_torque mimoc-go1-no_torque & pids+=($!) ;;
    mini_cheetah) run mini_cheetah mimoc-mini_cheetah & pids+=($!) ;;
    go1_term) run go1_term mimoc-go1 env.commands.width=term & pids+=($!) ;;
    *) echo "unknown run $t (known: go1 go1_no_torque mini_cheetah go1_term)"; exit 2 ;;
  esac
done
status=0
for i in "${!pids[@]}"; do
  wait "${pids[$i]}" || { echo "run $i failed (exit $?)"; status=1; }
done
for t in $RUNS; do
  echo "== $t"; grep -E "built in|^\{|Error|error" "$OUT/${t}_log.txt" | tail -5 || true
done
echo "total wall $(( $(date +%s) - START )) s"
exit $status
