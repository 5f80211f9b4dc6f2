"""humanoid28 clips as BVH (y up, for animation tools) and back, exactly.

The BVH skeleton is humanoid28's: one joint per body (the welded hands have no channels),
offsets from `humanoid28.BODIES`, coordinates turned from our z-up frame to the y-up one by
M = Rx(-90 deg): (x, y, z) -> (x, z, -y). A rotation about an axis u becomes one about M u, so
a ball joint's hinges Rx(a) Ry(b) Rz(c) are the channels ``Xrotation Zrotation Yrotation``
with angles (a, -b, c), and a knee or elbow (about -y) is ``Zrotation``. The root carries
``Xposition Yposition Zposition Xrotation Yrotation Zrotation``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from motionprior.characters import humanoid28 as H
from motionprior.motion import quat as Q
from motionprior.motion.bvh import Bvh, BvhJoint
from motionprior.motion.errors import MotionFileError
from motionprior.motion.motion import Motion

UNIT_SCALE = {"m": 1.0, "cm": 100.0}  # file units per metre
M = np.array([[1.0, 0, 0], [0, 0, 1], [0, -1, 0]])  # z up -> y up
_Q_M = np.array([np.cos(-np.pi / 4), np.sin(-np.pi / 4), 0.0, 0.0])  # M as a quaternion
ROOT_CHANNELS = ("Xposition", "Yposition", "Zposition", "Xrotation", "Yrotation", "Zrotation")
BALL_CHANNELS = ("Xrotation", "Zrotation", "Yrotation")
HINGE_CHANNELS = ("Zrotation",)
# channel value = sign * hinge angle: a ball joint's (x, y, z) hinges, a knee's or elbow's one
CHANNEL_SIGNS = {"ball": np.array([1.0, -1.0, 1.0]), "hinge": np.array([1.0])}
# End Sites of the leaves (body frame, metres): the top of the head, the hands' and toes' tips
END_SITES = {"head": (0.0, 0.0, 0.28), "right_hand": (0.0, 0.0, -0.06),
             "left_hand": (0.0, 0.0, -0.06), "right_foot": (0.13, 0.0, -0.05),
             "left_foot": (0.13, 0.0, -0.05)}


def _channels(body: H.BodySpec) -> tuple[str, ...]:
    return {"free": ROOT_CHANNELS, "ball": BALL_CHANNELS, "hinge": HINGE_CHANNELS,
            "fixed": ()}[body.joint_type]


def skeleton(unit: str = "m") -> tuple[BvhJoint, ...]:
    s = UNIT_SCALE[unit]
    return tuple(
        BvhJoint(b.name, -1 if b.parent is None else H.BODY_NAMES.index(b.parent),
                 M @ np.array(b.pos, dtype=np.float64) * s, _channels(b),
                 M @ np.array(END_SITES[b.name]) * s if b.name in END_SITES else None)
        for b in H.BODIES)


def to_bvh(root_pos: np.ndarray, root_quat: np.ndarray, joint_pos: np.ndarray, fps: float,
           unit: str = "m") -> Bvh:
    """(T, 3), (T, 4) w-x-y-z, (T, 28) humanoid28 frames -> a BVH motion."""
    if unit not in UNIT_SCALE:
        raise ValueError(f"unit must be one of {', '.join(UNIT_SCALE)}, got {unit!r}")
    q = Q.quat_mul(Q.quat_mul(np.broadcast_to(_Q_M, root_quat.shape), root_quat),
                   Q.quat_conjugate(np.broadcast_to(_Q_M, root_quat.shape)))
    root_rot = np.unwrap(Q.euler_xyz_from_quat(q), axis=0)
    cols = [root_pos @ M.T * UNIT_SCALE[unit], np.rad2deg(root_rot)]
    dofs = H.dof_slices()
    for body in H.BODIES[1:]:
        if body.joint_type in CHANNEL_SIGNS:  # welded bodies have no channels
            cols.append(np.rad2deg(joint_pos[:, dofs[body.joint]]
                                   * CHANNEL_SIGNS[body.joint_type]))
    return Bvh(skeleton(unit), 1.0 / fps, np.concatenate(cols, axis=1))


def is_humanoid28(bvh: Bvh) -> bool:
    """Whether a BVH file claims humanoid28's skeleton (its body names, in order)."""
    return bvh.names == H.BODY_NAMES


def from_bvh(bvh: Bvh, path: str | Path) -> Motion:
    """Exact inverse of `to_bvh` for a file on humanoid28's skeleton (any length unit)."""
    ref = skeleton("m")
    knee = H.BODY_NAMES.index("right_shin")
    per_metre = float(np.linalg.norm(bvh.joints[knee].offset) / np.linalg.norm(ref[knee].offset))
    for got, want in zip(bvh.joints, ref, strict=True):
        if got.parent != want.parent or got.channels != want.channels:
            raise MotionFileError(path, f"joint {got.name}: parent or channels are not "
                                  f"humanoid28's ({' '.join(want.channels) or 'none'})")
        if np.abs(got.offset / per_metre - want.offset).max() > 1e-4:
            raise MotionFileError(path, f"joint {got.name}: offset "
                                  f"{np.round(got.offset, 5).tolist()} is not humanoid28's bone "
                                  f"at {per_metre:g} units per metre")
    v = bvh.values
    root_pos = v[:, :3] @ M / per_metre
    q = Q.quat_from_euler_xyz(np.deg2rad(v[:, 3:6]))
    root_quat = Q.quat_mul(Q.quat_mul(Q.quat_conjugate(np.broadcast_to(_Q_M, q.shape)), q),
                           np.broadcast_to(_Q_M, q.shape))
    root_quat *= np.where(root_quat[:, :1] < 0, -1.0, 1.0)
    joint_pos = np.zeros((bvh.num_frames, H.NUM_DOF))
    dofs = H.dof_slices()
    for body, sl in zip(H.BODIES[1:], bvh.channel_slices()[1:], strict=True):
        if body.joint_type in CHANNEL_SIGNS:
            joint_pos[:, dofs[body.joint]] = (np.deg2rad(v[:, sl])
                                              * CHANNEL_SIGNS[body.joint_type])
    return Motion(Path(path).stem, str(path), 1.0 / bvh.frame_time, False, root_pos,
                  root_quat, joint_pos)
