"""The batched legged-robot environment: MuJoCo Warp worlds, an actuator model and managers of terms.

Step order: actions -> decimation loop (actuator torque, physics; one captured graph) ->
robot state -> terminations -> rewards -> resets of the finished worlds -> commands ->
interval events -> observations. Resets are masked tensor writes, so a step never reads a
value back to the host.
"""

from __future__ import annotations

import contextlib
import math
from typing import Any

import mujoco
import mujoco_warp as mjw
import numpy as np
import torch
import warp as wp

from legged_lab.actuators import JointActuator
from legged_lab.config import ConfigError
from legged_lab.envs.cfg import EnvCfg, config_error
from legged_lab.envs.managers import EventManager, ObservationManager, RewardManager, TerminationManager
from legged_lab.mdp.commands import VelocityCommand
from legged_lab.sim import capture
from legged_lab.sim.capture import COMPILED_PARTS  # noqa: F401  (imported from here by the bench)
from legged_lab.sim.capture import state_tensors as _tensor_attributes  # noqa: F401  (and by tests)
from legged_lab.sim.scene import build_model, default_qpos, joint_indices
from legged_lab.sim.simulation import Simulation, resolve_device
from legged_lab.utils.math import quat_rotate_inverse

# Largest joint or base speed a healthy world reaches, rad/s or m/s; beyond it the world has blown up.
_BLOWUP_SPEED = 1.0e3
# Per-step decay of the running per-episode statistics that are logged.
_EPISODE_STAT_DECAY = 0.99
# Tensors that ``update_state`` recomputes from scratch every step; any other tensor attribute
# must be updated in place, or a captured step would keep reading the tensor of the capture.
_DERIVED_STATE = ("base_pos_w", "base_quat_w", "base_lin_vel_w", "base_lin_vel_b", "base_ang_vel_b",
                  "projected_gravity_b", "joint_pos", "joint_vel", "joint_torque", "body_contact", "feet_contact",
                  "feet_pos_w")


