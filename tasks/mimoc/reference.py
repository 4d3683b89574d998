"""Per-world reference state of MIMOC: which reference frame each world follows, on the device.

All frames of the task's datasets live in ONE device tensor ``ReferenceMotion.frames`` (N, F)
(float32; column slices per field, ``ReferenceMotion.slices``). Each world keeps a start frame
``start`` (global row), a step counter ``k`` and a per-world episode length; the frame it follows is
``start + k``. Stepping and resetting are gathers and masked writes: no host sync, so the whole env
step can be graph-captured.

Timing (the env's step order is physics -> terminations -> rewards -> resets -> ``step(dt)`` ->
observations; dataset row ``t`` holds the state at the start of control step ``t`` and the torque
applied from ``t`` to ``t + 1``):

* ``frame``  = row ``start + k``: what the observation (command, phase) of the current state uses,
  and the torque the policy's next step should apply.
* ``target`` = row ``start + k + 1``: the state the physics should reach with this step; the
  tracking rewards compare against it (they run after physics, before ``step(dt)`` moves ``k``).
* ``torque_ref`` = row ``start + k``: the torque the reference applied over the step just taken.

Base position (and foot positions): worlds start at the origin of their own (flat) world, so the
reference is shifted per world by ``offset = -ref_base_pos_xy(start)`` at reference-state init; the
tracked base position is ``ref_base_pos(t) + offset``, i.e. the reference's displacement since the
episode start (height and heading stay absolute). This keeps float32 coordinates small however far
the reference walked.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import torch

from legged_lab.config import ConfigError
from legged_lab.utils.math import quat_rotate
from tools.reference import dataset_paths, load_dataset

if TYPE_CHECKING:
    from legged_lab.envs.env import LeggedEnv

DATA_DIR = Path(__file__).resolve().parent / "data"
"""The task's reference datasets (``provenance.json`` there says what made them)."""

# Fields the task reads, with their per-frame shapes, in the column order of ``frames``; with
# ``episode`` what a dataset (or its compact copy in ``DATA_DIR``) must hold.
TASK_FIELDS = {
    "joint_pos": (12,), "joint_vel": (12,), "joint_torque": (12,),
    "base_pos": (3,), "base_quat": (4,), "base_lin_vel_b": (3,), "base_rpy": (3,), "base_ang_vel_b": (3,),
    "foot_pos": (4, 3), "foot_vel": (4, 3), "phase": (), "command": (3,), "qpos": (None,), "qvel": (None,),
}
LOADED_FIELDS = ["episode", *TASK_FIELDS]


@dataclass
class ReferenceCommandCfg:
    """Settings of the reference clock (``EnvCfg.commands`` of the mimoc tasks)."""

    datasets: list[str] = field(default_factory=list)
    """Reference datasets (``tools.reference`` output, path without suffix, or .npz); relative
    paths are taken from the working directory, else from the task's ``DATA_DIR``."""
    episode_length_s: tuple[float, float] = (1.0, 5.0)
    """Range each world's episode length is drawn from at reset, s."""
    min_start_margin_s: float = 1.0
    """A reference-state-init frame leaves at least this much reference before its segment ends, s."""
    fall_margin_s: float = 1.0
    """Frames this close before an MPC fall (an episode that the dataset ends with a reset) are
    never followed: the controller was already failing there, s."""
    width: str = "term"
    """How the reward widths are taken from the dataset: "term" (the MIMOC formula as written: one
    sigma_phi = (2 / (max - min))^2 per tracked quantity, over all its elements and components) or
    "element" (the same formula over each element i's own reference values: a sigma per joint and
    per foot)."""
    settle_s: float = 0.0
    """Steps this soon after a reset are left out of the logged tracking metric, s."""


