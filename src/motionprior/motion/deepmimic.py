"""DeepMimic humanoid3d motion files (`.txt`, JSON) onto humanoid28.

Format: {"Loop": "wrap"|"none", "Frames": [[duration, root pos (3), root quat w-x-y-z (4),
then per joint a quaternion w-x-y-z (ball) or one angle (knee, elbow)], ...]}, y-up. A frame's
duration is the time to the next frame, so the last one is unused (often 0).

Strict, like the format's own reader (DeepMimic's cMotion::LoadJson): only its keys, an exact
loop mode (absent means "none", as there), JSON numbers only in frames (no strings, booleans or
nulls), no zero-norm or absurdly long quaternions, frame durations within the bounds of
`motion.validate`, which then checks the converted frames.
"""

from __future__ import annotations

import json
import math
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
from motionprior.motion.validate import (
    MAX_FPS,
    MAX_FRAMES,
    MIN_FPS,
    check_frames,
    check_quats,
    did_you_mean,
    file_errors,
)

FRAME_WIDTH = 1 + 3 + 4 + sum(n for _, n in DEEPMIMIC_FRAME_JOINTS)  # 44
# DeepMimic's own top-level keys (cMotion::LoadJson); any other key is refused, so a misspelt
# "Lop" is not silently read as a non-looping clip.
_KEYS = ("Loop", "Frames", "VelFilterCutoff", "CycleSyncRootPos", "CycleSyncRootRot",
         "CycleSyncRootHeight", "RightJoints", "LeftJoints")
_LOOP_MODES = {"wrap": True, "none": False}  # DeepMimic's "mirror" is not supported
# Quaternions are normalised, as DeepMimic's reader does: the shipped clips' joint quaternions
# are up to 0.42 off unit length (kick). Refused: zero-norm or denormal ones (no direction), and
# norms beyond 10, which are a corrupt value rather than rounding.
QUAT_NORM_TOL = 9.0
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
    except RecursionError:
        raise MotionFileError(path, "invalid JSON: nested too deeply") from None
    except ValueError as e:  # e.g. an integer literal longer than Python converts
        raise MotionFileError(path, f"invalid JSON: {e}") from None
    if not isinstance(data, dict):
        raise MotionFileError(path, f"not a DeepMimic motion: the file holds a JSON "
                              f"{type(data).__name__}, not an object with a 'Frames' list")
    if "Frames" not in data:
        hint = next((f" (is {k!r:.20} meant to be 'Frames'?)" for k in data
                     if did_you_mean(k, ["Frames"])), "")
        raise MotionFileError(path, f"not a DeepMimic motion: no 'Frames' list{hint}")
    unknown = [k for k in data if k not in _KEYS]
    if unknown:
        raise MotionFileError(path, f"unknown key {unknown[0]!r}{did_you_mean(unknown[0], _KEYS)}"
                              f"; DeepMimic motion keys are {', '.join(_KEYS)}")
    return data


def _loop_mode(path: Path, data: dict) -> bool:
    """The loop mode, checked like DeepMimic's ParseLoop (exact strings; absent means none),
    and the format's other keys, which we do not use, checked for type (and for cycle-sync
    settings our looping does not implement)."""
    raw = data.get("Loop", "none")
    if not isinstance(raw, str):
        raise MotionFileError(path, f"'Loop' must be a string ('wrap' or 'none'), got "
                              f"{type(raw).__name__} {raw!r:.40}")
    if raw not in _LOOP_MODES:
        raise MotionFileError(path, f"'Loop' is {raw!r:.40}; expected 'wrap' or 'none'")
    loop = _LOOP_MODES[raw]
    for key, want in (("CycleSyncRootPos", True), ("CycleSyncRootRot", False),
                      ("CycleSyncRootHeight", False)):
        value = data.get(key, want)
        if not isinstance(value, bool):
            raise MotionFileError(path, f"'{key}' must be true or false, got {value!r:.40}")
        if loop and value != want:  # our loops shift the root on the ground, never turn it
            raise MotionFileError(path, f"'{key}': {str(value).lower()} is not supported "
                                  f"(looping clips are read as {key}: {str(want).lower()})")
    cutoff = data.get("VelFilterCutoff", -1.0)
    if type(cutoff) not in (int, float) or (type(cutoff) is float and not math.isfinite(cutoff)):
        raise MotionFileError(path, f"'VelFilterCutoff' must be a finite number, got "
                              f"{cutoff!r:.40}")
    for key in ("RightJoints", "LeftJoints"):
        joints = data.get(key, [])
        if not isinstance(joints, list) or any(type(j) is not int for j in joints):
            raise MotionFileError(path, f"'{key}' must be a list of joint indices, got "
                                  f"{joints!r:.40}")
    return loop


