"""The training data of a config: a clip name/file (BVH captures included) or a YAML
manifest, with kinematics."""

from __future__ import annotations

from motionprior.motion.dataset import is_dataset, load_dataset
from motionprior.motion.errors import MotionFileError
from motionprior.motion.library import MotionLibrary, read_manifest
from motionprior.retarget.load import load_clip
from motionprior.sim.kinematics import with_kinematics


def build_library(motion: str) -> MotionLibrary:
    """A clip name/file, a built dataset (its train split), or a YAML manifest of clips with
    weights. A bad clip of a manifest is reported with the manifest and the entry that names
    it."""
    if motion.endswith(".npz") and is_dataset(motion):
        clips, weights = load_dataset(motion).select("train")
        if not clips:
            raise MotionFileError(motion, "the dataset has no train clips")
        try:
            return MotionLibrary([with_kinematics(m) for m in clips], weights)
        except ValueError as e:
            raise MotionFileError(motion, str(e)) from None
    if not motion.endswith((".yaml", ".yml")):
        return MotionLibrary([with_kinematics(load_clip(motion)[0])])
    items = read_manifest(motion)
    clips = []
    for i, (f, _) in enumerate(items):
        try:
            clips.append(with_kinematics(load_clip(f)[0]))
        except MotionFileError as e:
            raise MotionFileError(motion, f"motions[{i}]: {e}") from None
    try:
        return MotionLibrary(clips, [w for _, w in items])
    except ValueError as e:
        raise MotionFileError(motion, str(e)) from None
