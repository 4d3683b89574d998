#!/usr/bin/env bash
# The reference datasets of the mimoc tasks (CPU: needs osqp). 90 s of convex-MPC trot per robot
# under the tool's command sweep (stand, each axis to its max and min, then seeded random
# combinations over the robot's range), stored float32 (4.6 MB each), with the force-allocation
# whole-body step (wbc=force: these were made before the inverse-dynamics QP existed).
set -euo pipefail
PY=${PYTHON:-.venv/bin/python}
for robot in go1 mini_cheetah; do
  OMP_NUM_THREADS=1 $PY -m tools.reference robot=$robot gait=trot duration=90 seed=0 precision=32 wbc=force quiet=1 overwrite=1 \
    out=experiments/mimoc/data/${robot}_trot > experiments/mimoc/data/${robot}_trot_baseline.json
done
