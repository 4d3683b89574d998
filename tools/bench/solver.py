"""How much work the constraint solver does in a physics step, and what capping its iterations costs.

MuJoCo Warp solves all worlds in one loop that runs until the last world converges, so a physics
step costs about the *largest* iteration count over the worlds, not the mean. ``solver_work`` counts
them along a rollout; ``record_states`` and ``cap_effect`` replay states of a rollout in plain C
MuJoCo with and without a cap on ``opt.iterations``. Diagnostics, not timed: they copy to the host
after each physics launch.
"""

from __future__ import annotations

import contextlib

import mujoco
import numpy as np
import torch

from legged_lab.runner import load_run_cfg, make_env


@contextlib.contextmanager
def physics_hook(sim, hook):
    """Within the block each physics launch of the env step goes through ``hook(physics_step)``,
    which must call it once; the env's own step is put back afterwards."""
    physics_step = sim.physics_step
    sim.physics_step = lambda: hook(physics_step)
    try:
        yield
    finally:
        sim.physics_step = physics_step


def gaussian_actions(env, steps: int, action_std: float, seed: int):
    """``steps`` seeded action batches (num_envs, num_actions) drawn from N(0, action_std^2), policy
    action units: 0 is the bench's zero policy, 1 about PPO's sampling in its first iterations."""
    generator = torch.Generator(device=env.device).manual_seed(seed)
    for _ in range(steps):
        yield action_std * torch.randn(env.num_envs, env.num_actions, device=env.device, generator=generator)


def solver_work(task: str, num_envs: int, steps: int, device: str, action_std: float = 0.0, seed: int = 0) -> dict:
    """Per-physics-step solver statistics of ``steps`` env steps of ``task`` under actions drawn from
    N(0, action_std^2) (0: the zero policy): iterations (mean over worlds, and the largest world's
    quantiles), how often a world needs more than 10 or 20, constraint rows and active contacts."""
    env = make_env(load_run_cfg([f"task={task}", f"device={device}", f"env.num_envs={num_envs}", f"seed={seed}"]))
    sim = env.sim
    niter, nefc, nacon = [], [], []

    def recorded_step(physics_step):
        physics_step()
        niter.append(torch.from_numpy(sim.data.solver_niter.numpy().copy()))
        nefc.append(torch.from_numpy(sim.data.nefc.numpy().copy()))
        nacon.append(int(sim.data.nacon.numpy()[0]))

    with physics_hook(sim, recorded_step):
        env.reset()
        for actions in gaussian_actions(env, steps, action_std, seed):
            env.step(actions)
    iterations = torch.stack(niter).float()  # (physics steps, num_envs)
    rows = torch.stack(nefc).float()
    worst = iterations.max(dim=1).values
    q = torch.tensor([0.5, 0.9, 0.99])

    def quantiles(x: torch.Tensor) -> dict:
        return dict(zip(("median", "p90", "p99"), [round(v, 2) for v in torch.quantile(x, q).tolist()]))

    return {
        "task": task, "action_std": action_std, "num_envs": num_envs, "env_steps": steps, "physics_steps": len(niter),
        "timestep_s": float(env.mj_model.opt.timestep), "solver_iterations_cap": int(env.mj_model.opt.iterations),
        "episode_length_s": float(env.cfg.episode_length_s),
        "iterations_mean_over_worlds": round(iterations.mean().item(), 3),
        "iterations_max_over_worlds": quantiles(worst) | {"mean": round(worst.mean().item(), 3)},
        # what a 10- or 20-iteration cap (mjlab's velocity tasks use 10) would cut off
        "world_steps_over_10_iterations": round((iterations > 10).float().mean().item(), 5),
        "world_steps_over_20_iterations": round((iterations > 20).float().mean().item(), 5),
        "steps_with_a_world_over_10": round((worst > 10).float().mean().item(), 4),
        "constraint_rows_per_world": {"mean": round(rows.mean().item(), 2)},
        "active_contacts_all_worlds": {"mean": round(sum(nacon) / len(nacon), 1)},
    }


def record_states(task: str, num_envs: int, steps: int, action_std: float, every: int, seed: int = 0):
    """The env's model and its physics states (qpos, qvel, ctrl, qacc_warmstart; each (num_states, n))
    taken before every ``every``-th physics step of a seeded CPU rollout."""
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
    """(qvel after one mj_step from each state (num_states, nv), solver iterations used (num_states,))
    with ``model.opt.iterations`` set to ``iterations``."""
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


def cap_effect(model: mujoco.MjModel, states: dict, caps) -> dict:
    """What each cap on the solver's iterations changes in one step from each of ``states``, against
    the model's own limit: how often it binds, and the velocity difference it leaves (per state the
    largest over the base's 3 linear velocities, m/s, or over the joints, rad/s), beside the
    velocity change of the uncapped step itself."""
    own = int(model.opt.iterations)
    reference, used = step_once(model, states, own)
    # Free joint: linear (m/s) and angular (rad/s) base velocity; then the joints (rad/s).
    step_change = np.abs(reference - states["qvel"])
    rows = {}
    for cap in sorted(set(caps)):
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
    model.opt.iterations = own
    return {"model_iterations": own, "timestep_s": float(model.opt.timestep), "states": int(len(used)),
            "reference_iterations_used": {"median": float(np.median(used)), "p99": float(np.quantile(used, 0.99)),
                                          "max": int(used.max())},
            "step_velocity_change": {"base_lin_vel_mps_median": float(np.median(step_change[:, :3].max(1))),
                                     "joint_vel_radps_median": float(np.median(step_change[:, 6:].max(1)))},
            "caps": rows}