def _frames(path: Path, frames: object) -> np.ndarray:
    """'Frames' as a (T, 44) float array: a list of rows of JSON numbers, nothing else."""
    if not isinstance(frames, list):
        raise MotionFileError(path, f"'Frames' must be a list of frames, got "
                              f"{type(frames).__name__}")
    if len(frames) == 0:
        raise MotionFileError(path, "empty clip: 'Frames' has no rows")
    if len(frames) > MAX_FRAMES:
        raise MotionFileError(path, f"clip has {len(frames)} frames; more than {MAX_FRAMES} "
                              "is refused")
    for i, f in enumerate(frames):
        if not isinstance(f, list):
            raise MotionFileError(path, f"frame {i} is a {type(f).__name__}, expected a list of "
                                  f"{FRAME_WIDTH} numbers")
        if len(f) != FRAME_WIDTH:
            raise MotionFileError(path, f"frame {i} has {len(f)} columns, expected {FRAME_WIDTH}")
        # bool is an int subclass and numpy would parse numeric strings: refuse both
        if not all(type(v) is float or type(v) is int for v in f):
            j, v = next((j, v) for j, v in enumerate(f) if type(v) not in (float, int))
            raise MotionFileError(path, f"frame {i} column {j} is {type(v).__name__} "
                                  f"{v!r:.20}, expected a number")
    try:
        arr = np.asarray(frames, dtype=np.float64)
    except OverflowError:  # an integer literal beyond float range
        raise MotionFileError(path, "frames hold a number too large for a float") from None
    if not np.all(np.isfinite(arr)):
        row = int(np.argwhere(~np.isfinite(arr))[0, 0])
        raise MotionFileError(path, f"NaN or inf in frame {row}")
    if arr.shape[0] < 2:
        raise MotionFileError(path, f"clip has {arr.shape[0]} frame; at least 2 are needed")
    return arr


def _durations(path: Path, arr: np.ndarray) -> np.ndarray:
    """Times between consecutive frames, each within [1/MAX_FPS, 1/MIN_FPS]."""
    durations = arr[:-1, 0]
    if np.any(durations <= 0):
        row = int(np.argmax(durations <= 0))
        raise MotionFileError(path, f"frame {row} has non-positive duration {durations[row]}")
    lo, hi = 1.0 / MAX_FPS, 1.0 / MIN_FPS
    bad = (durations < lo) | (durations > hi)
    if bad.any():
        row = int(np.argmax(bad))
        raise MotionFileError(path, f"frame {row} duration {durations[row]:.6g} s is outside "
                              f"[{lo:g}, {hi:g}] s (fps {MIN_FPS:g} to {MAX_FPS:g})")
    last = arr[-1, 0]  # unused by the format (often 0), but a corrupt value is still refused
    if not 0.0 <= last <= hi:
        raise MotionFileError(path, f"last frame's duration {last:.6g} s is outside [0, {hi:g}] s")
    return durations


def load_deepmimic(path: str | Path, name: str | None = None) -> Motion:
    """Read a DeepMimic humanoid3d clip, convert to z-up and to 28 hinge angles."""
    path = Path(path)
    data = _read_json(path)
    loop = _loop_mode(path, data)
    arr = _frames(path, data["Frames"])
    durations = _durations(path, arr)
    check_quats(path, "root rotation", arr[:, 4:8], QUAT_NORM_TOL)
    col = 8
    for joint, width in DEEPMIMIC_FRAME_JOINTS:
        if width == 4:
            check_quats(path, f"{joint} rotation", arr[:, col:col + width], QUAT_NORM_TOL)
        col += width
    with file_errors(path):
        root_pos = yup_to_zup_vec(arr[:, 1:4])
        root_quat = Q.quat_normalize(yup_to_zup_quat(Q.quat_normalize(arr[:, 4:8])))
        joint_pos = np.zeros((arr.shape[0], NUM_DOF))
        slices = dof_slices()
        col = 8
        for joint, width in DEEPMIMIC_FRAME_JOINTS:
            vals = arr[:, col:col + width]
            col += width
            if width == 4:
                joint_pos[:, slices[joint]] = ball_to_hinges(yup_to_zup_quat(vals))
            else:  # revolute about DeepMimic's local z, which is the hinge axis (0,-1,0)
                joint_pos[:, slices[joint]] = vals
        joint_pos = fold_into_limits(joint_pos)
        dt = float(np.median(durations))
        check_frames(path, 1.0 / dt, root_pos, root_quat, joint_pos, step_dt=durations)
        motion = Motion(name=name or path.stem.removeprefix("humanoid3d_"), source=str(path),
                        fps=1.0 / dt, loop=loop, root_pos=root_pos, root_quat=root_quat,
                        joint_pos=joint_pos)
        if np.max(np.abs(durations - dt)) > 1e-4 * dt:
            times = np.concatenate([[0.0], np.cumsum(durations)])
            motion = _resample_uniform(motion, times, dt)
    return motion


def _resample_uniform(motion: Motion, times: np.ndarray, dt: float) -> Motion:
    """Clips with uneven frame durations are resampled at their median step."""
    # Treat the frames as uniform in index, then map the uniform grid to fractional indices.
    n = int(round(times[-1] / dt)) + 1
    if n > MAX_FRAMES:  # uneven durations could otherwise ask for a huge allocation
        raise MotionFileError(motion.source, f"resampling the uneven frame durations at "
                              f"{dt:.6g} s would give {n} frames; more than {MAX_FRAMES} is "
                              "refused")
    grid = np.linspace(0.0, times[-1], n)
    frac = np.interp(grid, times, np.arange(len(times)))
    idx_motion = Motion(name=motion.name, source=motion.source, fps=1.0, loop=False,
                        root_pos=motion.root_pos, root_quat=motion.root_quat,
                        joint_pos=motion.joint_pos)
    s = interpolate(idx_motion, frac)
    return Motion(name=motion.name, source=motion.source, fps=(n - 1) / times[-1],
                  loop=motion.loop, root_pos=s["root_pos"], root_quat=s["root_quat"],
                  joint_pos=s["joint_pos"], fixes=("resampled-uniform",))
