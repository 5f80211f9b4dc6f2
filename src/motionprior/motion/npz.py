"""The project's own clip format: a versioned `.npz` of a Motion's frames (no pickles).

Keys: format="motionprior-motion", version=1, name, source, fps, loop, root_pos (T,3),
root_quat (T,4) w-x-y-z, joint_pos (T,28), fixes (a JSON list of fix names). Forward
kinematics are not stored: they follow from the frames. Files are written atomically, so a
crash or a failed validation never leaves a half-written clip under the final name.
"""

from __future__ import annotations

import json
import math
import os
import tempfile
import zipfile
from pathlib import Path

import numpy as np
from numpy.lib import format as npy_format

from motionprior.characters.humanoid28 import NUM_DOF
from motionprior.motion.errors import MotionFileError
from motionprior.motion.motion import Motion
from motionprior.motion.validate import MAX_FRAMES, check_fps, check_frames, file_errors

FORMAT = "motionprior-motion"
VERSION = 1
KEYS = ("format", "version", "name", "source", "fps", "loop", "root_pos", "root_quat",
        "joint_pos", "fixes")
# An archive member may hold at most the largest clip's joint_pos (+ the .npy header): a
# compressed member that inflates beyond it (a zip bomb) is refused before it is read.
MAX_MEMBER_BYTES = MAX_FRAMES * NUM_DOF * 8 + 4096


def save_npz(motion: Motion, path: str | Path) -> Path:
    """Write the motion to `path` (a `.npz`) via a temp file in the same folder + os.replace."""
    arrays = {
        "format": np.array(FORMAT), "version": np.array(VERSION, dtype=np.int64),
        "name": np.array(motion.name), "source": np.array(motion.source),
        "fps": np.array(motion.fps, dtype=np.float64), "loop": np.array(bool(motion.loop)),
        "root_pos": np.asarray(motion.root_pos, dtype=np.float64),
        "root_quat": np.asarray(motion.root_quat, dtype=np.float64),
        "joint_pos": np.asarray(motion.joint_pos, dtype=np.float64),
        "fixes": np.array(json.dumps(list(motion.fixes))),
    }
    return write_atomic(path, arrays)


