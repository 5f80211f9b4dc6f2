"""BVH captures onto humanoid28: the file's forward kinematics as a `SourceMotion` (its
rest pose: every channel zero), less a leading calibration frame, retargeted."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from motionprior.motion.bvh import Bvh, forward_kinematics, load_bvh
from motionprior.motion.motion import Motion
from motionprior.retarget import ik
from motionprior.retarget.source import RetargetReport, SourceMotion, retarget


def bvh_source(bvh: Bvh) -> SourceMotion:
    positions, rotations, _ = forward_kinematics(bvh)
    rest = Bvh(bvh.joints, bvh.frame_time, np.zeros((1, bvh.values.shape[1])))
    return SourceMotion(bvh.names, positions, rotations, forward_kinematics(rest)[0][0],
                        1.0 / bvh.frame_time)


REST_JUMP_DEG, REST_JUMP_RATIO = 30.0, 10.0


def drop_rest_frame(bvh: Bvh) -> tuple[Bvh, bool]:
    """Without its first frame where that is a calibration pose, not part of the capture: a
    rotation channel jumps over 30 degrees to the second frame, 10 times the clip's largest
    usual (median over frames) step. Many CMU conversions begin so."""
    if bvh.num_frames < 3:
        return bvh, False
    rot = [i for sl, j in zip(bvh.channel_slices(), bvh.joints, strict=True)
           for i, c in zip(range(sl.start, sl.stop), j.channels, strict=True)
           if c.endswith("rotation")]
    steps = np.abs(np.diff(bvh.values[:, rot], axis=0)).max(1)
    if steps[0] > max(REST_JUMP_DEG, REST_JUMP_RATIO * float(np.median(steps[1:]))):
        return Bvh(bvh.joints, bvh.frame_time, bvh.values[1:]), True
    return bvh, False


def bvh_to_motion(path: str | Path, scale: float | None = None,
                  ik_cfg: ik.IKConfig | None = None) -> tuple[Motion, RetargetReport]:
    """Retarget a BVH capture onto humanoid28 (a non-looping clip at the file's frame rate)."""
    return retarget_bvh(load_bvh(path), path, scale, ik_cfg)


def retarget_bvh(bvh: Bvh, path: str | Path, scale: float | None = None,
                 ik_cfg: ik.IKConfig | None = None) -> tuple[Motion, RetargetReport]:
    bvh, dropped = drop_rest_frame(bvh)
    return retarget(bvh_source(bvh), path, scale, ik_cfg, dropped)
