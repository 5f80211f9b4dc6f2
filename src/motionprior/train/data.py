"""The training data of a config: a clip name/file (BVH captures included), a built dataset
(.npz) or a dataset manifest (.yaml, built in memory), with kinematics."""

from __future__ import annotations

from motionprior.datasets.build import build_manifest
from motionprior.motion.dataset import Dataset, is_dataset, load_dataset
from motionprior.motion.errors import MotionFileError
from motionprior.motion.library import MotionLibrary
from motionprior.retarget.load import load_clip
from motionprior.sim.kinematics import with_kinematics


def is_manifest(motion: str) -> bool:
    return motion.endswith((".yaml", ".yml"))


def build_library(motion: str) -> MotionLibrary:
    """A clip name/file, or the train split of a built dataset or of a dataset manifest (the
    one manifest format, `datasets/manifest.py`; a clip it cannot read is an error)."""
    if is_manifest(motion) or (motion.endswith(".npz") and is_dataset(motion)):
        data: Dataset = build_manifest(motion) if is_manifest(motion) else load_dataset(motion)
        clips, weights = data.select("train")
        if not clips:
            raise MotionFileError(motion, "the dataset has no train clips")
        try:
            return MotionLibrary([with_kinematics(m) for m in clips], weights)
        except ValueError as e:
            raise MotionFileError(motion, str(e)) from None
    return MotionLibrary([with_kinematics(load_clip(motion)[0])])