def write_atomic(path: str | Path, arrays: dict[str, np.ndarray]) -> Path:
    """`np.savez` to a temp file in the same folder, then os.replace onto `path`."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as f:  # a file object stops numpy appending ".npz"
            np.savez(f, **arrays)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def scalar(path: Path, data: dict[str, np.ndarray], key: str, kinds: str) -> object:
    arr = data[key]
    if arr.shape != () or arr.dtype.kind not in kinds:
        raise MotionFileError(path, f"'{key}' must be a scalar of kind {kinds!r}, got "
                              f"{arr.dtype} {arr.shape}")
    return arr.item()


def frames(path: Path, data: dict[str, np.ndarray], key: str, width: int) -> np.ndarray:
    arr = data[key]
    if arr.ndim != 2 or arr.shape[1] != width or arr.dtype.kind != "f":
        raise MotionFileError(path, f"'{key}' must be float (T, {width}), got {arr.dtype} "
                              f"{arr.shape}")
    if not np.all(np.isfinite(arr)):
        row = int(np.argwhere(~np.isfinite(arr))[0, 0])
        raise MotionFileError(path, f"NaN or inf in '{key}' frame {row}")
    return arr.astype(np.float64)


def _check_member(path: Path, archive: zipfile.ZipFile, info: zipfile.ZipInfo) -> None:
    """Refuse a member before numpy allocates for it: one that inflates beyond the largest
    clip (zipfile never reads past the declared size), or whose .npy header claims more data
    than the member holds (numpy would allocate the claimed size first)."""
    if info.file_size > MAX_MEMBER_BYTES:
        raise MotionFileError(path, f"member {info.filename!r} inflates to {info.file_size} "
                              f"bytes; more than {MAX_MEMBER_BYTES} is refused")
    with archive.open(info) as f:
        version = npy_format.read_magic(f)
        if version not in ((1, 0), (2, 0)):
            raise MotionFileError(path, f"member {info.filename!r} has .npy version {version}")
        read = (npy_format.read_array_header_1_0 if version == (1, 0)
                else npy_format.read_array_header_2_0)
        shape, _, dtype = read(f)
    if math.prod(shape) * dtype.itemsize > info.file_size:
        raise MotionFileError(path, f"member {info.filename!r} claims shape {shape} of "
                              f"{dtype}, more than its {info.file_size} bytes")


def read_members(path: Path, keys: tuple[str, ...] = KEYS, fmt: str = FORMAT
                 ) -> dict[str, np.ndarray]:
    """The archive's arrays, exactly `keys` (else an error naming `fmt`), each member checked
    (`_check_member`) before it is read."""
    try:
        # Opened here, not by np.load: numpy leaks its own handle when the zip is corrupt.
        with path.open("rb") as f:
            head = f.read(6)
            # np.load guesses by content; say what the file is instead of what numpy tried
            if head.startswith(b"\x93NUMPY"):
                raise MotionFileError(path, "not an .npz archive (a single .npy array)")
            if not head.startswith(b"PK"):
                raise MotionFileError(path, "not a readable .npz archive (" +
                                      ("empty file)" if not head else "not a zip file)"))
            f.seek(0)
            with np.load(f, allow_pickle=False) as z:
                names = set(z.files)
                missing = [k for k in keys if k not in names]
                if missing:
                    raise MotionFileError(path, f"not a {fmt} file: missing keys {missing}")
                extra = sorted(names - set(keys))
                if extra:
                    raise MotionFileError(path, f"unexpected keys {extra} for {fmt}")
                for info in z.zip.infolist():
                    _check_member(path, z.zip, info)
                return {k: z[k] for k in keys}
    except MotionFileError:
        raise
    except FileNotFoundError:
        raise MotionFileError(path, "file not found") from None
    except ValueError as e:  # object arrays need pickles, which are refused
        raise MotionFileError(path, f"refusing to load: {e}") from None
    except Exception as e:  # BadZipFile, EOFError, OSError, bad compression, ...
        raise MotionFileError(path, f"not a readable .npz archive ({e.__class__.__name__})"
                              ) from None


def load_npz(path: str | Path) -> Motion:
    """Read and validate a clip written by `save_npz` (version 1 only)."""
    path = Path(path)
    data = read_members(path)
    fmt = scalar(path, data, "format", "U")
    if fmt != FORMAT:
        raise MotionFileError(path, f"format is {fmt!r}, expected {FORMAT!r}")
    version = scalar(path, data, "version", "iu")
    if version != VERSION:
        raise MotionFileError(path, f"format version {version} is not supported (only "
                              f"{VERSION}); convert it again with this motionprior")
    name = scalar(path, data, "name", "U")
    source = scalar(path, data, "source", "U")
    fps = check_fps(path, scalar(path, data, "fps", "iuf"))
    loop = scalar(path, data, "loop", "b")
    root_pos = frames(path, data, "root_pos", 3)
    root_quat = frames(path, data, "root_quat", 4)
    joint_pos = frames(path, data, "joint_pos", NUM_DOF)
    t = root_pos.shape[0]
    if root_quat.shape[0] != t or joint_pos.shape[0] != t:
        raise MotionFileError(path, f"frame counts differ: root_pos {t}, root_quat "
                              f"{root_quat.shape[0]}, joint_pos {joint_pos.shape[0]}")
    check_frames(path, fps, root_pos, root_quat, joint_pos)  # counts, bounds, unit quats
    try:
        fixes = json.loads(scalar(path, data, "fixes", "U"))
    except json.JSONDecodeError as e:
        raise MotionFileError(path, f"'fixes' is not valid JSON: {e.msg}") from None
    if not isinstance(fixes, list) or not all(isinstance(f, str) for f in fixes):
        raise MotionFileError(path, "'fixes' must be a JSON list of strings")
    with file_errors(path):
        return Motion(name=str(name), source=str(source), fps=fps, loop=bool(loop),
                      root_pos=root_pos, root_quat=root_quat, joint_pos=joint_pos,
                      fixes=tuple(fixes))
