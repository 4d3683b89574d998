#!/usr/bin/env bash
# jump-mini_cheetah on one GPU (shared with one other job) in at most 420 s of wall time:
# PPO with 4096 worlds until BUDGET_S after the start less a reserve for evaluation and saving, then
# one deterministic episode per world (4096 episodes) for the success rate, and the same count for
# the reference-joint-replay baseline. Every file lands flat in $OUT (see train_jump.py).
# Local check: OUT=/tmp/t SMOKE=1 bash experiments/jump_warmstart/gpu_run.sh
set -euo pipefail
: "${OUT:?set OUT to the output folder}"
mkdir -p "$OUT"
SMOKE=${SMOKE:-0}
BUDGET_S=${BUDGET_S:-405}
if [ "$SMOKE" = "1" ]; then
  DEVICE=cpu; NUM_ENVS=8; ITERATIONS=2; RESERVE=5; BUDGET_S=${BUDGET_S_SMOKE:-900}
else
  DEVICE=cuda; NUM_ENVS=${NUM_ENVS:-4096}; ITERATIONS=${ITERATIONS:-3000}; RESERVE=${RESERVE:-70}
fi
START=$(date +%s)
DEADLINE=$((START + BUDGET_S))
PY=${PYTHON:-python3}
{ nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv 2>/dev/null || echo "no nvidia-smi"; } > "$OUT/gpu_info.txt"
git rev-parse HEAD > "$OUT/commit.txt" 2>/dev/null || true
status=0
$PY experiments/jump_warmstart/train_jump.py --task jump-mini_cheetah --out "$OUT" --device $DEVICE \
  --num-envs $NUM_ENVS --iterations $ITERATIONS --deadline $DEADLINE --reserve $RESERVE --seed 1 \
  > "$OUT/jump-mini_cheetah_log.txt" 2>&1 || status=$?
tail -n 5 "$OUT/jump-mini_cheetah_log.txt"
echo "wall $(( $(date +%s) - START )) s, exit $status"
exit $status