class ReferenceMotion:
    """The frames of one or more reference datasets, concatenated on ``device``.

    Attributes: ``frames`` (N, F) float32; ``slices`` {field: (start column, shape)};
    ``segment_last`` (N,) long, global row of the last usable frame of each row's segment
    (a segment is one MPC episode of one dataset, cut ``fall_margin_s`` before a fall);
    ``valid_starts`` (M,) long, rows a world may start from; ``metadata`` list of dataset JSONs;
    ``arrays`` the float64 numpy arrays of the used fields (for the reward widths).
    """

    def __init__(self, paths: list[str], device: torch.device | str, control_dt: float,
                 min_start_margin_s: float = 1.0, fall_margin_s: float = 1.0):
        if not paths:
            raise ValueError("env.commands.datasets: expected at least one reference dataset path, got none")
        self.device = torch.device(device)
        self.metadata: list[dict] = []
        parts: dict[str, list[np.ndarray]] = {k: [] for k in TASK_FIELDS}
        last_rows: list[np.ndarray] = []
        usable: list[np.ndarray] = []
        offset = 0
        for p in paths:
            path = resolve(p)
            npz, meta_json = dataset_paths(path)
            if not npz.is_file() or not meta_json.is_file():
                raise ConfigError(f"env.commands.datasets: reference dataset {str(path)!r} not found "
                                 f"(expected {npz.name} and {meta_json.name}; make one with python -m tools.reference)")
            try:
                arrays, meta = load_dataset(path, LOADED_FIELDS)
            except ValueError as e:
                raise ConfigError(f"env.commands.datasets: {e}") from None
            if not isinstance(meta.get("rates"), dict) or "log_hz" not in meta["rates"]:
                raise ConfigError(f"env.commands.datasets: {meta_json} has no rates.log_hz, the rate the "
                                  f"reference was logged at")
            hz = float(meta["rates"]["log_hz"])
            if abs(1.0 / hz - control_dt) > 1e-9:
                raise ConfigError(f"env.commands.datasets: {npz} is logged at {hz} Hz but the policy runs at "
                                 f"{1.0 / control_dt:g} Hz (env.decimation x env.scene.timestep); they must match")
            self.metadata.append(meta)
            n = len(arrays["episode"])
            for k in TASK_FIELDS:
                parts[k].append(np.asarray(arrays[k], dtype=np.float64).reshape(n, -1))
            ep = np.asarray(arrays["episode"])
            last = np.zeros(n, dtype=np.int64)
            ok = np.zeros(n, dtype=bool)
            cut = int(round(fall_margin_s / control_dt))
            margin = int(round(min_start_margin_s / control_dt))
            for e in np.unique(ep):
                rows = np.nonzero(ep == e)[0]
                s, t = int(rows[0]), int(rows[-1])
                if e != ep[-1]:
                    t -= cut  # this episode ended in a fall
                last[rows] = offset + max(t, s)
                ok[s : max(t - margin, s - 1) + 1] = True
            last_rows.append(last)
            usable.append(np.nonzero(ok)[0] + offset)
            offset += n
        self.arrays = {k: np.concatenate(v) for k, v in parts.items()}
        self.num_frames = offset
        self.slices: dict[str, tuple[int, tuple[int, ...]]] = {}
        col = 0
        for k, shape in TASK_FIELDS.items():
            width = self.arrays[k].shape[1]
            self.slices[k] = (col, tuple(width if s is None else s for s in shape))
            col += width
        frames = np.concatenate([self.arrays[k] for k in TASK_FIELDS], axis=1)
        self.frames = torch.as_tensor(frames, dtype=torch.float32, device=self.device)
        self.segment_last = torch.as_tensor(np.concatenate(last_rows), device=self.device)
        starts = np.concatenate(usable)
        if len(starts) == 0:
            raise ConfigError(f"env.commands.datasets: no segment of {paths} is longer than "
                             f"min_start_margin_s + fall_margin_s; generate longer references")
        self.valid_starts = torch.as_tensor(starts, device=self.device)
        gaits = {m["gait"]["name"] for m in self.metadata}
        periods = {float(m["gait"]["period"]) for m in self.metadata}
        self.gait_period = periods.pop() if len(periods) == 1 else float("nan")
        self.gait_names = sorted(gaits)

    def field(self, rows: torch.Tensor, name: str) -> torch.Tensor:
        """(n, *shape) values of ``name`` at global rows ``rows`` (n,) long."""
        col, shape = self.slices[name]
        width = math.prod(shape)
        out = self.frames[rows, col : col + width]
        return out.reshape(rows.shape[0], *shape) if shape else out[:, 0]

    def view(self, frame: torch.Tensor, name: str) -> torch.Tensor:
        """(n, *shape) view of field ``name`` in gathered frames ``frame`` (n, F)."""
        col, shape = self.slices[name]
        width = math.prod(shape)
        out = frame[:, col : col + width]
        return out.reshape(frame.shape[0], *shape) if shape else out[:, 0]

    def command_ranges(self) -> list[list[float]]:
        """[[lo, hi]] of vx (m/s), vy (m/s), yaw rate (rad/s): the union over the datasets."""
        keys = ("vx", "vy", "yaw_rate")
        return [[min(m["command"]["ranges"][k][0] for m in self.metadata),
                 max(m["command"]["ranges"][k][1] for m in self.metadata)] for k in keys]

    def tracked_values(self, name: str, window_s: float, control_dt: float,
                       per_element: bool = False) -> tuple[np.ndarray, np.ndarray]:
        """(min, max) of the reference values of a tracked quantity over the dataset: scalars, or
        with ``per_element`` arrays (num_elements,) over each element's own values (joints: one
        element each; feet: one each, over its x, y, z; base quantities: one element).

        Positions are tracked relative to the episode start (see the module docstring), so for
        ``base_pos`` and ``foot_pos`` this is the range of ``p(t + j) - p_base_xy(t)``, t a start and
        0 <= j <= the longest episode (``window_s``), within one segment; everything else is the
        range of the logged values themselves."""
        a = self.arrays
        n = len(a["base_pos"])

        def per(v):  # (N, elements, components) view of the logged values
            if name.startswith("joint"):
                return v.reshape(n, -1, 1)
            if name.startswith("foot"):
                return v.reshape(n, -1, 3)
            return v.reshape(n, 1, -1)

        if name not in ("base_pos", "foot_pos"):
            v = per(a[name])
            lo, hi = v.min(axis=(0, 2)), v.max(axis=(0, 2))
        else:
            base = a["base_pos"]
            vals = per(a[name])
            w = int(round(window_s / control_dt))
            last = self.segment_last.cpu().numpy()
            lo = np.full(vals.shape[1], np.inf)
            hi = np.full(vals.shape[1], -np.inf)
            idx = np.arange(n)
            for j in range(0, w + 1, 5):  # every 50 ms: the range moves by < 5 cm between samples at 1 m/s
                ok = idx + j <= last
                if not ok.any():
                    break
                d = vals[idx[ok] + j].copy()
                d[..., :2] -= base[idx[ok], None, :2]
                lo, hi = np.minimum(lo, d.min(axis=(0, 2))), np.maximum(hi, d.max(axis=(0, 2)))
        if per_element:
            return lo, hi
        return np.asarray(lo.min()), np.asarray(hi.max())


