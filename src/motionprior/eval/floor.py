"""Conversion floor: how far converting a poselib clip onto humanoid28 moves its bodies.

The source file's own forward kinematics (poselib's, over its skeleton) are compared with
MuJoCo's forward kinematics of the converted Motion, by the AMP pose error. This is the error
any policy tracking the converted clip starts from; it should be ~0 for AMP-humanoid files
(same skeleton), and it catches conversion bugs (wrong Euler order, lost swing on a hinge).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from motionprior.characters.humanoid28 import BODY_NAMES
from motionprior.motion.amp_humanoid import poselib_to_motion
from motionprior.motion.pose_error import pose_error_per_frame
from motionprior.motion.poselib import load_poselib
from motionprior.sim.kinematics import with_kinematics


def conversion_floor(path: str | Path) -> dict[str, float]:
    """Per-frame pose error (m) between a poselib file's FK and its humanoid28 conversion."""
    path = Path(path)
    clip = load_poselib(path)
    ours = with_kinematics(poselib_to_motion(clip, path))
    src_pos, _ = clip.global_transforms()
    order = [clip.node_names.index(n) for n in BODY_NAMES]
    per_frame = pose_error_per_frame(ours.body_pos, src_pos[:, order])
    # Absolute positions too: pose error is root-relative, so a root offset would hide there.
    world = np.linalg.norm(ours.body_pos - src_pos[:, order], axis=-1)
    return {
        "mean_m": float(per_frame.mean()),
        "max_m": float(per_frame.max()),
        "max_body_world_m": float(world.max()),
        "frames": int(per_frame.shape[0]),
    }
