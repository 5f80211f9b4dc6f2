"""Numeric sanity of a clip's frames: the one check every motion loader runs before a Motion.

Loaders parse their format (types, shapes, keys) and then hand the humanoid28 arrays here with
the file's path, so the numeric rules and their messages live in one place. Every problem is a
one-line `MotionFileError` naming the file, the field, the frame and the bound.

Bounds: generous for any real capture (the shipped clips stay far inside them: root speed
< 8 m/s, joint rates < 380 rad/s, |angle| < 4.4 rad), yet far below float overflow, so a corrupt
value is refused before resampling, FK or the simulator see it.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Iterator
from contextlib import contextmanager
from pathlib import Path

import numpy as np

from motionprior.characters.humanoid28 import HINGES, NUM_DOF
from motionprior.errors import closest
from motionprior.motion import quat as Q
from motionprior.motion.errors import MotionFileError

MIN_FPS, MAX_FPS = 1.0, 1e4
"""Frame rates outside [1, 10000] Hz (frame times outside [0.1 ms, 1 s]) are not motion capture."""
MAX_FRAMES = 1_000_000
"""9 h at 30 fps; also caps what resampling or a compressed archive may allocate."""
MAX_POSITION_M = 1e4
"""10 km from the origin: no capture volume is that large."""
MAX_JOINT_ANGLE_RAD = 1e3
"""About 160 turns; unwrapped hinge angles of real clips stay within a few turns."""
MAX_ROOT_SPEED_MPS = 1e3
"""Three times the speed of sound, over 100x a sprinter; a jump between frames beyond this is
corruption (a teleport), not motion."""
MAX_ANGULAR_RATE_RADPS = 1e4
"""Over 50x the fastest human joint (a pitcher's shoulder, ~160 rad/s). Rates are raw frame
differences (what the env uses as reference velocities), so a 2 pi representation jump between
frames, which real clips have (~377 rad/s at 60 fps), passes up to ~1590 fps."""
UNIT_QUAT_TOL = 1e-3
"""|norm - 1| allowed for stored unit quaternions (rounding), after a loader's own checks."""


# What numpy/our helpers raise on data they cannot handle; at a loader's boundary each of these
# is the file's fault, so it becomes a MotionFileError naming the file.
_DATA_ERRORS = (ValueError, TypeError, KeyError, IndexError, ZeroDivisionError, OverflowError,
                FloatingPointError, MemoryError)


@contextmanager
def file_errors(path: str | Path) -> Iterator[None]:
    """Backstop around a loader's conversion: a stray ValueError/TypeError/KeyError/IndexError/
    ZeroDivisionError (...) becomes a one-line MotionFileError naming `path`, never a traceback."""
    try:
        yield
    except MotionFileError:
        raise
    except _DATA_ERRORS as e:
        raise MotionFileError(path, f"cannot convert the clip ({type(e).__name__}: {e})"
                              ) from None


def did_you_mean(key: object, known: Iterable[str]) -> str:
    """' (did you mean 'x'?)' for the closest known key, or ''."""
    close = closest(key, known)
    return f" (did you mean {close!r}?)" if close else ""


def check_fps(path: str | Path, fps: float, what: str = "fps") -> float:
    """`fps` as a float, or MotionFileError unless finite, positive and within the bounds."""
    fps = float(fps)
    if not (math.isfinite(fps) and fps > 0):
        raise MotionFileError(path, f"{what} must be positive and finite, got {fps}")
    if not MIN_FPS <= fps <= MAX_FPS:
        raise MotionFileError(path, f"{what} {fps:.6g} is outside [{MIN_FPS:g}, {MAX_FPS:g}] "
                              "(frame times of 0.1 ms to 1 s)")
    return fps


def check_frame_count(path: str | Path, frames: int) -> None:
    if frames < 2:
        raise MotionFileError(path, f"clip has {frames} frame(s); at least 2 are needed")
    if frames > MAX_FRAMES:
        raise MotionFileError(path, f"clip has {frames} frames; more than {MAX_FRAMES} is "
                              "refused")


def check_finite(path: str | Path, name: str, arr: np.ndarray) -> None:
    bad = ~np.isfinite(arr)
    if bad.any():
        raise MotionFileError(path, f"NaN or inf in '{name}' frame {int(np.argwhere(bad)[0, 0])}")


def check_quats(path: str | Path, name: str, q: np.ndarray, tol: float | None) -> None:
    """Quaternions (..., 4) with frames first: no zero-norm or denormal ones; with `tol`, unit
    length to within it. Messages name the first bad frame."""
    with np.errstate(over="ignore"):  # an overflowing norm is inf: refused by `tol`
        norms = np.linalg.norm(q, axis=-1)
    weak = ~(norms >= Q.MIN_NORM)  # NaN norms count as degenerate too
    if weak.any():
        idx = tuple(int(i) for i in np.argwhere(weak)[0])
        raise MotionFileError(path, f"'{name}' frame {idx[0]} is not a unit quaternion: "
                              f"zero-norm or denormal (norm {norms[idx]:.3g} < {Q.MIN_NORM:g})")
    if tol is not None:
        err = np.abs(norms - 1.0)
        if err.max() > tol:
            idx = tuple(int(i) for i in np.unravel_index(np.argmax(err), err.shape))
            raise MotionFileError(path, f"'{name}' frame {idx[0]} is not a unit quaternion "
                                  f"(norm {norms[idx]:.6g}, tolerance {tol:g})")


def _first_over(x: np.ndarray, bound: float) -> tuple[int, ...] | None:
    over = np.abs(x) > bound
    return tuple(int(i) for i in np.argwhere(over)[0]) if over.any() else None


def check_frames(path: str | Path, fps: float, root_pos: np.ndarray, root_quat: np.ndarray,
                 joint_pos: np.ndarray, step_dt: np.ndarray | None = None) -> None:
    """Raise MotionFileError naming `path` unless the humanoid28 frames are sane.

    `step_dt` (T-1,) gives the time between consecutive frames when they are not uniform
    (DeepMimic frame durations before resampling); otherwise 1 / fps.
    """
    fps = check_fps(path, fps)
    t = int(root_pos.shape[0]) if root_pos.ndim else 0
    for name, arr, width in (("root_pos", root_pos, 3), ("root_quat", root_quat, 4),
                             ("joint_pos", joint_pos, NUM_DOF)):
        if arr.shape != (t, width):
            raise MotionFileError(path, f"'{name}' has shape {arr.shape}, expected ({t}, {width})")
    check_frame_count(path, t)
    for name, arr in (("root_pos", root_pos), ("root_quat", root_quat), ("joint_pos", joint_pos)):
        check_finite(path, name, arr)
    if (i := _first_over(root_pos, MAX_POSITION_M)) is not None:
        raise MotionFileError(path, f"root position {root_pos[i]:.4g} m at frame {i[0]} is beyond "
                              f"+-{MAX_POSITION_M:g} m")
    if (i := _first_over(joint_pos, MAX_JOINT_ANGLE_RAD)) is not None:
        raise MotionFileError(path, f"joint {HINGES[i[1]].name} angle {joint_pos[i]:.4g} rad at "
                              f"frame {i[0]} is beyond +-{MAX_JOINT_ANGLE_RAD:g} rad")
    check_quats(path, "root_quat", root_quat, UNIT_QUAT_TOL)
    dt = np.full(t - 1, 1.0 / fps) if step_dt is None else np.asarray(step_dt, dtype=np.float64)
    speed = np.linalg.norm(np.diff(root_pos, axis=0), axis=1) / dt
    if (i := _first_over(speed, MAX_ROOT_SPEED_MPS)) is not None:
        raise MotionFileError(path, f"root speed {speed[i]:.4g} m/s from frame {i[0]} to "
                              f"{i[0] + 1} is beyond {MAX_ROOT_SPEED_MPS:g} m/s")
    rate = np.diff(joint_pos, axis=0) / dt[:, None]
    if (i := _first_over(rate, MAX_ANGULAR_RATE_RADPS)) is not None:
        raise MotionFileError(path, f"joint {HINGES[i[1]].name} rate {rate[i]:.4g} rad/s from "
                              f"frame {i[0]} to {i[0] + 1} is beyond "
                              f"{MAX_ANGULAR_RATE_RADPS:g} rad/s")
    q = Q.quat_normalize(root_quat)
    spin = np.linalg.norm(Q.quat_to_rotvec(Q.quat_mul(q[1:], Q.quat_conjugate(q[:-1]))),
                          axis=1) / dt
    if (i := _first_over(spin, MAX_ANGULAR_RATE_RADPS)) is not None:
        raise MotionFileError(path, f"root rotation rate {spin[i]:.4g} rad/s from frame {i[0]} "
                              f"to {i[0] + 1} is beyond {MAX_ANGULAR_RATE_RADPS:g} rad/s")
