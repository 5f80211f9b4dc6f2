"""Left/right mirroring of humanoid28 clips (the reflection y -> -y of the sagittal plane).

A reflection S = diag(1, -1, 1) turns a rotation R into S R S: about x or z the angle changes
sign, about y it does not. So each hinge takes its left/right partner's angle, negated for x
and z hinges (the knees and elbows turn about -y: unchanged); the root's position has y
negated and its quaternion (w, x, y, z) becomes (w, -x, y, -z). humanoid28's limits are
mirror images (right shoulder x in [-3.14, 0.5], left in [-0.5, 3.14]), so mirrored clips stay
in range.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from motionprior.characters.humanoid28 import HINGES
from motionprior.motion.motion import Motion


def _partner(name: str) -> str:
    for a, b in (("right_", "left_"), ("left_", "right_")):
        if name.startswith(a):
            return b + name[len(a):]
    return name


NAMES = [h.name for h in HINGES]
PARTNER = np.array([NAMES.index(_partner(n)) for n in NAMES])
SIGN = np.array([-1.0 if h.axis in ((1.0, 0, 0), (0, 0, 1.0)) else 1.0 for h in HINGES])


def mirror(motion: Motion) -> Motion:
    """The clip with left and right swapped (named NAME-mirror; kinematics dropped)."""
    root_pos = motion.root_pos * np.array([1.0, -1.0, 1.0])
    root_quat = motion.root_quat * np.array([1.0, -1.0, 1.0, -1.0])
    joint_pos = motion.joint_pos[:, PARTNER] * SIGN
    return replace(motion, name=f"{motion.name}-mirror", root_pos=root_pos,
                   root_quat=root_quat, joint_pos=joint_pos, body_pos=None, body_quat=None,
                   fixes=(*motion.fixes, "mirror"))
