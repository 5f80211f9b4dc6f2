"""The training data of a config: a clip name/file (BVH captures included), a built dataset
(.npz) or a dataset manifest (.yaml, built in memory), with kinematics."""

from __future__ import annotations

from motionprior.datasets.build import build_manifest
from motionprior.motion import health
from motionprior.motion.dataset import Dataset, is_dataset, load_dataset
from motionprior.motion.errors import MotionFileError
from motionprior.motion.io import builtin_clips, pybullet_clips
from motionprior.motion.library import MotionLibrary
from motionprior.retarget.load import load_clip
from motionprior.sim.kinematics import with_kinematics
from motionprior.train.config import TrainConfig


def is_manifest(motion: str) -> bool:
    return motion.endswith((".yaml", ".yml"))


def is_collection(motion: str) -> bool:
    """A dataset manifest or a built dataset: several clips, checked when built."""
    return is_manifest(motion) or (motion.endswith(".npz") and is_dataset(motion))


def build_library(motion: str, ground: str = "none") -> MotionLibrary:
    """A clip name/file, or the train split of a built dataset or of a dataset manifest (the
    one manifest format, `datasets/manifest.py`; a clip it cannot read is an error).
    `ground` ('clip' or 'frame') grounds a single clip file (`health.ground`)."""
    if is_collection(motion):
        data: Dataset = build_manifest(motion) if is_manifest(motion) else load_dataset(motion)
        clips, weights = data.select("train")
        if not clips:
            raise MotionFileError(motion, "the dataset has no train clips")
        try:
            return MotionLibrary([with_kinematics(m) for m in clips], weights)
        except ValueError as e:
            raise MotionFileError(motion, str(e)) from None
    clip = with_kinematics(load_clip(motion)[0])
    if ground != "none":
        if is_builtin(motion):
            raise MotionFileError(motion, "--ground is for your own clip files; the built-in "
                                  "clips are grounded already")
        clip = health.ground(clip, ground)
    return MotionLibrary([clip])


def run_library(cfg: TrainConfig) -> MotionLibrary:
    """The training data a config names (its clip, grounded as it says)."""
    return build_library(cfg.motion, cfg.ground)


def is_builtin(motion: str) -> bool:
    return motion in builtin_clips() or motion in pybullet_clips()


def capture_warnings(motion: str, library: MotionLibrary) -> list[str]:
    """`motion info`'s health findings for a clip file of the user's (none for built-in clips,
    datasets and manifests, which are checked when built): printed when training starts."""
    if is_builtin(motion) or is_collection(motion):
        return []
    m = library.motions[0]
    return [f"{motion}: {f}" for f in health.findings(health.inspect(m), m.fps)]
