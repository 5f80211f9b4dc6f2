"""AMASS captures (SMPL-H / SMPL-X parameters) onto humanoid28.

An AMASS `.npz` holds per-frame axis-angle rotations `poses` (T, 3K: the root's global
orientation, then each joint relative to its parent), the root translation `trans` (T, 3),
the subject's shape `betas` and `mocap_framerate` (or `mocap_frame_rate`); z is up. The rest
skeleton comes from the user's own body-model file (no model can be shipped): joints =
J_regressor . (v_template + shapedirs . betas), parents from `kintree_table`. Only numpy reads
it (`.npz`, no pickles). The first 22 joints (the body; hands and face follow) are posed by
forward kinematics, the pelvis at joints[0] + trans, and retargeted like any skeleton.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from motionprior.motion.errors import MotionFileError
from motionprior.motion.motion import Motion
from motionprior.retarget import ik
from motionprior.retarget.source import RetargetReport, SourceMotion, retarget

SMPL_BODY = ("Pelvis", "L_Hip", "R_Hip", "Spine1", "L_Knee", "R_Knee", "Spine2", "L_Ankle",
             "R_Ankle", "Spine3", "L_Foot", "R_Foot", "Neck", "L_Collar", "R_Collar", "Head",
             "L_Shoulder", "R_Shoulder", "L_Elbow", "R_Elbow", "L_Wrist", "R_Wrist")
SMPL_PARENTS = (-1, 0, 0, 0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 9, 9, 12, 13, 14, 16, 17, 18, 19)
MODEL_KEYS = ("J_regressor", "v_template", "shapedirs", "kintree_table")


@dataclass(frozen=True)
class BodyModel:
    j_regressor: np.ndarray  # (J, V)
    v_template: np.ndarray  # (V, 3)
    shapedirs: np.ndarray  # (V, 3, B)
    parents: np.ndarray  # (J,), -1 for the root

    def joints(self, betas: np.ndarray) -> np.ndarray:
        """(J, 3) rest joints of a subject: J_regressor . (v_template + shapedirs . betas)."""
        n = min(len(betas), self.shapedirs.shape[2])
        shaped = self.v_template + self.shapedirs[:, :, :n] @ betas[:n]
        return self.j_regressor @ shaped


def _array(path: Path, data, key: str, ndim: int, kinds: str = "f") -> np.ndarray:
    if key not in data.files:
        raise MotionFileError(path, f"missing key {key!r}")
    try:
        arr = data[key]
    except ValueError:  # an object array would need pickles
        raise MotionFileError(path, f"{key!r} is not a plain numeric array") from None
    if arr.ndim != ndim or arr.dtype.kind not in kinds:
        raise MotionFileError(path, f"{key!r} must be a {ndim}-d numeric array, got "
                              f"{arr.dtype} {arr.shape}")
    if arr.dtype.kind == "f" and not np.all(np.isfinite(arr)):
        raise MotionFileError(path, f"{key!r} holds NaN or inf")
    return arr.astype(np.float64) if kinds == "f" else arr


def _open(path: Path):
    try:
        return np.load(path, allow_pickle=False)
    except FileNotFoundError:
        raise MotionFileError(path, "file not found") from None
    except Exception as e:
        raise MotionFileError(path, f"not a readable .npz archive ({e.__class__.__name__})"
                              ) from None


def load_body_model(path: str | Path) -> BodyModel:
    path = Path(path)
    with _open(path) as z:
        jr = _array(path, z, "J_regressor", 2)
        vt = _array(path, z, "v_template", 2)
        sd = _array(path, z, "shapedirs", 3)
        kt = _array(path, z, "kintree_table", 2, "iu")
    j, v = jr.shape
    if vt.shape != (v, 3) or sd.shape[:2] != (v, 3) or kt.shape != (2, j):
        raise MotionFileError(path, f"body model shapes do not match: J_regressor {jr.shape}, "
                              f"v_template {vt.shape}, shapedirs {sd.shape}, kintree_table "
                              f"{kt.shape}")
    parents = kt[0].astype(np.int64)
    parents[0] = -1  # stored as -1 or as uint32's largest value
    if np.any(parents[1:] < 0) or np.any(parents[1:] >= np.arange(1, j)):
        raise MotionFileError(path, "kintree_table: every joint's parent must come before it")
    if j < len(SMPL_BODY) or tuple(parents[:len(SMPL_BODY)]) != SMPL_PARENTS:
        raise MotionFileError(path, f"not an SMPL-family model: its first {len(SMPL_BODY)} "
                              "joints' parents are not SMPL's body tree")
    return BodyModel(jr, vt, sd, parents)


def rotvec_to_matrix(v: np.ndarray) -> np.ndarray:
    """(..., 3) axis-angle -> (..., 3, 3) rotation matrices (Rodrigues)."""
    angle = np.linalg.norm(v, axis=-1, keepdims=True)
    axis = v / np.where(angle > 1e-12, angle, 1.0)
    x, y, z = np.moveaxis(axis, -1, 0)
    zero = np.zeros_like(x)
    k = np.stack([np.stack([zero, -z, y], -1), np.stack([z, zero, -x], -1),
                  np.stack([-y, x, zero], -1)], -2)
    a = angle[..., None]
    return np.eye(3) + np.sin(a) * k + (1 - np.cos(a)) * (k @ k)


def amass_source(path: str | Path, model: BodyModel) -> SourceMotion:
    """The AMASS file's body joints posed by forward kinematics (metres, z up)."""
    path = Path(path)
    with _open(path) as z:
        poses = _array(path, z, "poses", 2)
        trans = _array(path, z, "trans", 2)
        betas = _array(path, z, "betas", 1)
        rate = next((k for k in ("mocap_framerate", "mocap_frame_rate") if k in z.files), None)
        if rate is None:
            raise MotionFileError(path, "missing key 'mocap_framerate' (or 'mocap_frame_rate')")
        fps = z[rate]
    t = poses.shape[0]
    joints = model.parents.shape[0]
    if poses.shape[1] != 3 * joints:
        raise MotionFileError(path, f"'poses' holds {poses.shape[1]} values per frame; the body "
                              f"model's {joints} joints need {3 * joints}")
    if trans.shape != (t, 3):
        raise MotionFileError(path, f"'trans' must be ({t}, 3), got {trans.shape}")
    if fps.shape != () or fps.dtype.kind not in "iuf" or not (0 < float(fps) < 10_000):
        raise MotionFileError(path, f"{rate!r} must be a frame rate in (0, 10000), got {fps!r}")
    rest = model.joints(betas)[:len(SMPL_BODY)]
    local = rotvec_to_matrix(poses.reshape(t, joints, 3)[:, :len(SMPL_BODY)])
    pos = np.zeros((t, len(SMPL_BODY), 3))
    rot = np.zeros((t, len(SMPL_BODY), 3, 3))
    pos[:, 0], rot[:, 0] = rest[0] + trans, local[:, 0]
    for j, p in enumerate(SMPL_PARENTS[1:], start=1):
        rot[:, j] = rot[:, p] @ local[:, j]
        pos[:, j] = pos[:, p] + rot[:, p] @ (rest[j] - rest[p])
    return SourceMotion(SMPL_BODY, pos, rot, rest, float(fps))


def is_amass(path: str | Path) -> bool:
    """An .npz with AMASS's `poses` key (the rest is checked when it is read)."""
    try:
        with np.load(path, allow_pickle=False) as z:
            return "poses" in z.files
    except Exception:
        return False


def amass_to_motion(path: str | Path, body_model: str | Path, scale: float | None = None,
                    ik_cfg: ik.IKConfig | None = None) -> tuple[Motion, RetargetReport]:
    return retarget(amass_source(path, load_body_model(body_model)), path, scale, ik_cfg)
