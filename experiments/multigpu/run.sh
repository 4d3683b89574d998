#!/usr/bin/env bash
# Data-parallel velocity-go1 on every GPU of this host against one GPU, same per-rank settings.
#   OUT=DIR bash experiments/multigpu/run.sh                  # on the GPU machine (any number of GPUs)
#   OUT=DIR DEVICE=cpu NGPU=2 ENVS=2 ITERS=2 EVAL=60 bash experiments/multigpu/run.sh   # CPU smoke (gloo)
# Two trainings, one after the other (never sharing a GPU): plain `legged_lab.train` on one device,
# then `torchrun --nproc_per_node=NGPU ... distributed=true`. With one GPU the second is the 1-rank
# distributed run, which shows what the distributed wiring costs by itself. Each writes its
# summary.json (env-steps/s over all ranks, iterations, wall time, tracking error after training)
# flat into $OUT as one_gpu.json and ranks_NGPU.json; `python experiments/multigpu/collect.py DIR`
# folds them into experiments/multigpu/results.json.
set -uo pipefail
: "${OUT:?set OUT}"
mkdir -p "$OUT"
DEVICE=${DEVICE:-cuda}
NGPU=${NGPU:-$(nvidia-smi -L 2>/dev/null | wc -l)}
[ "$NGPU" -ge 1 ] || { echo "no GPU found (set NGPU, DEVICE=cpu for the smoke run)"; exit 2; }
ENVS=${ENVS:-4096}; ITERS=${ITERS:-100}; EVAL=${EVAL:-250}; LIMIT=${LIMIT:-240}
LOGS=$(mktemp -d /tmp/multigpu_logs.XXXX)
COMMON="task=velocity-go1 device=$DEVICE env.num_envs=$ENVS agent.max_iterations=$ITERS seed=1 eval_steps=$EVAL \
  time_limit_s=$LIMIT log_root=$LOGS"
{ nvidia-smi --query-gpu=name,memory.total --format=csv,noheader 2>/dev/null || echo "$DEVICE"; } > "$OUT/gpus.txt"
timeout $((LIMIT + 120)) python3 -m legged_lab.train $COMMON run_name=one > "$OUT/one_gpu_log.txt" 2>&1
cp "$LOGS"/velocity-go1/*_one/summary.json "$OUT/one_gpu.json"
timeout $((LIMIT + 120)) python3 -m torch.distributed.run --standalone --nproc_per_node=$NGPU -m legged_lab.train $COMMON \
  distributed=true run_name=ranks$NGPU > "$OUT/ranks_${NGPU}_log.txt" 2>&1
cp "$LOGS"/velocity-go1/*_ranks$NGPU/summary.json "$OUT/ranks_$NGPU.json"
tail -n 2 "$OUT"/one_gpu_log.txt "$OUT"/ranks_${NGPU}_log.txt