class LeggedEnv:
    """``cfg.num_envs`` robots stepped together on one device."""

    def __init__(self, cfg: EnvCfg, device: str | None = None, seed: int = 0):
        self.cfg = cfg
        self.robot = cfg.robot
        self.device = torch.device(resolve_device(device))
        self.seed = seed
        torch.manual_seed(seed)
        self.num_envs = cfg.num_envs
        self._build_simulation()
        self._read_joints()
        if (error := config_error(cfg)) is not None:
            raise ValueError(error)
        self._build_actuator()
        self._read_bodies()
        self._check_added_mass()
        self._allocate_buffers()
        self._build_managers()
        self._start_worlds()
        self._prepare_stepping()

    def _tensor(self, x, dtype: torch.dtype = torch.float32) -> torch.Tensor:
        return torch.as_tensor(np.asarray(x), dtype=dtype, device=self.device)

    def _build_simulation(self) -> None:
        """The scene's MjModel (robot, terrain, actuators) and its MuJoCo Warp worlds; the time steps."""
        cfg, robot = self.cfg, self.cfg.robot
        self.mj_model: mujoco.MjModel = build_model(robot, cfg.scene, cfg.terrain)
        # A solver limit the user set is expected to bind; Health/solver_limit_worlds counts it.
        capped = cfg.scene.solver_iterations is not None or cfg.scene.solver_ls_iterations is not None
        self.sim = Simulation(self.mj_model, cfg.num_envs, str(self.device), robot.nconmax, robot.njmax,
                              tuple(cfg.randomized_fields), warn_solver_limit=not capped)
        self.physics_dt = float(self.mj_model.opt.timestep)
        self.decimation = cfg.decimation
        self.dt = self.physics_dt * cfg.decimation
        self.max_episode_length = int(math.ceil(cfg.episode_length_s / self.dt))

    def _read_joints(self) -> None:
        """The actuated joints' addresses in qpos/qvel, default pose, gains and limits, (num_joints,) each."""
        robot, m, as_t = self.cfg.robot, self.mj_model, self._tensor
        self.joint_names = list(robot.joint_names)
        self.num_joints = len(self.joint_names)
        qadr, vadr = joint_indices(m, self.joint_names)
        self.joint_qpos_idx, self.joint_qvel_idx = as_t(qadr, torch.long), as_t(vadr, torch.long)
        self.default_joint_pos = as_t(robot.per_joint(robot.default_joint_pos, "default_joint_pos"))
        self.kp = as_t(robot.per_joint(robot.kp, "kp"))
        self.kd = as_t(robot.per_joint(robot.kd, "kd"))
        self.torque_limit = as_t(robot.per_joint(robot.torque_limit, "torque_limit"))
        self.velocity_limit = as_t(robot.per_joint(robot.velocity_limit, "velocity_limit"))
        ids = [m.joint(n).id for n in self.joint_names]
        # MuJoCo stores (0, 0) as the range of an unlimited joint (a continuous knee); read as no limit.
        limited = m.jnt_limited[ids].astype(bool)
        lo, hi = np.where(limited, m.jnt_range[ids, 0], -np.inf), np.where(limited, m.jnt_range[ids, 1], np.inf)
        self.joint_pos_limits = as_t(np.stack([lo, hi], axis=-1))
        """(num_joints, 2) lower and upper joint range, rad; -inf and inf for an unlimited joint."""
        self.action_scale = self.cfg.actions.scale if self.cfg.actions.scale is not None else robot.action_scale

    def _build_actuator(self) -> None:
        """The joint actuator model, with the actuator-level effects of the robot's calibration."""
        robot, act = self.cfg.robot, self.cfg.actuator
        no_load = self.velocity_limit * act.no_load_speed_scale if act.type == "dc_motor" else math.inf
        calibrated_delay = [0]
        if robot.calibration:
            from legged_lab.calibration import actuator_effects, apply_actuator_effects, load_calibration

            effects = load_calibration(robot.calibration, robot)
            calibrated_delay = actuator_effects(effects, self.joint_names, self.physics_dt).get("delay_steps", [0])
        max_delay = max([act.max_delay_steps, act.delay_steps[1], *calibrated_delay])
        self.actuator = JointActuator(self.num_envs, self.num_joints, self.device, self.kp, self.kd,
                                      self.torque_limit, no_load, max_delay)
        if robot.calibration:
            # The model-level effects went into the scene; these are the actuator-level ones.
            apply_actuator_effects(self.actuator, effects, self.joint_names, self.physics_dt)
        self._nominal_actuator = {k: v.clone() for k, v in self.actuator.params.items()}

    def _read_bodies(self) -> None:
        """The base (with its free joint), the feet, the bodies allowed to touch the ground, the default qpos."""
        robot, m, as_t = self.cfg.robot, self.mj_model, self._tensor
        base_id = m.body(robot.base_body).id
        jnt = m.body_jntadr[base_id]
        if m.body_jntnum[base_id] != 1 or m.jnt_type[jnt] != mujoco.mjtJoint.mjJNT_FREE:
            raise ValueError(f"robot {robot.name!r}: base body {robot.base_body!r} needs a free joint")
        self.base_qpos_adr, self.base_qvel_adr = int(m.jnt_qposadr[jnt]), int(m.jnt_dofadr[jnt])
        self.base_body_id = base_id
        self.foot_body_ids = as_t([m.body(b).id for b in robot.foot_bodies], torch.long)
        allowed = {m.body(b).id for b in robot.allowed_contact_bodies} | {0}
        self.illegal_contact_body_mask = as_t([i not in allowed for i in range(m.nbody)], torch.bool)
        self.ground_geom_id = m.geom("ground").id
        self.default_qpos = as_t(default_qpos(m, robot))
        self.gravity_w = torch.tensor([0.0, 0.0, -1.0], device=self.device).expand(self.num_envs, 3)

    def _check_added_mass(self) -> None:
        """A ``ConfigError`` for an ``added_mass_range`` that leaves the base a mass <= 0: MuJoCo
        would divide by it, every world would go non-finite and reset every step."""
        base_mass = float(self.mj_model.body_mass[self.base_body_id])
        for name, term in self.cfg.events.items():
            added = (term.params or {}).get("added_mass_range")
            if isinstance(added, (tuple, list)) and len(added) == 2 and not base_mass + added[0] > 0:
                raise ConfigError(f"env.events.{name}.params.added_mass_range: the base body {self.robot.base_body!r} "
                                  f"weighs {base_mass:.4g} kg, so adding {list(added)} kg leaves it no mass; expected "
                                  f"a low end above {-base_mass:.4g} kg")

    def _allocate_buffers(self) -> None:
        """The env's per-world state, (num_envs, ...) each, and its health counters."""
        n, j, dev, m = self.num_envs, self.num_joints, self.device, self.mj_model
        self.actions = torch.zeros(n, j, device=dev)
        self.last_actions = torch.zeros(n, j, device=dev)
        self.joint_pos_target = self.default_joint_pos.expand(n, j).clone()
        self._episode_length_buf = torch.zeros(n, dtype=torch.long, device=dev)
        self.reset_buf = torch.zeros(n, dtype=torch.bool, device=dev)
        self.reset_qpos = self.default_qpos.expand(n, -1).clone()
        self.reset_qvel = torch.zeros(n, m.nv, device=dev)
        self.last_joint_vel = torch.zeros(n, j, device=dev)
        nf = len(self.cfg.robot.foot_bodies)
        self.feet_air_time = torch.zeros(n, nf, device=dev)
        self.feet_contact_time = torch.zeros(n, nf, device=dev)
        self.last_feet_air_time = torch.zeros(n, nf, device=dev)
        self.feet_first_contact = torch.zeros(n, nf, dtype=torch.bool, device=dev)
        self.nonfinite_count = torch.zeros((), device=dev)
        """World-steps reset because their state went NaN/inf or blew up."""
        self.nonfinite_action_count = torch.zeros((), device=dev)
        """World-steps whose actions held a NaN or inf (zeroed before the actuators, so counted here)."""
        self._overflowed = torch.zeros(n, dtype=torch.bool, device=dev)
        self.overflow_count = torch.zeros((), device=dev)
        """World-steps whose contact or constraint buffers overflowed (the flags are cleared every step)."""
        self._solver_limited = torch.zeros(n, dtype=torch.bool, device=dev)
        self.solver_limit_count = torch.zeros((), device=dev)
        """World-steps in which the constraint solver stopped at its iteration limit (not an overflow)."""
        self._lin_err_window = torch.zeros(2, device=dev)
        self.all_worlds = torch.ones(n, dtype=torch.bool, device=dev)
        self._reset_mask_wp = wp.from_torch(self.reset_buf, dtype=wp.bool)
        self._skip_idle_sim_reset = self.device.type == "cpu"
        """Skip MuJoCo Warp's reset when no world resets (see ``_reset_worlds``); CPU only."""

    def _build_managers(self) -> None:
        """The command, the event, reward and termination managers, and the logged episode statistics."""
        cfg, dev = self.cfg, self.device
        self.learners: dict[str, Any] = {}
        """Parts of the task that learn beside the policy (e.g. a motion prior's discriminator): objects
        with ``update() -> dict[str, float]`` (called by the runner after every PPO update, outside the
        step), ``state_dict()`` and ``load_state_dict()`` (kept in the checkpoints)."""
        self.command = (cfg.command_class or VelocityCommand)(self, cfg.commands)
        self.update_state()
        self.events = EventManager(self, cfg.events)
        self.rewards = RewardManager(self, cfg.rewards)
        self.terminations = TerminationManager(self, cfg.terminations)
        # One row per logged episode quantity: (decayed total, decayed count of ended episodes).
        self._episode_stat_keys = (list(self.rewards.episode_sums) + ["length_s"]
                                   + [f"done_{k}" for k in self.terminations.term_dones])
        self._episode_stats = torch.zeros(len(self._episode_stat_keys), 2, device=dev)
        self._episode_stat_scale = torch.tensor([1.0 / cfg.episode_length_s] * len(self.rewards.episode_sums)
                                                + [self.dt] + [1.0] * len(self.terminations.term_dones), device=dev)

    def _start_worlds(self) -> None:
        """Startup events, the physics graph, the first reset of every world and its observations."""
        cfg = self.cfg
        self.events.apply("startup", self.all_worlds)
        self.sim.commit_fields()
        if cfg.capture_graph:
            self.sim.capture_physics()
        self._reset_worlds(self.all_worlds)
        self.update_state()
        self.observations = ObservationManager(self, cfg.observations)
        self.obs = self.observations.compute()
        """{group: (num_envs, dim)}, overwritten in place by every step."""

    def _prepare_stepping(self) -> None:
        """The step's input and output buffers, and the state of its capture and compilation."""
        cfg, n, j, dev = self.cfg, self.num_envs, self.num_joints, self.device
        self.reward_buf = torch.zeros(n, device=dev)
        self.done_buf = torch.zeros(n, dtype=torch.bool, device=dev)
        self._actions_in = torch.zeros(n, j, device=dev)
        self._log_keys = list(self._logs())
        self._log_buf = torch.zeros(len(self._log_keys), device=dev)
        self._step_graph = None
        self._hold_graph = False
        self._graph_attrs: dict[str, torch.Tensor] = {}
        self._eager_steps = 0
        self._capture_wanted = cfg.capture_graph and cfg.capture_step and self.device.type == "cuda"
        self._capture_record = self.device.type == "cuda"
        """False only in tests: the 'captured' step then replays the parts as plain functions."""
        if cfg.compile_step and self.device.type == "cuda":
            capture.compile_parts(self)

    # --- rsl-rl-facing attributes --------------------------------------------------------------
    @property
    def episode_length_buf(self) -> torch.Tensor:
        return self._episode_length_buf

    @episode_length_buf.setter
    def episode_length_buf(self, value: torch.Tensor) -> None:
        self._episode_length_buf.copy_(value)

    @property
    def num_actions(self) -> int:
        return self.num_joints

    # --- the step ---------------------------------------------------------------------------------
    def step(self, actions: torch.Tensor):
        """Advance every world by one policy step.

        ``actions`` (num_envs, num_joints). Returns ``(obs, reward, done, extras)`` with obs a dict
        of groups, reward (num_envs,), done (num_envs,) bool, and extras holding ``time_outs``
        and ``log``; all are fresh tensors (the env's own buffers are overwritten next step).
        """
        with torch.inference_mode():
            self._actions_in.copy_(actions)
            if self._step_graph is None and self._capture_wanted and self._eager_steps == capture.CAPTURE_AFTER_STEPS:
                self._step_graph = capture.capture_step(self, _DERIVED_STATE)
            if self._step_graph is not None and not self._hold_graph:
                self._step_graph.replay()
            else:
                self._step_body()
                self._eager_steps += 1
        return self._outputs()

    def _step_body(self) -> None:
        """The whole step over the env's own buffers, so that it can be captured and replayed."""
        self._pre_physics()
        for _ in range(self.decimation):
            self._actuator_substep()
            self.sim.physics_step()
        self._post_physics()

    def _pre_physics(self) -> None:
        self.last_actions.copy_(self.actions)
        self.nonfinite_action_count += (~torch.isfinite(self._actions_in)).any(-1).sum()
        self.actions.copy_(self._actions_in.clamp(-self.cfg.actions.clip, self.cfg.actions.clip))
        torch.nan_to_num_(self.actions, nan=0.0, posinf=0.0, neginf=0.0)
        self.joint_pos_target.copy_(self.default_joint_pos + self.action_scale * self.actions)
        self.actuator.set_command(self.joint_pos_target, tau_ff=None)
        self.last_joint_vel.copy_(self.sim.qvel[:, self.joint_qvel_idx])

    def _actuator_substep(self) -> None:
        """The actuator law at the physics rate: torque from the joint state into ``ctrl``."""
        tau = self.actuator.compute(self.sim.qpos[:, self.joint_qpos_idx], self.sim.qvel[:, self.joint_qvel_idx])
        self.sim.ctrl.copy_(tau)

    def _post_physics(self) -> None:
        self._evaluate_step()
        self._reset_worlds(self.done_buf)
        self._prepare_next_step()

    def _evaluate_step(self) -> None:
        """State, terminations, rewards and episode logs of the step just simulated (pure torch)."""
        nonfinite = self._nonfinite_worlds()
        self._overflowed.copy_(self.sim.overflowed())
        self.overflow_count += self._overflowed.sum()
        self._solver_limited.copy_(self.sim.solver_limited())
        self.solver_limit_count += self._solver_limited.sum()
        self.sim.clear_overflow()
        self.update_state()
        self._update_feet_timers()
        self._episode_length_buf += 1
        done = self.terminations.compute() | nonfinite
        self.terminations.terminated |= nonfinite
        reward = self.rewards.compute(self.dt)
        self.reward_buf.copy_(torch.where(nonfinite, torch.zeros_like(reward), torch.nan_to_num(reward)))
        self.nonfinite_count += nonfinite.sum()
        self.done_buf.copy_(done)
        self._log_episodes(done)

    def _prepare_next_step(self) -> None:
        """Commands, interval events and the observations the policy acts on next (pure torch)."""
        self.command.step(self.dt)
        self.events.apply("interval", self.all_worlds, self.dt)
        self.update_state(contacts=False)
        self._write_obs(self.observations.compute())
        self._write_logs()

    def _outputs(self):
        obs = {k: v.clone() for k, v in self.obs.items()}
        logs = self._log_buf.clone()
        extras = {"time_outs": self.terminations.time_outs.clone(),
                  "log": {k: logs[i] for i, k in enumerate(self._log_keys)}}
        return obs, self.reward_buf.clone(), self.done_buf.clone(), extras

    def _write_obs(self, obs: dict[str, torch.Tensor]) -> None:
        for k, v in obs.items():
            self.obs[k].copy_(v)

    @contextlib.contextmanager
    def stepping_uncaptured(self):
        """Step eagerly even once the step is captured; see :func:`legged_lab.sim.capture.stepping_uncaptured`."""
        with capture.stepping_uncaptured(self):
            yield

    def _derived_names(self) -> set[str]:
        return set(_DERIVED_STATE) | set(getattr(self.command, "derived_attributes", ()))

    def get_observations(self) -> dict[str, torch.Tensor]:
        return {k: v.clone() for k, v in self.obs.items()}

    # --- state -----------------------------------------------------------------------------------
    def update_state(self, contacts: bool = True) -> None:
        """Robot state the terms read, from qpos/qvel and contacts: each (num_envs, ...).

        ``contacts=False`` refreshes only what qpos/qvel give (after a reset, before the
        observations), since contact arrays are not recomputed until the next physics step."""
        qpos, qvel = self.sim.qpos, self.sim.qvel
        b, v = self.base_qpos_adr, self.base_qvel_adr
        self.base_pos_w = qpos[:, b : b + 3]
        self.base_quat_w = qpos[:, b + 3 : b + 7]
        self.base_lin_vel_w = qvel[:, v : v + 3]
        self.base_lin_vel_b = quat_rotate_inverse(self.base_quat_w, self.base_lin_vel_w)
        # MuJoCo's free joint keeps angular velocity in the body frame already.
        self.base_ang_vel_b = qvel[:, v + 3 : v + 6]
        self.projected_gravity_b = quat_rotate_inverse(self.base_quat_w, self.gravity_w)
        self.joint_pos = qpos[:, self.joint_qpos_idx]
        self.joint_vel = qvel[:, self.joint_qvel_idx]
        self.joint_torque = self.actuator.tau
        if not contacts:
            return
        self.body_contact = self.sim.body_ground_contact(self.ground_geom_id, self.cfg.contact_threshold)
        self.feet_contact = self.body_contact[:, self.foot_body_ids]
        self.feet_pos_w = self.sim.xpos[:, self.foot_body_ids]

    def _update_feet_timers(self) -> None:
        """Air and contact time of each foot, (num_envs, num_feet) s; once per policy step."""
        contact = self.feet_contact
        self.feet_first_contact.copy_((self.feet_air_time > 0) & contact)
        self.last_feet_air_time.copy_(torch.where(self.feet_first_contact, self.feet_air_time, self.last_feet_air_time))
        self.feet_air_time.copy_(torch.where(contact, torch.zeros_like(self.feet_air_time), self.feet_air_time + self.dt))
        self.feet_contact_time.copy_(torch.where(contact, self.feet_contact_time + self.dt,
                                                 torch.zeros_like(self.feet_contact_time)))

    def _nonfinite_worlds(self) -> torch.Tensor:
        """(num_envs,) bool: worlds whose state went NaN/inf or blew up; they are reset this step."""
        qpos, qvel = self.sim.qpos, self.sim.qvel
        bad = ~torch.isfinite(qpos).all(-1) | ~torch.isfinite(qvel).all(-1) | (qvel.abs() > _BLOWUP_SPEED).any(-1)
        # Scrub so that terms computed before the reset stay finite.
        torch.nan_to_num_(qpos, nan=0.0, posinf=0.0, neginf=0.0)
        qvel.copy_(torch.where(bad.unsqueeze(-1), torch.zeros_like(qvel), qvel))
        return bad

    # --- resets ----------------------------------------------------------------------------------
    def _reset_worlds(self, mask: torch.Tensor) -> None:
        """Reset the worlds in ``mask`` (num_envs,) bool with masked writes (no host sync)."""
        self.reset_buf.copy_(mask)
        # On the CPU a call costs ~5 ms of Warp's host work even when no world resets, and reading
        # the mask costs nothing there; on the GPU it is a few kernels of the captured step, where
        # reading the mask would be a host sync. The torch part always runs: it draws random
        # numbers, and skipping it would change the random stream of later resets.
        if not self._skip_idle_sim_reset or bool(mask.any()):
            with self.sim._scope():
                mjw.reset_data(self.sim.model, self.sim.data, reset=self._reset_mask_wp)
        self._reset_state()
        self.sim.commit_fields()

    def _reset_state(self) -> None:
        """The pure-torch part of a reset, of the worlds in ``reset_buf``: start states, commands,
        reset events and the env's own buffers. It takes no argument so that one compiled function
        serves the step's resets and ``reset()`` alike."""
        mask = self.reset_buf
        self.reset_qpos.copy_(self.default_qpos.expand_as(self.reset_qpos))
        self.reset_qvel.zero_()
        self.command.resample(mask)
        self.events.apply("reset", mask)
        m = mask.unsqueeze(-1)
        self.sim.qpos.copy_(torch.where(m, self.reset_qpos, self.sim.qpos))
        self.sim.qvel.copy_(torch.where(m, self.reset_qvel, self.sim.qvel))
        self.actions.masked_fill_(m, 0.0)
        self.last_actions.masked_fill_(m, 0.0)
        self.joint_pos_target.copy_(torch.where(m, self.reset_qpos[:, self.joint_qpos_idx], self.joint_pos_target))
        self.actuator.set_command(self.joint_pos_target)
        self.actuator.reset(mask)
        self.last_joint_vel.copy_(torch.where(m, self.reset_qvel[:, self.joint_qvel_idx], self.last_joint_vel))
        for buf in (self.feet_air_time, self.feet_contact_time, self.last_feet_air_time):
            buf.masked_fill_(m, 0.0)
        self._episode_length_buf.masked_fill_(mask, 0)
        for value in self.rewards.episode_sums.values():
            value.masked_fill_(mask, 0.0)

    def reset(self) -> dict[str, torch.Tensor]:
        with torch.inference_mode():
            self._reset_worlds(self.all_worlds)
            self.update_state()
            self._write_obs(self.observations.compute())
            capture.restore_graph_attrs(self)
        return {k: v.clone() for k, v in self.obs.items()}

    # --- logging ---------------------------------------------------------------------------------
    def _log_episodes(self, done: torch.Tensor) -> None:
        """Running per-episode means over the episodes that end now (decayed, so no host sync).

        All quantities are reduced over the worlds in one kernel: on the GPU each separate
        reduction of a (num_envs,) vector is one small kernel whose time grows with the worlds."""
        weight = done.float()
        per_env = torch.stack([*self.rewards.episode_sums.values(), self._episode_length_buf.float(),
                               *(d.float() for d in self.terminations.term_dones.values())])
        totals = (per_env * weight).sum(dim=1) * self._episode_stat_scale
        self._episode_stats.mul_(_EPISODE_STAT_DECAY)
        self._episode_stats[:, 0] += totals
        self._episode_stats[:, 1] += weight.sum()

    def _write_logs(self) -> None:
        """All logged scalars in one buffer, so handing them out costs one copy."""
        self._log_buf.copy_(torch.stack(list(self._logs().values())))

    def _logs(self) -> dict[str, torch.Tensor]:
        logs = {}
        means = self._episode_stats[:, 0] / self._episode_stats[:, 1].clamp_min(1e-6)
        for i, k in enumerate(self._episode_stat_keys):
            group = "Episode_Termination" if k.startswith("done_") else "Episode_Reward"
            name = k[5:] if k.startswith("done_") else k
            logs[f"{group}/{name}"] = means[i]
        cmd = self.command.command
        lin_err = (cmd[:, :2] - self.base_lin_vel_b[:, :2]).norm(dim=-1).mean()
        self._lin_err_window[0] += lin_err
        self._lin_err_window[1] += 1.0
        logs["Metrics/lin_vel_error_mps"] = lin_err
        logs["Metrics/ang_vel_error_radps"] = (cmd[:, 2] - self.base_ang_vel_b[:, 2]).abs().mean()
        logs["Health/nonfinite_resets"] = self.nonfinite_count.float()
        logs["Health/nonfinite_actions"] = self.nonfinite_action_count.float()
        logs["Health/overflow_worlds"] = self._overflowed.float().sum()
        logs["Health/solver_limit_worlds"] = self._solver_limited.float().sum()
        return logs

    # --- helpers for terms and tools ----------------------------------------------------------------
    def observation_layout(self, group: str = "policy") -> list[dict]:
        return self.observations.layout(group)

    def tracking_error_window(self) -> torch.Tensor:
        """Mean linear-velocity tracking error (m/s) over the steps since the last call."""
        value = self._lin_err_window[0] / self._lin_err_window[1].clamp_min(1.0)
        self._lin_err_window.zero_()
        return value

    def check_health(self) -> dict[str, int]:
        """Host-side check, for reset boundaries and logging only (it synchronizes).

        Counted since construction, in world-steps: ``overflow_worlds`` with overflowed buffers,
        ``solver_limit_worlds`` whose solver stopped at its iteration limit, ``nonfinite_resets``
        reset for a NaN/inf or blown-up state, ``nonfinite_actions`` given a NaN or inf action
        (which the step zeroes, so a broken policy would look healthy without it)."""
        overflow = int(self.overflow_count.item())
        return {"overflow_worlds": overflow, "solver_limit_worlds": int(self.solver_limit_count.item()),
                "nonfinite_resets": int(self.nonfinite_count.item()),
                "nonfinite_actions": int(self.nonfinite_action_count.item()),
                "max_contacts": int(self.sim.nacon.max().item()), "contact_capacity": self.sim.contact_dist.shape[0]}