class FootPoints:
    """World positions and velocities of the foot sphere centres, the points the dataset logs.

    ``pos_w()`` (num_envs, num_feet, 3) m: body origin plus the sphere's body-frame offset.
    ``vel_w()`` (num_envs, num_feet, 3) m/s from MuJoCo's ``cvel`` (angular, linear velocity about
    the subtree COM of the robot's root body): ``v + w x (p - com_root)``.
    """

    def __init__(self, env: LeggedEnv):
        import mujoco
        import warp as wp

        m = env.mj_model
        offsets, bodies = [], []
        for name in env.robot.foot_bodies:
            b = m.body(name).id
            spheres = [g for g in range(m.ngeom) if m.geom_bodyid[g] == b and m.geom_type[g] == mujoco.mjtGeom.mjGEOM_SPHERE]
            if len(spheres) != 1:
                raise ValueError(f"robot {env.robot.name!r}: expected one foot sphere on body {name!r}, found {len(spheres)}")
            offsets.append(m.geom_pos[spheres[0]])
            bodies.append(b)
        self.env = env
        self.body_ids = torch.as_tensor(bodies, dtype=torch.long, device=env.device)
        self.offset_b = torch.as_tensor(np.array(offsets), dtype=torch.float32, device=env.device)
        self.root_id = int(m.body_rootid[bodies[0]])
        self.subtree_com = wp.to_torch(env.sim.data.subtree_com)

    def pos_w(self) -> torch.Tensor:
        sim = self.env.sim
        quat = sim.xquat[:, self.body_ids]
        off = self.offset_b.expand(quat.shape[0], -1, -1)
        return sim.xpos[:, self.body_ids] + quat_rotate(quat, off)

    def vel_w(self) -> torch.Tensor:
        cvel = self.env.sim.cvel[:, self.body_ids]
        com = self.subtree_com[:, self.root_id].unsqueeze(1)
        return cvel[..., 3:] + torch.cross(cvel[..., :3], self.pos_w() - com, dim=-1)


def resolve(path: str | Path) -> Path:
    """A dataset path: absolute, or relative to the working directory if it is there, else to the
    task's ``DATA_DIR``."""
    p = Path(path)
    if p.is_absolute():
        return p
    here = Path.cwd() / p
    return here if dataset_paths(here)[0].is_file() else DATA_DIR / p


