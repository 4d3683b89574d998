"""SYNTHETIC multi-gait motion generator, for tests and sanity benchmarks only (never for claimed results).

Produces the same per-step layout as the MIMOC reference datasets (``tools/reference``), so the latent
pipeline can be exercised before real data exists:

    joint_pos (N,12)  joint_vel (N,12)  base_lin_vel_b (N,3)  base_pos (N,3)  foot_pos (N,4,3)
    phase (N,)        command (N,3)     gait (N,) int         episode_starts (E,)   gait_names (G,)

Each "gait" is a phase-offset pattern of the four legs (3 sinusoidal joints per leg) with its own stride
frequency and amplitude; base forward velocity follows the commanded speed. Episodes are made of 1-3
segments of random gaits, cross-faded over a few steps, so a window starting near a switch has several
plausible futures (multimodality from one state).
"""

from __future__ import annotations

import numpy as np

GAITS = {
    # name: (leg phase offsets FL FR RL RR in cycles, stride frequency Hz, amplitude scale)
    "trot": ((0.0, 0.5, 0.5, 0.0), 2.0, 1.0),
    "pace": ((0.0, 0.5, 0.0, 0.5), 1.6, 0.8),
    "bound": ((0.0, 0.0, 0.5, 0.5), 2.6, 1.3),
}
NOMINAL = np.array([0.0, 0.8, -1.6] * 4)  # hip, thigh, calf per leg
JOINT_AMP = np.array([0.05, 0.35, 0.45])
JOINT_LAG = np.array([0.0, 0.0, 0.25])  # calf lags thigh by a quarter cycle
HIP_XY = np.array([[0.19, 0.05], [0.19, -0.05], [-0.19, 0.05], [-0.19, -0.05]])


def generate(n_episodes: int = 12, episode_len: int = 200, dt: float = 0.02, noise: float = 0.01,
             gaits=("trot", "pace", "bound"), blend_steps: int = 8, seed: int = 0) -> dict[str, np.ndarray]:
    """A dict of per-step arrays (see module docstring); every episode has ``episode_len`` steps."""
    rng = np.random.default_rng(seed)
    gaits = list(gaits)
    out = {k: [] for k in ("joint_pos", "joint_vel", "base_lin_vel_b", "base_pos", "foot_pos", "phase", "command", "gait")}
    for _ in range(n_episodes):
        n_seg = int(rng.integers(1, 4))
        cuts = np.sort(rng.choice(np.arange(40, episode_len - 40), n_seg - 1, replace=False)) if n_seg > 1 else []
        bounds = [0, *cuts, episode_len]
        seg_gait = np.empty(episode_len, int)
        seg_speed = np.empty(episode_len)
        for s in range(n_seg):
            seg_gait[bounds[s]:bounds[s + 1]] = rng.integers(len(gaits))
            seg_speed[bounds[s]:bounds[s + 1]] = rng.uniform(0.3, 1.2)
        # per-gait joint trajectories on a shared, continuous phase clock; cross-fade weights per gait
        w = np.zeros((episode_len, len(gaits)))
        w[np.arange(episode_len), seg_gait] = 1.0
        if blend_steps > 1:
            k = np.ones(blend_steps) / blend_steps
            w = np.stack([np.convolve(np.pad(w[:, g], (blend_steps - 1, 0), mode="edge"), k, "valid") for g in range(len(gaits))], 1)
        speed = np.convolve(np.pad(seg_speed, (blend_steps - 1, 0), mode="edge"), np.ones(blend_steps) / blend_steps, "valid")
        freq = w @ np.array([GAITS[g][1] for g in gaits]) * (0.7 + 0.3 * speed)
        phase = (rng.uniform() + np.cumsum(freq) * dt) % 1.0
        q = np.zeros((episode_len, 12))
        for gi, g in enumerate(gaits):
            offs, _, amp = GAITS[g]
            leg_phase = phase[:, None] + np.array(offs)[None]  # (L,4)
            ang = 2 * np.pi * (leg_phase[:, :, None] - JOINT_LAG[None, None])  # (L,4,3)
            q += w[:, gi, None] * (amp * JOINT_AMP[None, None] * np.sin(ang)).reshape(episode_len, 12)
        q = q * (0.6 + 0.4 * speed[:, None]) + NOMINAL + rng.normal(0, noise, q.shape)
        qd = np.gradient(q, dt, axis=0)
        vx = speed + 0.05 * np.sin(4 * np.pi * phase) + rng.normal(0, noise, episode_len)
        v = np.stack([vx, rng.normal(0, noise, episode_len), 0.1 * np.cos(4 * np.pi * phase)], 1)
        pos = np.zeros((episode_len, 3))
        pos[:, 0] = np.cumsum(vx) * dt
        pos[:, 2] = 0.30 + 0.015 * np.cos(4 * np.pi * phase) + rng.normal(0, noise / 4, episode_len)
        # crude planar leg kinematics for foot positions in the base frame
        qq = q.reshape(episode_len, 4, 3)
        l1 = l2 = 0.21
        fx = -l1 * np.sin(qq[..., 1]) - l2 * np.sin(qq[..., 1] + qq[..., 2])
        fz = -l1 * np.cos(qq[..., 1]) - l2 * np.cos(qq[..., 1] + qq[..., 2])
        foot = np.stack([HIP_XY[None, :, 0] + fx, HIP_XY[None, :, 1] + np.sin(qq[..., 0]) * 0.08, fz], -1)
        cmd = np.stack([seg_speed, np.zeros(episode_len), np.zeros(episode_len)], 1)
        for k_, a in zip(out, (q, qd, v, pos, foot, phase, cmd, seg_gait)):
            out[k_].append(a)
    data = {k: np.concatenate(v).astype(np.int64 if k == "gait" else np.float32) for k, v in out.items()}
    data["episode_starts"] = np.arange(n_episodes, dtype=np.int64) * episode_len
    data["gait_names"] = np.array(gaits)
    data["synthetic"] = np.array(True)
    return data


def write(path, **kwargs) -> str:
    """Generate and save as ``.npz``; returns the path."""
    np.savez(path, **generate(**kwargs))
    return str(path)
