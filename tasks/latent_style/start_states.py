"""Reference-state initialization for latent-style locomotion: episodes that start inside a gait of the data.

A policy that starts every episode from the default pose, standing, has to discover stepping before
the style reward (which needs a window of stepping) pays anything. Starting a share of the episodes
in a frame of the style model's own motion data, of the gait whose code the world is commanded,
shows it states of that gait from the first step (as reference-state initialization does for motion
imitation). The data carries no yaw and no position: the heading is the one ``reset_base`` drew and
the base stays above the world's origin.

``StartFrames`` holds the frames on the device, per gait; ``reset_to_style_data`` is the reset event.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import torch

from legged_lab.config import ConfigError
from legged_lab.utils.math import quat_align, quat_from_yaw, quat_mul, quat_rotate, yaw_from_quat

if TYPE_CHECKING:
    from legged_lab.envs.env import LeggedEnv

FIELDS = {"joint_pos": None, "joint_vel": None, "base_lin_vel_b": 3, "base_ang_vel_b": 3,
          "projected_gravity": 3, "base_height": 1}
"""Per-step data fields a start state is made of (joint fields: one column per joint)."""


class StartFrames:
    """Frames of motion data grouped by gait: ``field[name]`` is (n_gaits, n_frames, d) on the device.

    ``path``: a data file or folder the ``tools.latent`` loader reads (files with a ``gait`` label);
    ``gait_names``: the style model's gaits, in its order; every one needs frames. Gaits with more
    frames are subsampled evenly to the smallest gait's count (at most ``max_frames``).

    ``history``: (feature names, T) of the style model, or None. Then only frames with T-1 frames of
    the same episode before them are drawn, and ``history_window`` (n_gaits, n_frames, T, D) holds those
    T frames (the last is the start frame itself) in the style model's raw features, so that an episode
    started there can begin with its style window already full."""

    def __init__(self, path: str, gait_names: list[str], num_joints: int, device, max_frames: int = 4096,
                 history: tuple[list[str], int] | None = None):
        from tools.latent import DataError, load_episodes

        if not Path(path).exists():
            raise ConfigError(f"env.commands.start_data: {path!r} not found (a folder of motion data files "
                              "with a 'gait' label, e.g. tasks/latent_style/data/train)")
        try:
            eps = load_episodes(path, ",".join(FIELDS), "gait", None)
        except DataError as e:
            raise ConfigError(f"env.commands.start_data: {e}") from None
        dims = dict(zip(eps.feature_names, eps.feature_dims))
        for name, d in FIELDS.items():
            want = num_joints if d is None else d
            if dims[name] != want:
                raise ConfigError(f"env.commands.start_data: {path}: field {name!r} has {dims[name]} columns; "
                                  f"the robot needs {want}")
        x = np.concatenate(eps.feats, 0)
        label = np.concatenate(eps.labels, 0) if eps.labels is not None else np.full(len(x), -1)
        # position of each row in its episode: only rows with T-1 predecessors can carry a history
        pos = np.concatenate([np.arange(len(f)) for f in eps.feats])
        T = history[1] if history is not None else 1
        per_gait, rows_of_gait = [], []
        for name in gait_names:
            rows = (np.flatnonzero((label == eps.label_names.index(name)) & (pos >= T - 1))
                    if name in eps.label_names else [])
            if len(rows) == 0:
                raise ConfigError(f"env.commands.start_data: {path} holds no frame of gait {name!r} "
                                  f"(its gaits: {eps.label_names}); the style model needs every one of {gait_names}")
            per_gait.append(x[rows])
            rows_of_gait.append(rows)
        n = min(max_frames, min(len(r) for r in per_gait))
        pick = [np.linspace(0, len(r) - 1, n).round().astype(np.int64) for r in per_gait]
        frames = np.stack([r[i] for r, i in zip(per_gait, pick)])
        self.history_window = None
        if history is not None:
            try:
                style = load_episodes(path, ",".join(history[0]), "gait", None)
            except DataError as e:
                raise ConfigError(f"env.commands.start_data: {e} (the style window's features)") from None
            feats = np.concatenate(style.feats, 0)
            chosen = np.stack([rows[i] for rows, i in zip(rows_of_gait, pick)])  # (G, n) row of each start
            lags = np.arange(-(T - 1), 1)
            self.history_window = torch.as_tensor(feats[chosen[..., None] + lags], dtype=torch.float32, device=device)
        frames = torch.as_tensor(frames, dtype=torch.float32, device=device)  # (G, F, sum of dims)
        self.field: dict[str, torch.Tensor] = {}
        start = 0
        for name in FIELDS:
            self.field[name] = frames[..., start : start + dims[name]]
            start += dims[name]
        self.n_gaits, self.n_frames = frames.shape[0], frames.shape[1]
        self.down = torch.tensor([0.0, 0.0, -1.0], device=device)
        """(3,) world gravity direction (made here, not in the reset: no host data in a captured step)."""

    def draw(self, gait: torch.Tensor) -> torch.Tensor:
        """(num_envs,) frame indices drawn uniformly (default generator: replayable in a CUDA graph)."""
        return torch.randint(self.n_frames, gait.shape, device=gait.device)

    def get(self, name: str, gait: torch.Tensor, frame: torch.Tensor) -> torch.Tensor:
        """(num_envs, d) field ``name`` of frame ``frame[b]`` of gait ``gait[b]``."""
        return self.field[name][gait, frame]


def reset_to_style_data(env: LeggedEnv, mask: torch.Tensor) -> None:
    """Reset event: the worlds of ``mask`` that ``LatentStyleCommand.resample`` chose to start from data
    take the joint state, base height, tilt and velocities of their drawn frame (after ``reset_base``
    and ``reset_joints``, whose heading it keeps)."""
    cmd = env.command
    frames: StartFrames | None = cmd.start_frames
    if frames is None:
        return
    use = (mask & cmd.starts_in_data).unsqueeze(-1)
    g, f = cmd.start_gait, cmd.start_frame
    b, v = env.base_qpos_adr, env.base_qvel_adr
    qpos, qvel = env.reset_qpos.clone(), env.reset_qvel.clone()
    gravity_b = frames.get("projected_gravity", g, f)
    gravity_b = gravity_b / gravity_b.norm(dim=-1, keepdim=True)
    # The base orientation whose body-frame gravity is the frame's, turned to the heading reset_base drew.
    tilt = quat_align(gravity_b, frames.down.expand_as(gravity_b))
    quat = quat_mul(quat_from_yaw(yaw_from_quat(qpos[:, b + 3 : b + 7])), tilt)
    qpos[:, b + 2] = frames.get("base_height", g, f)[:, 0]
    qpos[:, b + 3 : b + 7] = quat
    qpos[:, env.joint_qpos_idx] = frames.get("joint_pos", g, f)
    # A free joint's qvel: linear velocity in the world frame, angular velocity in the body frame.
    qvel[:, v : v + 3] = quat_rotate(quat, frames.get("base_lin_vel_b", g, f))
    qvel[:, v + 3 : v + 6] = frames.get("base_ang_vel_b", g, f)
    qvel[:, env.joint_qvel_idx] = frames.get("joint_vel", g, f)
    env.reset_qpos.copy_(torch.where(use, qpos, env.reset_qpos))
    env.reset_qvel.copy_(torch.where(use, qvel, env.reset_qvel))
    if frames.history_window is not None:
        # The frame's own past fills the style window: the next step's reward scores T-1 data frames
        # and the policy's first, so continuing the gait pays from the first step, not after T.
        start = mask & cmd.starts_in_data
        cmd.window.copy_(torch.where(start[:, None, None], frames.history_window[g, f], cmd.window))
        cmd.valid.copy_(torch.where(start, torch.full_like(cmd.valid, cmd.T - 1), cmd.valid))