def gait_period_s(paths: list[str]) -> float:
    """The gait period (s) the datasets share, from their metadata; 0 when they differ."""
    import json

    periods = set()
    for p in paths:
        meta = dataset_paths(resolve(p))[1]
        if not meta.is_file():
            raise ConfigError(f"env.commands.datasets: reference metadata {str(meta)!r} not found")
        periods.add(float(json.loads(meta.read_text())["gait"]["period"]))
    return periods.pop() if len(periods) == 1 else 0.0


def reward_width(lo: float, hi: float) -> float:
    """MIMOC's width sigma = (2 / (max - min))^2 of a tracked quantity's reference range."""
    span = hi - lo
    if not span > 0:
        raise ValueError(f"reward width: the reference range is empty ({lo} .. {hi})")
    return (2.0 / span) ** 2


class ReferenceCommand:
    """``EnvCfg.command_class`` of the mimoc tasks: the per-world reference clock.

    ``command`` (num_envs, 3) is the reference's velocity command at the current frame;
    ``frame``/``target``/``torque_frame`` (num_envs, F) the gathered rows (see the module docstring);
    ``offset_xy`` (num_envs, 2) the per-world position offset; ``length`` (num_envs,) long, the
    episode length in policy steps; ``sigma`` {term: float, or (num_elements,) tensor with
    ``width="element"``} the reward widths.
    """

    TRACKED = ("joint_pos", "joint_vel", "joint_torque", "base_pos", "base_lin_vel_b", "base_rpy",
               "base_ang_vel_b", "foot_pos", "foot_vel")

    def __init__(self, env: LeggedEnv, cfg: ReferenceCommandCfg):
        self.env, self.cfg = env, cfg
        self.dt = env.dt
        self.motion = ReferenceMotion(cfg.datasets, env.device, env.dt, cfg.min_start_margin_s, cfg.fall_margin_s)
        m, n, dev = self.motion, env.num_envs, env.device
        for meta in m.metadata:
            if meta["robot"] != env.robot.name:
                raise ConfigError(f"env.commands.datasets: a dataset of robot {meta['robot']!r} for task robot "
                                 f"{env.robot.name!r}")
            if list(meta["joint_names"]) != list(env.joint_names):
                raise ValueError("env.commands.datasets: the dataset's joint order differs from the robot's")
        if m.slices["qpos"][1][0] != env.mj_model.nq or m.slices["qvel"][1][0] != env.mj_model.nv:
            raise ConfigError(f"env.commands.datasets: qpos/qvel widths {m.slices['qpos'][1]}/{m.slices['qvel'][1]} "
                             f"do not match the model's nq={env.mj_model.nq}, nv={env.mj_model.nv}")
        lo, hi = cfg.episode_length_s
        if not 0 < lo <= hi:
            raise ConfigError(f"env.commands.episode_length_s: expected 0 < lo <= hi s, got {cfg.episode_length_s}")
        for name in ("min_start_margin_s", "fall_margin_s", "settle_s"):
            if not getattr(cfg, name) >= 0:
                raise ConfigError(f"env.commands.{name}: expected a time >= 0 s, got {getattr(cfg, name)}")
        self.len_lo, self.len_hi = int(round(lo / env.dt)), int(round(hi / env.dt))
        self.settle_steps = int(round(cfg.settle_s / env.dt))
        if cfg.width not in ("term", "element"):
            raise ConfigError(f"env.commands.width: expected 'term' or 'element', got {cfg.width!r}")
        self.sigma: dict[str, float | torch.Tensor] = {}
        self.value_range = {}
        for name in self.TRACKED:
            vlo, vhi = m.tracked_values(name, hi, env.dt, per_element=cfg.width == "element")
            self.value_range[name] = (vlo.tolist(), vhi.tolist())
            if cfg.width == "term":
                self.sigma[name] = reward_width(float(vlo), float(vhi))
            else:
                widths = [reward_width(float(a), float(b)) for a, b in zip(vlo, vhi)]
                self.sigma[name] = torch.tensor(widths, dtype=torch.float32, device=dev)
        self.start = m.valid_starts[torch.zeros(n, dtype=torch.long, device=dev)].clone()
        self.k = torch.zeros(n, dtype=torch.long, device=dev)
        self.length = torch.full((n,), self.len_hi, dtype=torch.long, device=dev)
        self.offset_xy = torch.zeros(n, 2, device=dev)
        self.command = torch.zeros(n, 3, device=dev)
        self.phase = torch.zeros(n, device=dev)
        self.row = torch.zeros(n, dtype=torch.long, device=dev)
        self.frame = torch.zeros(n, m.frames.shape[1], device=dev)
        self.target = torch.zeros_like(self.frame)
        self._n_valid = int(m.valid_starts.shape[0])
        self.feet = FootPoints(env)
        # Squared-error sums of the velocity tracking since the last read (command and reference).
        self._metric = torch.zeros(3, device=dev)
        self._gather()

    # --- the clock (every state tensor is written in place: the env step is graph-captured) ------------
    def _gather(self) -> None:
        m = self.motion
        last = m.segment_last[self.start]
        self.row.copy_(torch.minimum(self.start + self.k, last))
        self.frame.copy_(m.frames[self.row])
        self.target.copy_(m.frames[torch.minimum(self.row + 1, last)])
        self.command.copy_(m.view(self.frame, "command"))
        self.phase.copy_(m.view(self.frame, "phase"))

    def resample(self, mask: torch.Tensor) -> None:
        """New reference start frames and episode lengths for the worlds in ``mask`` (num_envs,)."""
        m, n, dev = self.motion, self.env.num_envs, self.env.device
        pick = (torch.rand(n, device=dev) * self._n_valid).long().clamp_max(self._n_valid - 1)
        self.start.copy_(torch.where(mask, m.valid_starts[pick], self.start))
        self.k.masked_fill_(mask, 0)
        length = self.len_lo + (torch.rand(n, device=dev) * (self.len_hi - self.len_lo + 1)).long()
        self.length.copy_(torch.where(mask, length.clamp_max(self.len_hi), self.length))
        base = m.field(self.start, "base_pos")[:, :2]
        self.offset_xy.copy_(torch.where(mask.unsqueeze(-1), -base, self.offset_xy))
        self._gather()

    def step(self, dt: float) -> None:
        """Advance the reference of every world not reset in this env step by one frame."""
        env = self.env
        fresh = env.episode_length_buf == 0
        self.k.copy_(torch.where(fresh, torch.zeros_like(self.k), self.k + 1))
        self._gather()
        # Metric: velocity error of the state that the next step starts from.
        keep = (self.k >= self.settle_steps).float()
        v = env.base_lin_vel_b[:, :2]
        err_cmd = (v - self.command[:, :2]).square().sum(-1)
        err_ref = (v - self.motion.view(self.frame, "base_lin_vel_b")[:, :2]).square().sum(-1)
        self._metric[0] += (err_cmd * keep).sum()
        self._metric[1] += (err_ref * keep).sum()
        self._metric[2] += keep.sum()

    def read_metric(self) -> dict[str, torch.Tensor]:
        """RMS planar-velocity errors (m/s) since the last call, against the command and the
        reference's own velocity; device tensors (read them at iteration boundaries)."""
        count = self._metric[2].clamp_min(1.0)
        out = {"vel_rms_error_mps": (self._metric[0] / count).sqrt(),
               "ref_vel_rms_error_mps": (self._metric[1] / count).sqrt()}
        self._metric.zero_()
        return out

    # --- what terms read ------------------------------------------------------------------------------
    def ref(self, name: str, which: str = "target") -> torch.Tensor:
        """(num_envs, *shape) reference values of ``name`` at ``which`` = "target" or "frame";
        positions are shifted by the per-world offset."""
        frame = self.target if which == "target" else self.frame
        value = self.motion.view(frame, name)
        if name == "base_pos":
            value = torch.cat([value[:, :2] + self.offset_xy, value[:, 2:]], dim=-1)
        elif name == "foot_pos":
            value = torch.cat([value[..., :2] + self.offset_xy.unsqueeze(1), value[..., 2:]], dim=-1)
        return value

    def reference_end(self) -> torch.Tensor:
        """(num_envs,) bool: the state just reached is the last usable frame of its segment."""
        return self.start + self.k + 1 >= self.motion.segment_last[self.start]

    def episode_over(self) -> torch.Tensor:
        """(num_envs,) bool: the world ran its drawn episode length."""
        return self.k + 1 >= self.length

    def start_state(self) -> tuple[torch.Tensor, torch.Tensor]:
        """(qpos (num_envs, nq), qvel (num_envs, nv)) of the current frame, base xy at the origin."""
        qpos = self.motion.view(self.frame, "qpos").clone()
        b = self.env.base_qpos_adr
        qpos[:, b : b + 2] += self.offset_xy
        return qpos, self.motion.view(self.frame, "qvel")

    def ranges(self) -> dict:
        return {"name": "velocity_command", "dim": 3, "range": self.motion.command_ranges(),
                "units": ["m/s", "m/s", "rad/s"], "source": "reference datasets", "gaits": self.motion.gait_names}

    @property
    def gait_period(self) -> float:
        p = self.motion.gait_period
        return p if math.isfinite(p) else 0.0
