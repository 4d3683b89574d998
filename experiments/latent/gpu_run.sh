#!/usr/bin/env bash
# latent-style-go1 on one GPU: train (time-limited), then score every gait with the contact classifier.
#   OUT=/path bash experiments/latent/gpu_run.sh            # the GPU run (~400 s wall, shares the GPU)
#   OUT=/tmp/t SMOKE=1 bash experiments/latent/gpu_run.sh   # CPU smoke test of the same commands
#   TASK=latent-style-go1-amp OUT=/path bash ...            # the variant with the adversarial motion prior
#   EVAL=0 OUT=/path bash ...; RESUME=1 OUT=/path bash ...  # one training over several calls: the first
#       skips the evaluation, the next continues from $OUT/latent_style_go1.pt (the machine keeps /tmp
#       while it is warm), each call's summary kept as summary_partK.json and its log appended
#   TRAIN_ARG="env.commands.gait_weights={pace: 1.5, trot: 0.5}" ...  # one more training override
#   TRAIN_ARG2="agent.min_noise_std=0.6" ...                           # a second
#   TRAIN_ARG3="env.commands.start_with_history=true" ...              # a third
#   TRAIN_ARG4="env.episode_length_s=5" ...                           # and a fourth (each may hold spaces)
# Needs tasks/latent_style/data/style_go1.pt (committed; written by experiments/latent/run_models.py).
# Writes FLAT into $OUT: latent_style_go1.pt (checkpoint), policy.onnx, summary.json, config.yaml,
# train.log, policy_eval.json (gait_recognition_rate/<gait>, vel_error_mps, ...), eval.log, timing.json.
set -euo pipefail
: "${OUT:?set OUT to the output folder}"
mkdir -p "$OUT"
PY=${PYTHON:-python3}
if [[ "${SMOKE:-0}" == "1" ]]; then
  DEV=cpu; ENVS=8; ITERS=2; LIMIT=120; EVAL_ENVS=6; EVAL_STEPS=160; SETTLE=0.5
else
  # 4096 worlds as velocity-go1 (300 iterations took 242 s alone on an H100); 300 s of training
  # leaves room for start-up and the evaluation inside 420 s while another job shares the GPU.
  DEV=cuda; ENVS=${ENVS:-4096}; ITERS=${ITERS:-1500}; LIMIT=${LIMIT:-300}; EVAL_ENVS=768; EVAL_STEPS=500; SETTLE=2.0
fi
LOGS=$(mktemp -d "${TMPDIR:-/tmp}/latent_style_logs.XXXX")
T0=$(date +%s)
TASK=${TASK:-latent-style-go1}
RESUME_ARG=""; TEE="tee"
# RESUME_FROM=CKPT (with RESUME=1): continue from a checkpoint carried in, when the machine that
# trained it is gone (its summaries stay with the earlier call's results).
if [[ "${RESUME:-0}" == "1" && -n "${RESUME_FROM:-}" && ! -f "$OUT/latent_style_go1.pt" ]]; then
  [[ -f "$RESUME_FROM" ]] || { echo "RESUME_FROM=$RESUME_FROM: no such checkpoint" >&2; exit 2; }
  cp "$RESUME_FROM" "$OUT/latent_style_go1.pt"
fi
if [[ "${RESUME:-0}" == "1" ]]; then
  [[ -f "$OUT/latent_style_go1.pt" ]] || { echo "RESUME=1: $OUT/latent_style_go1.pt is missing (no earlier call on this machine; RESUME_FROM=CKPT carries one in)" >&2; exit 2; }
  PART=1; while [[ -f "$OUT/summary_part$PART.json" ]]; do PART=$((PART + 1)); done
  if [[ -f "$OUT/summary.json" ]]; then mv "$OUT/summary.json" "$OUT/summary_part$PART.json"; fi
  if [[ -f "$OUT/timing.json" ]]; then mv "$OUT/timing.json" "$OUT/timing_part$PART.json"; fi
  cp "$OUT/latent_style_go1.pt" "$LOGS/resume_from.pt"
  RESUME_ARG="resume=$LOGS/resume_from.pt"; TEE="tee -a"
fi
# What the planner costs on this device (a few seconds; the first call of a training only).
[[ "${RESUME:-0}" == "1" ]] || $PY experiments/latent/bench_planner.py --device $DEV --num-envs $ENVS --out "$OUT/bench_planner.json" \
    > /dev/null 2>&1 || echo "bench_planner.py failed (training goes on)"
$PY -m legged_lab.train task=$TASK device=$DEV seed=0 env.num_envs=$ENVS agent.max_iterations=$ITERS \
    time_limit_s=$LIMIT eval_steps=0 log_root="$LOGS" run_name=gpu $RESUME_ARG ${TRAIN_ARG:+"$TRAIN_ARG"} ${TRAIN_ARG2:+"$TRAIN_ARG2"} ${TRAIN_ARG3:+"$TRAIN_ARG3"} ${TRAIN_ARG4:+"$TRAIN_ARG4"} 2>&1 | $TEE "$OUT/train.log"
T1=$(date +%s)
RUN=$(ls -d "$LOGS"/$TASK/*/ | head -n 1)
CKPT=$(ls "$RUN"model_*.pt | sed 's/.*model_\([0-9]*\)\.pt/\1 &/' | sort -n | tail -n 1 | cut -d' ' -f2)
cp "$CKPT" "$OUT/latent_style_go1.pt"
cp "$RUN"summary.json "$RUN"config.yaml "$OUT/"
[[ -f "$RUN"policy.onnx ]] && cp "$RUN"policy.onnx "$OUT/"
if [[ "${EVAL:-1}" == "1" ]]; then
  $PY experiments/latent/eval_policy.py --task "$TASK" --checkpoint "$OUT/latent_style_go1.pt" --out "$OUT/policy_eval.json" \
      --num-envs $EVAL_ENVS --steps $EVAL_STEPS --settle $SETTLE --device $DEV 2>&1 | tee "$OUT/eval.log"
else
  rm -f "$OUT/policy_eval.json" "$OUT/eval.log"  # an earlier call's would describe an older checkpoint
fi
T2=$(date +%s)
echo "{\"train_wall_s\": $((T1 - T0)), \"eval_wall_s\": $((T2 - T1)), \"total_wall_s\": $((T2 - T0)), \"checkpoint\": \"$(basename "$CKPT")\"}" > "$OUT/timing.json"
cat "$OUT/timing.json"
