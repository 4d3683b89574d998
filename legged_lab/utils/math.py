"""Batched rotation helpers on quaternions stored w x y z (MuJoCo's order)."""

from __future__ import annotations

import torch


def quat_rotate(q: torch.Tensor, v: torch.Tensor) -> torch.Tensor:
    """Rotate vectors ``v`` (..., 3) by unit quaternions ``q`` (..., 4)."""
    w, xyz = q[..., :1], q[..., 1:]
    t = 2.0 * torch.cross(xyz, v, dim=-1)
    return v + w * t + torch.cross(xyz, t, dim=-1)


def quat_rotate_inverse(q: torch.Tensor, v: torch.Tensor) -> torch.Tensor:
    """Rotate world vectors ``v`` (..., 3) into the frame of ``q`` (..., 4)."""
    w, xyz = q[..., :1], q[..., 1:]
    t = 2.0 * torch.cross(xyz, v, dim=-1)
    return v - w * t + torch.cross(xyz, t, dim=-1)


def yaw_from_quat(q: torch.Tensor) -> torch.Tensor:
    """Heading angle (...,) of quaternions (..., 4), rad."""
    w, x, y, z = q.unbind(-1)
    return torch.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def quat_from_yaw(yaw: torch.Tensor) -> torch.Tensor:
    """(..., 4) rotation about world z by ``yaw`` (...,) rad."""
    half = 0.5 * yaw
    zero = torch.zeros_like(half)
    return torch.stack([torch.cos(half), zero, zero, torch.sin(half)], dim=-1)


def quat_mul(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    """Hamilton product ``a * b`` of (..., 4) quaternions."""
    aw, ax, ay, az = a.unbind(-1)
    bw, bx, by, bz = b.unbind(-1)
    return torch.stack([
        aw * bw - ax * bx - ay * by - az * bz,
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
    ], dim=-1)


def wrap_to_pi(angle: torch.Tensor) -> torch.Tensor:
    return torch.remainder(angle + torch.pi, 2 * torch.pi) - torch.pi


def quat_align(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    """(..., 4) the shortest rotation taking unit vectors ``a`` (..., 3) onto unit vectors ``b`` (..., 3).

    Opposite vectors have no unique shortest rotation; they get a half turn about an axis normal to ``a``."""
    dot = (a * b).sum(-1, keepdim=True)
    axis = torch.cross(a, b, dim=-1)
    # A fallback axis normal to ``a`` for the half turn: a x e_x, or a x e_y when a is near e_x
    # (written out: no constant tensor is made from host data inside a captured step).
    ax, ay, az = a.unbind(-1)
    zero = torch.zeros_like(ax)
    normal = torch.where(ax.abs().unsqueeze(-1) < 0.9, torch.stack([zero, az, -ay], -1), torch.stack([-az, zero, ax], -1))
    opposite = dot < -1.0 + 1e-6
    q = torch.where(opposite, torch.cat([torch.zeros_like(dot), normal], -1), torch.cat([1.0 + dot, axis], -1))
    return q / q.norm(dim=-1, keepdim=True)
