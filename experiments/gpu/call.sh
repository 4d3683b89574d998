#!/usr/bin/env bash
# The GPU calls of one lease, each one `run` call, back to back (the machine stays warm 30 s);
# experiments/gpu/README.md says what each call carries. N: the number of .gpu/b* bundles (prepare.sh).
#   bash experiments/gpu/call.sh stage K N    # K = 1..N: copy wheel bundle .gpu/bK to /tmp/stage
#   bash experiments/gpu/call.sh stagemj K    # K = 1..: copy mjlab's bundle .gpu_mj/bK to /tmp/mjstage
#   bash experiments/gpu/call.sh install      # + .gpu/assets.tgz, .gpu/warpcache.tgz: install ours
#   bash experiments/gpu/call.sh calib        # + experiments/calibration/data/coulomb_friction_60s
#   bash experiments/gpu/call.sh measure      # calibrator timing (CALIB_S=0: none), CUDA tests, bench rows
#   bash experiments/gpu/call.sh mjlab        # install mjlab (after stagemj); its Go1 task, then ours
#   bash experiments/gpu/call.sh trainings    # one training per call (trainings.sh: ONLY=...)
#   bash experiments/gpu/call.sh multigpu     # velocity-go1 on one GPU, then torchrun on all (experiments/multigpu)
#   bash experiments/gpu/call.sh solvercap    # velocity-go1 with the model's solver iterations and capped (CAPS), 3 action sources
#   bash experiments/gpu/call.sh latentcap    # latent-style-go1's env-steps/s, captured and then eager
#   CKPT=... bash experiments/gpu/call.sh latenteval   # a committed latent policy: style switch + eval, another seed
# Results come back packed (experiments/gpu/pack.sh): at most 8 files return from a call.
set -uo pipefail
: "${OUT:=/tmp/out}"
export PYTHONPATH=/tmp/site MUJOCO_GL=glfw PYTHONUNBUFFERED=1 WARP_CACHE_PATH=/tmp/warpcache
# Kernels compiled on the GPU machine leave a .cu beside their binary; the carried ones (tools.gpu kernels) do not.
WC=/tmp/warpcache/1.19.0
compiled_here() { echo "warp kernel cache: $(ls $WC 2>/dev/null | wc -l) modules, $(ls $WC/*/*.cu 2>/dev/null | wc -l) compiled here"; }
case $1 in
  stage) mkdir -p /tmp/stage && cp -r .gpu/b$2 .gpu/install.sh /tmp/stage/ && echo "${3:?stage K N}" > /tmp/stage/count
    ls /tmp/stage ;;
  stagemj) mkdir -p /tmp/mjstage && cp .gpu_mj/b$2/* /tmp/mjstage/ && ls /tmp/mjstage | wc -l ;;
  install)
    staged=$(ls -d /tmp/stage/b[0-9]* 2>/dev/null | wc -l)
    [ "$staged" = "$(cat /tmp/stage/count 2>/dev/null)" ] || { echo "staged $staged of $(cat /tmp/stage/count 2>/dev/null) bundles"; exit 2; }
    mkdir -p $WC && { [ -f .gpu/warpcache.tgz ] && tar xzf .gpu/warpcache.tgz -C $WC; compiled_here; }
    # The robot models travel packed (.gpu/assets.tgz, a third of their size as files).
    bash /tmp/stage/install.sh | tail -1 && tar xzf .gpu/assets.tgz -C /tmp/site &&
    python3 -m pip install -q --no-deps --no-build-isolation --target /tmp/site --upgrade . 2>&1 | tail -2
    python3 -c "import warp, mujoco_warp, rsl_rl, legged_lab, tasks.mimoc; print('ours ok', warp.__version__)"
    nvidia-smi --query-gpu=name,memory.total --format=csv,noheader ;;
  calib)    # + experiments/calibration/data/coulomb_friction_60s (the recordings; generating them costs GPU time)
    R=/tmp/r_calib; rm -rf $R; mkdir -p $R
    OUT=$R BUDGET=${CALIB_S:-200} bash experiments/calibration/gpu_run.sh 2>&1 | tail -8
    bash experiments/gpu/pack.sh $R calib ;;
  measure)
    R=/tmp/r_measure; rm -rf $R; mkdir -p $R/calib $R/bench
    if [ "${CALIB_S:-130}" -gt 0 ]; then
      OUT=$R/calib timeout ${CALIB_S:-130} bash experiments/calibration/gpu_run.sh > $R/calib/stdout.txt 2>&1
      tail -3 $R/calib/stdout.txt; fi
    OUT=$R/bench timeout ${BENCH_S:-400} bash experiments/bench/gpu_bench.sh ours > $R/bench/stdout.txt 2>&1
    cat $R/bench/stdout.txt | grep -v "^Module" | tail -25; compiled_here
    bash experiments/gpu/pack.sh $R measure ;;
  mjlab)
    python3 -m pip install -q --no-index --no-deps --no-compile --target /tmp/mjsite /tmp/mjstage/*.whl 2>&1 | tail -1
    R=/tmp/r_mjlab; rm -rf $R; mkdir -p $R
    OUT=$R timeout ${MJLAB_S:-250} bash experiments/bench/gpu_bench.sh mjlab 2>&1 | grep -v "^Module" | tail -12
    bash experiments/gpu/pack.sh $R mjlab ;;
  trainings) WALL_S=${WALL_S:-400} bash experiments/gpu/trainings.sh ;;
  multigpu)
    R=/tmp/r_multigpu; rm -rf $R; mkdir -p $R
    OUT=$R bash experiments/multigpu/run.sh 2>&1 | grep -v "^Module" | tail -6
    python3 experiments/multigpu/collect.py $R --out $R/results.json | tail -12
    bash experiments/gpu/pack.sh $R multigpu ;;
  solvercap)  # velocity-go1 at N worlds, the model's 100/50 solver iterations against each cap in CAPS, under
    # the zero, Gaussian and (carried .gpu/velocity-go1.onnx) policy actions: the solver's cost follows the motion
    R=/tmp/r_solvercap; rm -rf $R; mkdir -p $R/default; N=${N:-4096}; DEV=${DEV:-cuda}
    P=""; [ -f .gpu/velocity-go1.onnx ] && P="policy=.gpu/velocity-go1.onnx"
    B="timeout ${ROW_S:-170} python3 -m legged_lab.bench task=velocity-go1 env.num_envs=$N device=$DEV env.capture_step=true env.compile_step=true repeats=5 bench_steps=40 $P"
    $B out=$R/default 2>&1 | tail -4
    for cap in ${CAPS:-20:10}; do  # ITERATIONS:LS_ITERATIONS
      mkdir -p $R/cap${cap%%:*}; $B out=$R/cap${cap%%:*} env.scene.solver_iterations=${cap%%:*} env.scene.solver_ls_iterations=${cap##*:} 2>&1 | tail -4
    done
    bash experiments/gpu/pack.sh $R solvercap ;;
  latentcap)  # latent-style-go1 at N worlds: the captured step first, eager if time is left
    R=/tmp/r_latentcap; rm -rf $R; mkdir -p $R; N=${N:-4096}
    B="python3 -m legged_lab.bench task=latent-style-go1 env.num_envs=$N device=cuda repeats=${REPEATS:-3} bench_steps=${STEPS:-20} out=$R"
    timeout ${ROW_S:-90} $B env.capture_step=true env.compile_step=true > $R/captured.txt 2>&1; tail -1 $R/captured.txt
    timeout ${ROW2_S:-60} $B env.capture_step=false env.compile_step=false > $R/eager.txt 2>&1; tail -1 $R/eager.txt
    bash experiments/gpu/pack.sh $R latentcap ;;
  latenteval) OUT=$OUT bash experiments/latent/gpu_eval.sh ;;
  *) sed -n '2,15p' "$0"; exit 2 ;;
esac
