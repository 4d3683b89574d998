#!/usr/bin/env bash
# One GPU call that scores a committed latent-style policy again without training it: the issue's
# evaluation with another seed (eval_policy.py, 768 worlds x 500 steps) and the style switch on many
# worlds (switch_eval.py, trot -> bound -> pace). Results land flat in $OUT.
#   OUT=/tmp/o CKPT=experiments/latent/policy/latent_style_go1.pt bash experiments/latent/gpu_eval.sh
set -uo pipefail
: "${OUT:?set OUT}" "${CKPT:?set CKPT (a latent-style-go1 checkpoint)}"
export MUJOCO_GL=${MUJOCO_GL:-egl}
PY=${PY:-python3}
SEED=${SEED:-7}; SWITCH_ENVS=${SWITCH_ENVS:-256}
nvidia-smi --query-gpu=name --format=csv,noheader | tee $OUT/gpu.txt
status=0
timeout ${SWITCH_S:-150} $PY experiments/latent/switch_eval.py --checkpoint "$CKPT" --num-envs $SWITCH_ENVS --device cuda \
  --out $OUT/switch_eval_gpu.json > $OUT/switch.log 2>&1 || status=1
tail -n 4 $OUT/switch.log
timeout ${EVAL_S:-150} $PY experiments/latent/eval_policy.py --checkpoint "$CKPT" --device cuda --seed $SEED \
  --out $OUT/policy_eval_seed$SEED.json > $OUT/eval_seed$SEED.log 2>&1 || status=1
tail -n 4 $OUT/eval_seed$SEED.log
exit $status
