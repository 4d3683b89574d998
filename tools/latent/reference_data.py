"""MIMOC reference logs (``tools.reference``, 100 Hz) -> per-step motion data of the latent models.

``convert`` resamples a generator log to the policy rate and keeps only the per-step quantities that
the environment measures too, so a window of a policy's own motion is featurized exactly like the data:

    joint_pos (12) rad, joint_vel (12) rad/s, base_lin_vel_b (3) m/s, base_ang_vel_b (3) rad/s,
    projected_gravity (3, unit vector in the base frame), base_pos (3) m (base_height = z),
    foot_contact (4, 0/1, FR FL RR RL), command (3: vx m/s, vy m/s, yaw rate rad/s), episode, gait (str)

Each generator episode is cut into pieces of ``chunk_steps`` (new ``episode`` ids), so that a split
by whole episodes has pieces of every gait; windows never cross a piece. ``gait`` is the generator's
schedule name: an evaluation label only, no model trains on it.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np


def projected_gravity(quat_wxyz: np.ndarray) -> np.ndarray:
    """(N, 4) base quaternions (w, x, y, z), world-to-base rotation of (0, 0, -1): (N, 3)."""
    w, x, y, z = quat_wxyz.T
    # Third row of R^T (R = rotation of the quaternion), negated: R^T @ (0, 0, -1).
    gx = 2.0 * (x * z - w * y)
    gy = 2.0 * (y * z + w * x)
    gz = 1.0 - 2.0 * (x * x + y * y)
    return -np.stack([gx, gy, gz], axis=-1)


def convert(raw_npz: Path, gait: str, step: int, chunk_steps: int, skip_steps: int = 0) -> dict[str, np.ndarray]:
    """The generator log ``raw_npz`` as motion data: every ``step``-th log step after the first
    ``skip_steps``, float32, episodes cut into pieces of ``chunk_steps`` (id = episode * 1000 + piece)."""
    with np.load(raw_npz) as z:
        d = {k: z[k] for k in z.files}
    sl = slice(skip_steps, None, step)
    out = {
        "joint_pos": d["joint_pos"][sl], "joint_vel": d["joint_vel"][sl],
        "base_lin_vel_b": d["base_lin_vel_b"][sl], "base_ang_vel_b": d["base_ang_vel_b"][sl],
        "projected_gravity": projected_gravity(d["base_quat"][sl]), "base_pos": d["base_pos"][sl],
        "foot_contact": d["foot_contact"][sl].astype(np.float32), "command": d["command"][sl],
        "episode": d["episode"][sl],
    }
    ep = out["episode"].astype(np.int64)
    start = np.concatenate([[0], np.flatnonzero(ep[1:] != ep[:-1]) + 1])
    first = start[np.searchsorted(start, np.arange(len(ep)), side="right") - 1]
    out["episode"] = ep * 1000 + (np.arange(len(ep)) - first) // chunk_steps
    out = {k: (v.astype(np.float32) if v.dtype.kind == "f" else v) for k, v in out.items()}
    out["gait"] = np.array(gait)
    return out
