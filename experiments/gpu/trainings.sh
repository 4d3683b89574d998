#!/usr/bin/env bash
# The imitation trainings on the GPU machine: MIMOC (experiments/mimoc/gpu_run.sh), latent-style-go1
# and its AMP variant (experiments/latent/gpu_run.sh), jump-mini_cheetah, and a 1-rank torchrun of
# velocity-go1 with distributed=true. ONLY picks which; those picked share the one GPU. Each writes
# flat into its own folder under /tmp/trainings; at the end all of it is packed into $OUT
# (experiments/gpu/pack.sh).
#   OUT=/tmp/o WALL_S=400 bash experiments/gpu/trainings.sh
set -uo pipefail
: "${OUT:?set OUT}"
WALL_S=${WALL_S:-400}
export MUJOCO_GL=${MUJOCO_GL:-glfw}
# CONTINUE=1 keeps the last call's folders, so that latent training goes on from its checkpoint
# (experiments/latent/gpu_run.sh RESUME=1; on a fresh machine RESUME_FROM=CKPT, carried in, instead);
# EVAL=0 skips that training's evaluation, for a call to be continued.
CONTINUE=${CONTINUE:-0}; EVAL=${EVAL:-1}
W=/tmp/trainings; [[ "$CONTINUE" == "1" ]] || rm -rf $W; mkdir -p $W/mimoc $W/latent $W/latent_amp $W/jump $W/dist
T0=$(date +%s)
# ONLY picks which run (mimoc, jump, latent, latent_amp, dist). Trainings that share the GPU starve each
# other (seven at once got 8-35 k env-steps/s each against ~160 k alone, and none learned), so give each
# a call of its own: ONLY=mimoc RUNS=go1 ...
ONLY=${ONLY:-mimoc jump latent dist}
on() { [[ " $ONLY " == *" $1 "* ]]; }
pids=()
on mimoc && { BUDGET_S=$WALL_S OUT=$W/mimoc bash experiments/mimoc/gpu_run.sh > $W/mimoc/stdout.txt 2>&1 & pids+=($!); }
on jump && { BUDGET_S=$WALL_S OUT=$W/jump bash experiments/jump_warmstart/gpu_run.sh > $W/jump/stdout.txt 2>&1 & pids+=($!); }
# Start-up takes ~40 s and the evaluation 45-65 s on an H200.
LATENT_LIMIT=$(( WALL_S - (EVAL == 1 ? 120 : 60) ))
on latent && { RESUME=$CONTINUE EVAL=$EVAL LIMIT=$LATENT_LIMIT OUT=$W/latent bash experiments/latent/gpu_run.sh > $W/latent/stdout.txt 2>&1 & pids+=($!); }
on latent_amp && { RESUME=$CONTINUE EVAL=$EVAL TASK=latent-style-go1-amp LIMIT=$LATENT_LIMIT OUT=$W/latent_amp bash experiments/latent/gpu_run.sh \
    > $W/latent_amp/stdout.txt 2>&1 & pids+=($!); }
on dist && { ( timeout $((WALL_S - 30)) python3 -m torch.distributed.run --standalone --nproc_per_node=1 -m legged_lab.train task=velocity-go1 device=cuda \
    distributed=true env.num_envs=1024 agent.max_iterations=40 seed=1 log_root=$W/dist/logs run_name=dist1 \
    > $W/dist/train.txt 2>&1; cp $W/dist/logs/velocity-go1/*/summary.json $W/dist/ 2>/dev/null ) & pids+=($!); }
status=0  # the call's exit status is the runs', not the closing tail's (it may name an absent log)
for pid in "${pids[@]}"; do wait "$pid" || status=1; done
echo "all done after $(( $(date +%s) - T0 )) s"
# mimoc's per-10-iteration actor snapshots go in last, as space allows (64 MiB come back in all)
DROP_LAST='*snapshots*' bash experiments/gpu/pack.sh $W trainings
tail -n 3 $W/*/stdout.txt $W/dist/train.txt 2>/dev/null || true
exit $status
