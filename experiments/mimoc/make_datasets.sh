#!/usr/bin/env bash
# The reference datasets of the mimoc tasks (CPU: needs osqp). 90 s of convex-MPC trot per robot
# under the tool's command sweep (stand, each axis to its max and min, then seeded random
# combinations over the robot's range), float32, with the force-allocation whole-body step
# (wbc=force). The full datasets go to out/reference/mimoc/ (not tracked); the task reads their
# compact copies in tasks/mimoc/data/ (only the fields tasks/mimoc/reference.py loads,
# LOADED_FIELDS, bit-identical), whose provenance.json records both commands and the commit.
set -euo pipefail
PY=${PYTHON:-.venv/bin/python}
FULL=${FULL:-out/reference/mimoc}
FIELDS=episode,joint_pos,joint_vel,joint_torque,base_pos,base_quat,base_lin_vel_b,base_rpy,base_ang_vel_b,foot_pos,foot_vel,phase,command,qpos,qvel
COMMIT=$(git rev-parse HEAD)
mkdir -p "$FULL"
for robot in go1 mini_cheetah; do
  generate="$PY -m tools.reference robot=$robot gait=trot duration=90 seed=0 precision=32 wbc=force quiet=1 overwrite=1 out=$FULL/${robot}_trot"
  OMP_NUM_THREADS=1 $generate > "$FULL/${robot}_trot_baseline.json"
  $PY -m tools.reference compact src="$FULL/${robot}_trot" out="tasks/mimoc/data/${robot}_trot" fields=$FIELDS \
    source_command="OMP_NUM_THREADS=1 $generate" source_commit="$COMMIT" overwrite=1
done
