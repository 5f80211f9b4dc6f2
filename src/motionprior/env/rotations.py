"""Torch quaternion helpers (w-x-y-z), batched over the leading dimension."""

from __future__ import annotations

import torch


def quat_mul(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    aw, ax, ay, az = a.unbind(-1)
    bw, bx, by, bz = b.unbind(-1)
    return torch.stack([
        aw * bw - ax * bx - ay * by - az * bz,
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
    ], dim=-1)


def quat_conjugate(q: torch.Tensor) -> torch.Tensor:
    return torch.cat([q[..., :1], -q[..., 1:]], dim=-1)


def quat_rotate(q: torch.Tensor, v: torch.Tensor) -> torch.Tensor:
    w, u = q[..., :1], q[..., 1:]
    t = 2.0 * torch.linalg.cross(u, v, dim=-1)
    return v + w * t + torch.linalg.cross(u, t, dim=-1)


def heading(q: torch.Tensor) -> torch.Tensor:
    """Yaw of the body x axis on the ground plane."""
    x = torch.zeros_like(q[..., 1:])
    x[..., 0] = 1.0
    fwd = quat_rotate(q, x)
    return torch.atan2(fwd[..., 1], fwd[..., 0])


def yaw_quat(angle: torch.Tensor) -> torch.Tensor:
    half = 0.5 * angle
    z = torch.zeros_like(half)
    return torch.stack([torch.cos(half), z, z, torch.sin(half)], dim=-1)


def tan_norm(q: torch.Tensor) -> torch.Tensor:
    """Rotation as its rotated x (tangent) and z (normal) axes: continuous, 6 numbers."""
    x = torch.zeros_like(q[..., 1:])
    z = torch.zeros_like(q[..., 1:])
    x[..., 0] = 1.0
    z[..., 2] = 1.0
    return torch.cat([quat_rotate(q, x), quat_rotate(q, z)], dim=-1)
