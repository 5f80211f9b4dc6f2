"""DeepMimic humanoid3d motion files (`.txt`, JSON) onto humanoid28.

Format: {"Loop": "wrap"|"none"|..., "Frames": [[duration, root pos (3), root quat w-x-y-z (4),
then per joint a quaternion w-x-y-z (ball) or one angle (knee, elbow)], ...]}, y-up. A frame's
duration is the time to the next frame, so the last one is unused (often 0).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from motionprior.characters.humanoid28 import (
    DEEPMIMIC_FRAME_JOINTS,
    NUM_DOF,
    dof_slices,
    joint_ranges,
)
from motionprior.motion import quat as Q
from motionprior.motion.errors import MotionFileError
from motionprior.motion.motion import Motion, interpolate

FRAME_WIDTH = 1 + 3 + 4 + sum(n for _, n in DEEPMIMIC_FRAME_JOINTS)  # 44
# y-up -> z-up: +90 degrees about x.
_Q_R = np.array([np.cos(np.pi / 4), np.sin(np.pi / 4), 0.0, 0.0])


def yup_to_zup_vec(v: np.ndarray) -> np.ndarray:
    return np.stack([v[..., 0], -v[..., 2], v[..., 1]], axis=-1)


def yup_to_zup_quat(q: np.ndarray) -> np.ndarray:
    """Conjugate a rotation by R: the same rotation expressed in the z-up frames."""
    return Q.quat_mul(Q.quat_mul(_Q_R, q), Q.quat_conjugate(_Q_R))


def ball_to_hinges(q_local: np.ndarray) -> np.ndarray:
    """(T, 4) local rotations -> (T, 3) intrinsic x-y-z hinge angles, continuous in time."""
    ang = np.unwrap(Q.euler_xyz_from_quat(Q.quat_normalize(q_local)), axis=0)
    # keep the clip's angles centred near zero after unwrapping
    shift = np.round(ang.mean(axis=0) / (2 * np.pi)) * 2 * np.pi
    return ang - shift


def fold_into_limits(joint_pos: np.ndarray) -> np.ndarray:
    """Shift each angle by a multiple of 2 pi toward its hinge's range (the same rotation).

    Unwrapping Euler angles through gimbal lock can leave a hinge one turn away from its
    range (e.g. 8.2 rad for a shoulder limited to [-0.7, 3.14]); health checks and clamping
    must see the in-range representative."""
    lims = joint_ranges()
    lo, hi = lims[:, 0], lims[:, 1]
    best = joint_pos.copy()
    best_gap = np.maximum(lo - best, 0) + np.maximum(best - hi, 0)
    for k in (-2, -1, 1, 2):
        cand = joint_pos + 2 * np.pi * k
        gap = np.maximum(lo - cand, 0) + np.maximum(cand - hi, 0)
        better = gap < best_gap - 1e-9
        best = np.where(better, cand, best)
        best_gap = np.where(better, gap, best_gap)
    return best


def _read_json(path: Path) -> dict:
    try:
        text = path.read_text()
    except FileNotFoundError:
        raise MotionFileError(path, "file not found") from None
    except (OSError, UnicodeDecodeError) as e:
        raise MotionFileError(path, f"cannot read file ({e.__class__.__name__})") from None
    try:
        data = json.loads(text)
    except json.JSONDecodeError as e:
        raise MotionFileError(path, f"invalid JSON: {e.msg} at line {e.lineno}") from None
    if not isinstance(data, dict) or "Frames" not in data:
        raise MotionFileError(path, "not a DeepMimic motion: no 'Frames' list")
    return data


def load_deepmimic(path: str | Path, name: str | None = None) -> Motion:
    """Read a DeepMimic humanoid3d clip, convert to z-up and to 28 hinge angles."""
    path = Path(path)
    data = _read_json(path)
    frames = data["Frames"]
    if not isinstance(frames, list) or len(frames) == 0:
        raise MotionFileError(path, "empty clip: 'Frames' has no rows")
    widths = {len(f) if isinstance(f, list) else -1 for f in frames}
    if widths != {FRAME_WIDTH}:
        bad = next(i for i, f in enumerate(frames)
                   if not isinstance(f, list) or len(f) != FRAME_WIDTH)
        got = len(frames[bad]) if isinstance(frames[bad], list) else type(frames[bad]).__name__
        raise MotionFileError(path, f"frame {bad} has {got} columns, expected {FRAME_WIDTH}")
    try:
        arr = np.asarray(frames, dtype=np.float64)
    except (TypeError, ValueError):
        raise MotionFileError(path, "frames contain non-numeric values") from None
    if not np.all(np.isfinite(arr)):
        row = int(np.argwhere(~np.isfinite(arr))[0, 0])
        raise MotionFileError(path, f"NaN or inf in frame {row}")
    if arr.shape[0] < 2:
        raise MotionFileError(path, f"clip has {arr.shape[0]} frame; at least 2 are needed")
    durations = arr[:-1, 0]
    if np.any(durations <= 0):
        row = int(np.argmax(durations <= 0))
        raise MotionFileError(path, f"frame {row} has non-positive duration {durations[row]}")
    loop = str(data.get("Loop", "none")).lower() == "wrap"

    root_pos = yup_to_zup_vec(arr[:, 1:4])
    root_quat = Q.quat_normalize(yup_to_zup_quat(Q.quat_normalize(arr[:, 4:8])))
    joint_pos = np.zeros((arr.shape[0], NUM_DOF))
    slices = dof_slices()
    col = 8
    for joint, width in DEEPMIMIC_FRAME_JOINTS:
        vals = arr[:, col:col + width]
        col += width
        if width == 4:
            if np.any(np.linalg.norm(vals, axis=1) < 1e-6):
                raise MotionFileError(path, f"zero quaternion for joint {joint}")
            joint_pos[:, slices[joint]] = ball_to_hinges(yup_to_zup_quat(vals))
        else:  # revolute about DeepMimic's local z, which is the hinge axis (0,-1,0)
            joint_pos[:, slices[joint]] = vals
    joint_pos = fold_into_limits(joint_pos)
    times = np.concatenate([[0.0], np.cumsum(durations)])
    dt = float(np.median(durations))
    motion = Motion(name=name or path.stem.removeprefix("humanoid3d_"), source=str(path),
                    fps=1.0 / dt, loop=loop, root_pos=root_pos, root_quat=root_quat,
                    joint_pos=joint_pos)
    if np.max(np.abs(durations - dt)) > 1e-4 * dt:
        motion = _resample_uniform(motion, times, dt)
    return motion


def _resample_uniform(motion: Motion, times: np.ndarray, dt: float) -> Motion:
    """Clips with uneven frame durations are resampled at their median step."""
    # Treat the frames as uniform in index, then map the uniform grid to fractional indices.
    n = int(round(times[-1] / dt)) + 1
    grid = np.linspace(0.0, times[-1], n)
    frac = np.interp(grid, times, np.arange(len(times)))
    idx_motion = Motion(name=motion.name, source=motion.source, fps=1.0, loop=False,
                        root_pos=motion.root_pos, root_quat=motion.root_quat,
                        joint_pos=motion.joint_pos)
    s = interpolate(idx_motion, frac)
    return Motion(name=motion.name, source=motion.source, fps=(n - 1) / times[-1],
                  loop=motion.loop, root_pos=s["root_pos"], root_quat=s["root_quat"],
                  joint_pos=s["joint_pos"], fixes=("resampled-uniform",))
