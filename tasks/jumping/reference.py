"""Per-world jump state of the jump task: which verified jump each world imitates, and where in it.

The jump library (``tools.warmstart.export`` writes it; plain numpy, no CasADi or Pinocchio
needed) holds J jumps of up to T frames at the policy rate. On the device each field is one
(J * T, ...) tensor; world w follows row ``jump[w] * T + k[w]``. ``resample`` draws a jump for
each masked world and rewinds it to frame 0 (take-off preparation: standing, just before the
push), and moves that world's obstacle box to the jump's obstacle; ``step`` advances ``k``. All are
masked tensor writes, so the env step stays free of host syncs and can be graph-captured.

Timing (env order: physics -> terminations -> rewards -> resets -> ``step(dt)`` -> observations):
frame ``k`` is the state at the start of the current control step, the tracking rewards compare
the state after physics with frame ``k + 1``, and the torque reward compares the torque applied
over the step with frame ``k``'s torque.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import torch

from legged_lab.config import ConfigError

if TYPE_CHECKING:
    from legged_lab.envs.env import LeggedEnv

REPO_ROOT = Path(__file__).resolve().parents[2]
OBSTACLE_GEOM = "jump_obstacle"
OBSTACLE_HALF_HEIGHT = 0.25  # m: the box is this tall / 2 and is lowered into the ground to the jump's height
OBSTACLE_DEPTH = 0.08  # m, along x (tools.trajopt.command.OBSTACLE_DEPTH)
OBSTACLE_HALF_WIDTH = 1.0  # m, along y
PARKED_Z = -1.0  # m: centre height of the box in worlds whose jump has no obstacle (buried)


@dataclass
class JumpCommandCfg:
    """Settings of the jump state (``EnvCfg.commands`` of the jump tasks)."""

    library: str = ""
    """Jump library (.npz of ``python -m tools.warmstart export``); relative paths are taken from the
    repository root."""
    max_jumps: int = 0
    """Use only the first this many jumps of the library (0: all)."""


def resolve(path: str) -> Path:
    p = Path(path)
    return p if p.is_absolute() else REPO_ROOT / p


class JumpLibrary:
    """The jumps of one library file as numpy arrays (``arrays``) and their metadata (``meta``)."""

    FIELDS = ("qpos", "qvel", "joint_torque", "feet_pos", "contact")

    def __init__(self, path: str, max_jumps: int = 0):
        p = resolve(path)
        if not p.is_file():
            raise ConfigError(f"env.commands.library: jump library {str(p)!r} not found "
                             f"(make one with python -m tools.warmstart export)")
        try:
            z = np.load(p)
        except (ValueError, OSError, EOFError) as e:  # not an .npz at all (numpy's message says pickles)
            raise ConfigError(f"env.commands.library: {p} is not a jump library (.npz of python -m "
                              f"tools.warmstart export): {type(e).__name__}") from None
        with z:
            missing = [k for k in ("commands", "length", "plan_duration", "meta", *self.FIELDS) if k not in z.files]
            if missing:
                raise ConfigError(f"env.commands.library: {p} lacks {missing}; not a jump library")
            n = len(z["commands"]) if max_jumps <= 0 else min(max_jumps, len(z["commands"]))
            self.arrays = {k: np.asarray(z[k][:n]) for k in z.files if k != "meta"}
            self.meta = json.loads(str(z["meta"]))
        self.path = p
        self.num_jumps, self.num_frames = self.arrays["qpos"].shape[:2]


class JumpReference:
    """``command_class`` of the jump tasks.

    Attributes (device tensors): ``command`` (num_envs, 5) the jump command of each world
    (distance m, yaw rad, obstacle height m, jump m, final yaw rad); ``jump`` (num_envs,) long;
    ``k`` (num_envs,) long frame index; ``episodes`` / ``successes`` () float counters of ended
    episodes and successful landings (read them between steps); ``last_success`` (num_envs,) bool
    verdict of each world's last ended episode.
    """

    def __init__(self, env: LeggedEnv, cfg: JumpCommandCfg):
        self.env, self.cfg = env, cfg
        if cfg.max_jumps < 0:
            raise ConfigError(f"env.commands.max_jumps: expected 0 (all jumps) or a positive count, got {cfg.max_jumps}")
        lib = self.library = JumpLibrary(cfg.library, cfg.max_jumps)
        meta = lib.meta
        if meta.get("robot") != env.robot.name:
            raise ConfigError(f"env.commands.library: {lib.path} holds {meta.get('robot')!r} jumps, the env's robot is "
                             f"{env.robot.name!r}")
        for key, value in (("control_dt", env.dt), ("physics_dt", env.physics_dt)):
            if abs(float(meta[key]) - value) > 1e-9:
                raise ConfigError(f"env.commands.library: {lib.path} was sampled at {key}={meta[key]} s, the env runs at "
                                 f"{value} s (env.decimation x env.scene.timestep must match)")
        if lib.arrays["qpos"].shape[-1] != env.mj_model.nq:
            raise ConfigError(f"env.commands.library: {lib.path} qpos has {lib.arrays['qpos'].shape[-1]} entries, "
                             f"the scene has nq={env.mj_model.nq}")
        dev, n = env.device, env.num_envs
        a = lib.arrays
        flat = lambda x: torch.as_tensor(x.reshape(lib.num_jumps * lib.num_frames, *x.shape[2:]), dtype=torch.float32,
                                         device=dev)
        self.qpos_ref, self.qvel_ref = flat(a["qpos"]), flat(a["qvel"])
        self.torque_ref, self.feet_ref, self.contact_ref = flat(a["joint_torque"]), flat(a["feet_pos"]), flat(a["contact"])
        self.T = lib.num_frames
        self.length = torch.as_tensor(a["length"], dtype=torch.long, device=dev)
        self.plan_duration = torch.as_tensor(a["plan_duration"], dtype=torch.float32, device=dev)
        self.library_commands = torch.as_tensor(a["commands"], dtype=torch.float32, device=dev)
        last = (torch.arange(lib.num_jumps, device=dev) * self.T + self.length - 1)
        b = env.base_qpos_adr
        self.final_base_xy = self.qpos_ref[last, b : b + 2]
        self.final_yaw = self.library_commands[:, 4]
        self.command = torch.zeros(n, 5, device=dev)
        self.jump = torch.zeros(n, dtype=torch.long, device=dev)
        self.k = torch.zeros(n, dtype=torch.long, device=dev)
        self.episodes = torch.zeros((), device=dev)
        self.successes = torch.zeros((), device=dev)
        self.last_success = torch.zeros(n, dtype=torch.bool, device=dev)
        self.ended = torch.zeros(n, dtype=torch.bool, device=dev)
        m = env.mj_model
        self.obstacle_geom = m.geom(OBSTACLE_GEOM).id if OBSTACLE_GEOM in [m.geom(i).name for i in range(m.ngeom)] else -1
        self._mocap_pos, self._mocap_id = None, -1
        if self.obstacle_geom >= 0:
            import warp as wp

            self._mocap_id = int(m.body_mocapid[m.geom_bodyid[self.obstacle_geom]])
            self._mocap_pos = wp.to_torch(env.sim.data.mocap_pos)  # (num_envs, nmocap, 3), written in place
        c = self.library_commands
        x_centre = c[:, 0] + OBSTACLE_DEPTH / 2
        z_centre = torch.where(c[:, 2] > 0, c[:, 2] - OBSTACLE_HALF_HEIGHT, torch.full_like(c[:, 2], PARKED_Z))
        self.obstacle_pos = torch.stack([x_centre, torch.zeros_like(x_centre), z_centre], dim=-1)  # (J, 3)

    # --- command interface --------------------------------------------------------------------
    def resample(self, mask: torch.Tensor) -> None:
        n = self.env.num_envs
        # the global generator (seeded by the env): a captured CUDA graph replays it correctly
        new = (torch.rand(n, device=self.env.device) * self.library.num_jumps).long().clamp_max(self.library.num_jumps - 1)
        self.jump.copy_(torch.where(mask, new, self.jump))
        self.k.copy_(torch.where(mask, torch.zeros_like(self.k), self.k))
        self.command.copy_(self.library_commands[self.jump])
        if self._mocap_pos is not None:
            pos = self._mocap_pos[:, self._mocap_id]
            pos.copy_(torch.where(mask.unsqueeze(-1), self.obstacle_pos[self.jump], pos))

    def step(self, dt: float) -> None:
        # worlds reset in this step (episode length 0) are at frame 0 already; the rest advance
        fresh = self.env.episode_length_buf == 0
        self.k.copy_(torch.where(fresh, torch.zeros_like(self.k), (self.k + 1).clamp(max=self.T - 1)))

    def ranges(self) -> dict:
        names = self.library.meta["command_names"]
        ranges = self.library.meta.get("command_ranges", {})
        return {"name": "jump_command", "dim": 5, "range": [list(ranges.get(k, [float("nan")] * 2)) for k in names],
                "units": ["m", "rad", "m", "m", "rad"], "names": names}

    # --- what the terms read ----------------------------------------------------------------------
    def rows(self, offset: int = 0) -> torch.Tensor:
        """(num_envs,) long rows of frame ``k + offset`` (held at the jump's last frame)."""
        k = torch.minimum(self.k + offset, self.length[self.jump] - 1)
        return self.jump * self.T + k

    def progress(self) -> torch.Tensor:
        """(num_envs,) time since take-off preparation over the plan's duration (1 = plan end)."""
        return self.k.float() * self.env.dt / self.plan_duration[self.jump]

    def at_end(self) -> torch.Tensor:
        """(num_envs,) bool: this step brought the world to its jump's last frame (terminations run
        after physics, before ``step`` advances ``k``: the state is then at frame k + 1)."""
        return self.k + 1 >= self.length[self.jump] - 1

    def record(self, ended: torch.Tensor, success: torch.Tensor) -> None:
        self.episodes += ended.sum()
        self.successes += (ended & success).sum()
        self.last_success.copy_(torch.where(ended, success, self.last_success))
        self.ended |= ended

    def read_success(self, clear: bool = True) -> dict:
        """{episodes, successes, success_rate} since the last clear (host read: call between steps)."""
        e, s = float(self.episodes), float(self.successes)
        if clear:
            self.episodes.zero_()
            self.successes.zero_()
        return {"episodes": e, "successes": s, "success_rate": s / e if e else float("nan")}
