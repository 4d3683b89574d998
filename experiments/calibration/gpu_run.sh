#!/usr/bin/env bash
# GPU timing of the calibrator (fold its output into results.json with run_benchmark.py --fold-gpu). From the repo root:
#   OUT=/some/dir bash experiments/calibration/gpu_run.sh
# Writes flat into $OUT: timing_coulomb_friction.json (the 60 s @ 500 Hz recording end to end on cuda,
# the number for results.json's gpu_seconds_60s_recording), its diagnosis/report, then, while the
# 150 s wall budget lasts, a few 30 s benchmark cases (case_<name>.json), and gpu_run.log.
# SMOKE=1: a CPU dry run with short recordings (checks the script, not the timing).
set -uo pipefail
: "${OUT:?set OUT to the output folder}"
mkdir -p "$OUT"
BUDGET=${BUDGET:-145}            # s of wall time for the whole script (the GPU call allows 150)
DEVICE=cuda; DURATION=60; CASE_DURATION=30
EXTRA="concealed_latency_one_joint null backlash"
if [ "${SMOKE:-0}" = "1" ]; then DEVICE=cpu; DURATION=8; CASE_DURATION=8; EXTRA="null"; BUDGET=${SMOKE_BUDGET:-1500}; fi
PY=${PYTHON:-python3}
start=$(date +%s)
left() { echo $(( BUDGET - ($(date +%s) - start) )); }
{
  echo "gpu_run: device $DEVICE, timing recording ${DURATION} s, budget ${BUDGET} s"
  $PY -c "import torch; print('torch', torch.__version__, 'cuda', torch.cuda.is_available(), torch.cuda.get_device_name(0) if torch.cuda.is_available() else '')"
  timeout --signal=KILL "$(left)" $PY experiments/calibration/gpu_timing.py --out "$OUT" --device "$DEVICE" \
      --duration "$DURATION" --case coulomb_friction --tag timing --warmup
  echo "timing rc $? after $(( $(date +%s) - start )) s"
  for c in $EXTRA; do
    l=$(left)
    if [ "$l" -lt 25 ]; then echo "skip $c: $l s left"; continue; fi
    timeout --signal=KILL "$l" $PY experiments/calibration/gpu_timing.py --out "$OUT" --device "$DEVICE" \
        --duration "$CASE_DURATION" --case "$c" --tag case
    echo "$c rc $? after $(( $(date +%s) - start )) s"
  done
} 2>&1 | tee "$OUT/gpu_run.log"
exit 0
