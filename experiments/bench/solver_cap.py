"""What capping the constraint solver's iterations changes in one physics step (accuracy, not speed).

    python experiments/bench/solver_cap.py [--task velocity-go1] [--num-envs 64] [--steps 100]
        [--action-std 1.0] [--caps 5 10 20] [--every 5] [--out experiments/bench/solver_cap.json]

``env.scene.solver_iterations`` caps the iterations of MuJoCo's Newton solver (the Menagerie
models keep MuJoCo's 100; mjlab's velocity tasks run 10). MuJoCo Warp iterates all worlds until
the last converges, so a cap bounds the cost of the hardest world in the batch. This script asks
what the cap costs in physics: it rolls the task out in its own env (Gaussian actions of
``--action-std``, seeded, as PPO's noise early in training), keeps the physics state of every
world at every ``--every``-th physics step (positions, velocities, the motor torques, the solver's
warm start) and steps each state once more in plain C MuJoCo with the model's own limit and with
each cap. It reports how often a cap binds, and the velocity difference it makes after one step,
beside the velocity change of the step itself. Speed is measured on the GPU by ``legged_lab.bench``.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import mujoco
import numpy as np
from solver_work import gaussian_actions, physics_hook, write_result

from legged_lab.runner import load_run_cfg, make_env


def record_states(task: str, num_envs: int, steps: int, action_std: float, every: int, seed: int = 0):
    """The env's model and a list of (qpos, qvel, ctrl, qacc_warmstart) arrays (num_states, n) taken
    before every ``every``-th physics step of a seeded rollout."""
    env = make_env(load_run_cfg([f"task={task}", "device=cpu", f"env.num_envs={num_envs}", f"seed={seed}"]))
    data = env.sim.data
    kept = {"qpos": [], "qvel": [], "ctrl": [], "qacc_warmstart": []}
    count = [0]

    def recording_step(physics_step):
        if count[0] % every == 0:
            for name, rows in kept.items():
                rows.append(getattr(data, name).numpy().copy())
        count[0] += 1
        physics_step()

    with physics_hook(env.sim, recording_step):
        env.reset()
        for actions in gaussian_actions(env, steps, action_std, seed):
            env.step(actions)
    return env.mj_model, {name: np.concatenate(rows) for name, rows in kept.items()}


def step_once(model: mujoco.MjModel, states: dict, iterations: int) -> tuple[np.ndarray, np.ndarray]:
    """(qvel after one mj_step from each state (num_states, nv), solver iterations used (num_states,))."""
    model.opt.iterations = iterations
    data = mujoco.MjData(model)
    qvel_after, used = np.empty_like(states["qvel"]), np.empty(len(states["qvel"]), dtype=int)
    for i in range(len(states["qvel"])):
        mujoco.mj_resetData(model, data)
        for name in ("qpos", "qvel", "ctrl", "qacc_warmstart"):
            getattr(data, name)[:] = states[name][i]
        mujoco.mj_step(model, data)
        qvel_after[i], used[i] = data.qvel, int(data.solver_niter[0])
    return qvel_after, used


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--task", default="velocity-go1")
    parser.add_argument("--num-envs", type=int, default=64)
    parser.add_argument("--steps", type=int, default=100, help="env steps of the rollout")
    parser.add_argument("--action-std", type=float, default=1.0, help="policy action units")
    parser.add_argument("--caps", type=int, nargs="+", default=[5, 10, 20])
    parser.add_argument("--every", type=int, default=5, help="keep the state of every n-th physics step")
    parser.add_argument("--out", type=Path, default=Path(__file__).parent / "solver_cap.json")
    args = parser.parse_args(argv)
    if min(args.num_envs, args.steps, args.every, *args.caps) < 1 or not args.action_std >= 0:
        parser.error("--num-envs, --steps, --every and --caps: expected positive integers; --action-std: a number >= 0")
    model, states = record_states(args.task, args.num_envs, args.steps, args.action_std, args.every)
    own = int(model.opt.iterations)
    reference, used = step_once(model, states, own)
    # Free joint: linear (m/s) and angular (rad/s) base velocity; then the joints (rad/s).
    step_change = np.abs(reference - states["qvel"])
    rows = {}
    for cap in sorted(set(args.caps)):
        capped, _ = step_once(model, states, cap)
        error = np.abs(capped - reference)
        binds = used > cap
        rows[str(cap)] = {
            "states_where_the_cap_binds": round(float(binds.mean()), 5),
            "base_lin_vel_error_mps": {"median": float(np.median(error[:, :3].max(1))),
                                       "p99": float(np.quantile(error[:, :3].max(1), 0.99)),
                                       "max": float(error[:, :3].max())},
            "joint_vel_error_radps": {"median": float(np.median(error[:, 6:].max(1))),
                                      "p99": float(np.quantile(error[:, 6:].max(1), 0.99)),
                                      "max": float(error[:, 6:].max())},
            "where_it_binds_joint_vel_error_radps_median": float(np.median(error[binds, 6:].max(1))) if binds.any() else 0.0,
        }
    result = write_result(
        args.out, __doc__,
        command=f"python experiments/bench/solver_cap.py --task {args.task} --num-envs {args.num_envs} "
                f"--steps {args.steps} --action-std {args.action_std:g} --caps {' '.join(map(str, args.caps))} "
                f"--every {args.every}",
        model_iterations=own, timestep_s=float(model.opt.timestep), states=int(len(used)),
        reference_iterations_used={"median": float(np.median(used)), "p99": float(np.quantile(used, 0.99)),
                                   "max": int(used.max())},
        step_velocity_change={"base_lin_vel_mps_median": float(np.median(step_change[:, :3].max(1))),
                              "joint_vel_radps_median": float(np.median(step_change[:, 6:].max(1)))},
        caps=rows,
        note="per state the largest error over the base's 3 linear velocities or over the joints; "
             "plain C MuJoCo from the states the env's MuJoCo Warp rollout reached, with the nominal "
             "model (the env's per-world friction and mass draws are not applied to these steps)",
    )
    print(json.dumps({k: result[k] for k in ("reference_iterations_used", "step_velocity_change", "caps")}, indent=1))
    return result


if __name__ == "__main__":
    main()
