"""Any clip by name or path: captures (BVH, AMASS) are retargeted, humanoid28 clips load as
they are (a BVH file on humanoid28's own skeleton, as `motion export` writes, converts
exactly)."""

from __future__ import annotations

from pathlib import Path

from motionprior.motion.bvh import load_bvh
from motionprior.motion.bvh_humanoid28 import from_bvh, is_humanoid28
from motionprior.motion.errors import MotionFileError
from motionprior.motion.io import load_motion, resolve_motion
from motionprior.motion.motion import Motion
from motionprior.retarget.amass import amass_to_motion, is_amass
from motionprior.retarget.bvh_import import retarget_bvh
from motionprior.retarget.source import RetargetReport


def load_clip(name_or_path: str | Path, scale: float | None = None,
              body_model: str | Path | None = None) -> tuple[Motion, RetargetReport | None]:
    """The clip as a humanoid28 Motion, and the retarget report of a retargeted capture (else
    None). `scale` (metres per file unit) applies to retargeted captures only; an AMASS file
    needs `body_model` (an SMPL-H / SMPL-X model .npz)."""
    path = resolve_motion(name_or_path)
    if path.suffix.lower() == ".npz" and is_amass(path):
        if body_model is None:
            raise MotionFileError(path, "an AMASS file: pass its body model (--body-model "
                                  "SMPL-H or SMPL-X .npz)")
        return amass_to_motion(path, body_model, scale)
    if path.suffix.lower() == ".bvh":
        bvh = load_bvh(path)
        if is_humanoid28(bvh):
            return from_bvh(bvh, path), None
        return retarget_bvh(bvh, path, scale)
    return load_motion(path), None
