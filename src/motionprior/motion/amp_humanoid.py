"""poselib clips of the AMP humanoid (IsaacGymEnvs, ProtoMotions) onto humanoid28.

The AMP humanoid's poselib skeleton has the same 15 bodies, tree and z-up body frames as
humanoid28, so conversion is a change of parametrisation, not a retarget: ball joints are the
intrinsic x-y-z Euler angles of each local rotation (humanoid28 applies hinges x, then y, then
z), knees and elbows are the twist about the revolute axis. Other skeletons (e.g. the 24-body
SMPL humanoid) are refused rather than guessed at.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from motionprior.characters.humanoid28 import (
    BODIES,
    BODY_NAMES,
    NUM_DOF,
    REVOLUTE_AXIS,
    dof_slices,
)
from motionprior.motion import quat as Q
from motionprior.motion.deepmimic import ball_to_hinges, fold_into_limits
from motionprior.motion.errors import MotionFileError
from motionprior.motion.motion import Motion
from motionprior.motion.poselib import PoselibClip
from motionprior.motion.validate import check_frames, file_errors

# Offsets are the skeleton's bone lengths; a file whose bones differ would convert to a
# different pose, so anything beyond float32 rounding of the shipped files is refused.
OFFSET_TOLERANCE_M = 1e-3


def check_amp_skeleton(clip: PoselibClip, path: str | Path) -> None:
    """Raise MotionFileError unless the clip's skeleton is humanoid28's (names, tree, bones)."""
    if clip.num_bodies != len(BODY_NAMES):
        raise MotionFileError(
            path, f"skeleton has {clip.num_bodies} bodies ({', '.join(clip.node_names[:4])}, "
            f"...); only the 15-body AMP humanoid ({', '.join(BODY_NAMES[:3])}, ...) converts")
    if tuple(clip.node_names) != BODY_NAMES:
        pairs = [(n, m) for n, m in zip(clip.node_names, BODY_NAMES, strict=True) if n != m]
        raise MotionFileError(path, f"skeleton bodies {[n for n, _ in pairs]} are not "
                              f"humanoid28's {[m for _, m in pairs]}")
    want_parents = [-1] + [BODY_NAMES.index(b.parent) for b in BODIES[1:]]
    if clip.parents.tolist() != want_parents:
        raise MotionFileError(path, f"skeleton parents {clip.parents.tolist()} differ from "
                              f"humanoid28's {want_parents}")
    # The root offset is unused by poselib (root_translation replaces it).
    want = np.array([b.pos for b in BODIES], dtype=np.float64)
    err = np.linalg.norm(clip.local_translation[1:] - want[1:], axis=1)
    if err.max() > OFFSET_TOLERANCE_M:
        j = int(np.argmax(err)) + 1
        raise MotionFileError(path, f"body {BODY_NAMES[j]} offset differs from humanoid28's by "
                              f"{err.max():.4f} m")


def poselib_to_motion(clip: PoselibClip, source: str | Path | None = None) -> Motion:
    """Convert an AMP-humanoid poselib clip to a (non-looping) humanoid28 Motion."""
    path = source if source is not None else clip.name
    check_amp_skeleton(clip, path)
    if clip.num_frames < 2:
        raise MotionFileError(path, f"clip has {clip.num_frames} frame; at least 2 are needed")
    with file_errors(path):  # a clip built by hand (not by load_poselib) may still be bad
        rot = Q.quat_normalize(clip.local_rotation)
        joint_pos = np.zeros((clip.num_frames, NUM_DOF))
        slices = dof_slices()
        for j, body in enumerate(BODIES):
            if body.joint_type == "ball":
                joint_pos[:, slices[body.joint]] = ball_to_hinges(rot[:, j])
            elif body.joint_type == "hinge":
                # Any swing off the hinge axis is dropped; the conversion floor measures it.
                angle = np.unwrap(Q.twist_angle(rot[:, j], np.array(REVOLUTE_AXIS)))
                joint_pos[:, slices[body.joint]] = angle[:, None]
        root_pos = np.array(clip.root_translation, dtype=np.float64)
        joint_pos = fold_into_limits(joint_pos)
        check_frames(path, clip.fps, root_pos, rot[:, 0], joint_pos)
        return Motion(name=clip.name, source=str(path), fps=float(clip.fps), loop=False,
                      root_pos=root_pos, root_quat=rot[:, 0].copy(), joint_pos=joint_pos)
