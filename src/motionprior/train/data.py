"""The training data of a config: a clip name/file or a YAML manifest, with kinematics."""

from __future__ import annotations

from motionprior.motion.io import load_motion
from motionprior.motion.library import MotionLibrary, read_manifest
from motionprior.sim.kinematics import with_kinematics


def build_library(motion: str) -> MotionLibrary:
    """A clip name/file, or a YAML manifest of clips with weights."""
    if motion.endswith((".yaml", ".yml")):
        items = read_manifest(motion)
        return MotionLibrary([with_kinematics(load_motion(f)) for f, _ in items],
                             [w for _, w in items])
    return MotionLibrary([with_kinematics(load_motion(motion))])
