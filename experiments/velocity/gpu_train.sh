#!/usr/bin/env bash
# The velocity-go1 training of experiments/velocity: 4096 envs, up to 300 PPO iterations, then the evaluation.
# Run on the GPU machine from the repo root; writes the run under $OUT/logs.
set -euo pipefail
CMD="python3 -m legged_lab.train task=velocity-go1 env.num_envs=4096 agent.max_iterations=300 device=cuda seed=1 agent.save_interval=100 eval_steps=500 time_limit_s=360 run_name=gpu300 log_root=${OUT:-logs}/logs"
echo "$CMD"
$CMD 2>&1 | grep -E "Learning iteration|Metrics/lin_vel|Total timesteps|Iteration time|Mean reward|trained|evaluation|Error|error" | tail -60
run=$(ls -d ${OUT:-logs}/logs/velocity-go1/*/ | tail -1)
cp "$run/summary.json" "${OUT:-.}/summary.json" && cp "$run/policy.onnx" "${OUT:-.}/policy.onnx" || true
