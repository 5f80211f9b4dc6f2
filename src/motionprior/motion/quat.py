"""Quaternion helpers in numpy, w-x-y-z order (MuJoCo's), broadcasting over leading dims."""

from __future__ import annotations

import numpy as np

MIN_NORM = 1e-6
"""Quaternions shorter than this (zero, denormal) have no direction to normalise to."""


class QuaternionError(ValueError):
    """A quaternion that cannot be normalised (zero-norm, denormal, NaN or inf)."""


def quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product a * b."""
    aw, ax, ay, az = np.moveaxis(np.asarray(a, dtype=np.float64), -1, 0)
    bw, bx, by, bz = np.moveaxis(np.asarray(b, dtype=np.float64), -1, 0)
    return np.stack(
        [
            aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
        ],
        axis=-1,
    )


def quat_conjugate(q: np.ndarray) -> np.ndarray:
    """Inverse of a unit quaternion."""
    q = np.asarray(q, dtype=np.float64)
    return np.concatenate([q[..., :1], -q[..., 1:]], axis=-1)


def quat_normalize(q: np.ndarray) -> np.ndarray:
    """Unit quaternions; QuaternionError (a ValueError) where a norm is < MIN_NORM or not
    finite, instead of silently returning NaN. Loaders check first and name the file."""
    q = np.asarray(q, dtype=np.float64)
    with np.errstate(over="ignore"):  # a huge component gives an inf norm, refused below
        norm = np.linalg.norm(q, axis=-1, keepdims=True)
    bad = ~((norm >= MIN_NORM) & np.isfinite(norm))  # NaN fails both comparisons
    if bad.any():
        idx = tuple(int(i) for i in np.argwhere(bad[..., 0])[0])
        at = f" at index {list(idx)}" if idx else ""
        raise QuaternionError(f"quaternion{at} has norm {norm[idx][0]:.3g}: zero, denormal "
                              f"(< {MIN_NORM:g}) or not finite")
    return q / norm


def quat_rotate(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Rotate vectors v (..., 3) by unit quaternions q (..., 4)."""
    q = np.asarray(q, dtype=np.float64)
    v = np.asarray(v, dtype=np.float64)
    w, u = q[..., :1], q[..., 1:]
    t = 2.0 * np.cross(u, v)
    return v + w * t + np.cross(u, t)


def quat_from_axis_angle(axis: np.ndarray, angle: np.ndarray) -> np.ndarray:
    axis = np.asarray(axis, dtype=np.float64)
    half = 0.5 * np.asarray(angle, dtype=np.float64)[..., None]
    return np.concatenate([np.cos(half), np.sin(half) * axis], axis=-1)


def quat_to_matrix(q: np.ndarray) -> np.ndarray:
    w, x, y, z = np.moveaxis(quat_normalize(q), -1, 0)
    return np.stack(
        [
            np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
            np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
            np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1),
        ],
        axis=-2,
    )


def euler_xyz_from_quat(q: np.ndarray) -> np.ndarray:
    """Intrinsic x-y-z angles (a, b, c) with q = Rx(a) Ry(b) Rz(c); b in [-pi/2, pi/2]."""
    m = quat_to_matrix(q)
    a = np.arctan2(-m[..., 1, 2], m[..., 2, 2])
    b = np.arcsin(np.clip(m[..., 0, 2], -1.0, 1.0))
    c = np.arctan2(-m[..., 0, 1], m[..., 0, 0])
    return np.stack([a, b, c], axis=-1)


def quat_from_euler_xyz(angles: np.ndarray) -> np.ndarray:
    """Inverse of `euler_xyz_from_quat`: Rx(a) Ry(b) Rz(c)."""
    angles = np.asarray(angles, dtype=np.float64)
    ex, ey, ez = np.eye(3)
    qa = quat_from_axis_angle(ex, angles[..., 0])
    qb = quat_from_axis_angle(ey, angles[..., 1])
    qc = quat_from_axis_angle(ez, angles[..., 2])
    return quat_mul(quat_mul(qa, qb), qc)


def twist_angle(q: np.ndarray, axis: np.ndarray) -> np.ndarray:
    """Angle of the rotation about `axis` in the swing-twist decomposition of q."""
    q = np.asarray(q, dtype=np.float64)
    proj = np.sum(q[..., 1:] * np.asarray(axis, dtype=np.float64), axis=-1)
    ang = 2.0 * np.arctan2(proj, q[..., 0])
    return (ang + np.pi) % (2.0 * np.pi) - np.pi


def quat_slerp(a: np.ndarray, b: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Spherical interpolation from a (t=0) to b (t=1), shortest arc."""
    a = quat_normalize(a)
    b = quat_normalize(b)
    t = np.asarray(t, dtype=np.float64)[..., None]
    dot = np.sum(a * b, axis=-1, keepdims=True)
    b = np.where(dot < 0, -b, b)
    dot = np.abs(dot)
    theta = np.arccos(np.clip(dot, -1.0, 1.0))
    sin = np.sin(theta)
    near = sin < 1e-8
    safe = np.where(near, 1.0, sin)
    wa = np.where(near, 1.0 - t, np.sin((1.0 - t) * theta) / safe)
    wb = np.where(near, t, np.sin(t * theta) / safe)
    return quat_normalize(wa * a + wb * b)


def quat_to_rotvec(q: np.ndarray) -> np.ndarray:
    """Rotation vector (axis * angle) of unit quaternions, angle in [0, pi]."""
    q = quat_normalize(q)
    q = np.where(q[..., :1] < 0, -q, q)
    s = np.linalg.norm(q[..., 1:], axis=-1, keepdims=True)
    angle = 2.0 * np.arctan2(s, q[..., :1])
    scale = np.where(s > 1e-12, angle / np.where(s > 1e-12, s, 1.0), 2.0)
    return q[..., 1:] * scale


def angular_velocity(q0: np.ndarray, q1: np.ndarray, dt: float) -> np.ndarray:
    """World-frame angular velocity taking orientation q0 to q1 in dt."""
    return quat_to_rotvec(quat_mul(q1, quat_conjugate(q0))) / dt


def heading_angle(q: np.ndarray) -> np.ndarray:
    """Yaw of the body x axis projected on the ground plane (z-up)."""
    fwd = quat_rotate(q, np.array([1.0, 0.0, 0.0]))
    return np.arctan2(fwd[..., 1], fwd[..., 0])
